"""model-check: every model of the zoo has a symmetric positive definite mass matrix and
conserves energy in passive, contact-free motion (dampers off; RK4, h = 1e-3, 2 s; 0.5 s
with --quick)."""
from __future__ import annotations

import time

import numpy as np

from ..model.validation import mass_matrix_symmetric_pd, passive_energy_drift, without_dampers
from ..robots import all_models, build_model
from .contract import Study, StudyRun

DRIFT_TOLERANCE = 1e-6


def _random_configurations(system, rng, n):
    for _ in range(n):
        q = system.nominal_q + rng.uniform(-0.5, 0.5, system.nq)
        yield system.normalize(q)


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    from ..viz.model_plot import draw_model

    rng = ctx.rng
    names = list(all_models())
    duration = 0.5 if ctx.quick else 2.0
    ctx.parameters.update(duration_s=duration, h=1e-3, drift_tolerance=DRIFT_TOLERANCE,
                          models=names)
    drifts = {}
    cols = 4
    fig, axes = plt.subplots(int(np.ceil(len(names) / cols)), cols,
                             figsize=(4 * cols, 3.2 * np.ceil(len(names) / cols)))
    for ax, name in zip(axes.ravel(), names):
        system = build_model(name)
        pd = all(mass_matrix_symmetric_pd(system, q) for q in
                 [system.nominal_q, *_random_configurations(system, rng, 5)])
        ctx.metric(f"{name}_mass_matrix_symmetric_pd", pd)
        ctx.check(f"{name}_mass_matrix_symmetric_pd", pd, "at the nominal and 5 random q")
        passive = without_dampers(system)
        start = time.perf_counter()
        drift = passive_energy_drift(passive, passive.nominal_q,
                                     rng.uniform(-1, 1, passive.nv), duration=duration, h=1e-3)
        drifts[name] = drift.relative_drift
        ctx.metric(f"{name}_energy_drift", drift.relative_drift)
        ctx.metric(f"{name}_energy_check_time_s", time.perf_counter() - start)
        ctx.check(f"{name}_energy_drift", drift.relative_drift <= DRIFT_TOLERANCE,
                  f"{drift.relative_drift:.2e} ≤ {DRIFT_TOLERANCE:g} (max kinetic energy "
                  f"{drift.max_kinetic_energy:.3g} J)")
        draw_model(system, ax=ax)
        if name == "four-bar":
            ctx.animation(system, drift.t, drift.q, "four_bar_passive",
                          "the four-bar linkage swinging passively (loop closure held)")
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    ctx.figure(fig, "models", "every model of the zoo in its nominal pose")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.bar(range(len(drifts)), [max(d, 1e-17) for d in drifts.values()])
    ax.axhline(DRIFT_TOLERANCE, color="r", ls="--", label="tolerance")
    ax.set_yscale("log")
    ax.set_xticks(range(len(drifts)), list(drifts), rotation=60, ha="right")
    ax.set_ylabel("relative energy drift")
    ax.legend()
    ctx.figure(fig, "energy_drift",
               f"relative energy drift of {duration:g} s of passive RK4 motion (h = 1 ms)")


STUDY = Study(name="model-check",
              description="mass matrices SPD and passive energy conserved, every model",
              run=run)
