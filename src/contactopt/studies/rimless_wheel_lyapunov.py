"""rimless-wheel-lyapunov: regional verification (6.25) of the rimless wheel resting on two
spokes (6.4.2), with quadratic and quartic V, checked against time-stepping simulation.

The wheel of MODELS.md (hub 1 kg, I = 1 kg·m², spokes of 1 m) on flat ground, with the two
spokes at ±π/8 as its only potential contacts (the thesis's example); q = (x, z, θ), x
dropped by symmetry, s = sin θ and w = 1 − cos θ (zero at the equilibrium: a better
conditioned basis than cos θ). Both V are found by the bilinear alternation of 6.3.2 from
INITIALIZE (Algorithm 6.1, fixed G_I0, G_O0). The programs use the wheel's mirror symmetry
(θ, ẋ, θ̇ → −θ, −ẋ, −θ̇, the spokes swapped; :mod:`contactopt.verify.contact.symmetry`)
and the friction-cone ends λ_T = ±μ instead of the indeterminate λ_T
(``friction="vertices"``): both exact, together they shrink the quartic SDP's largest
Gram block from 120 to 40. The quadratic V is
compared with energy: the largest energy sublevel set without another equilibrium is
E* = m g l (1 − cos α) (the wheel balanced on one spoke). Volumes are Monte Carlo
estimates over a box of state space.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..model import ContactSystem, FlatTerrain, KinematicTree, PointContact
from ..robots import RimlessWheelParams, spoke_tip
from ..sos import SolveOptions
from ..verify.contact import FormOptions, VerifyOptions, polynomial_form, verify_region
from ..verify.contact.builder import quadratic
from ..verify.contact.symmetry import reflection
from ..verify.contact.validation import in_region, validate_by_simulation
from .contract import Study, StudyRun

FLAT = RimlessWheelParams(slope=0.0)


def spoke_wheel(m: int = 2, p: RimlessWheelParams = FLAT) -> ContactSystem:
    """The rimless wheel with its ``m`` lowest spokes (±α, ±3α, …) as potential contacts,
    resting on spokes ±α at the nominal configuration (θ = 0)."""
    if not 1 <= m <= p.spokes:
        raise ValueError(f"m must be within 1..{p.spokes}, got {m}")
    a = p.half_angle
    angles = [s * (2 * k + 1) * a for k in range(p.spokes) for s in (1, -1)][:m]
    tips = [spoke_tip(t, p.spoke_length) for t in angles]
    tree = KinematicTree("planar", gravity=p.gravity, name=f"rimless-wheel-{m}")
    tree.add_floating_base("hub", mass=p.mass, inertia=p.inertia,
                           shapes=tuple(("segment", (0, 0, 0), t) for t in tips))
    contacts = [PointContact(f"spoke{k}", "hub", t, mu=p.mu, terrain=FlatTerrain())
                for k, t in enumerate(tips)]
    q0 = np.array([0.0, p.spoke_length * np.cos(a), 0.0])
    return ContactSystem(tree, contacts, nominal_q=q0, name=f"rimless-wheel-{m}",
                         parameters=p)


MIRROR = ("s_hub_pitch", "v_hub_x", "v_hub_pitch")
QUARTIC_ALTERNATIONS = 9


def wheel_form(m: int = 2, p: RimlessWheelParams = FLAT):
    """The polynomial form used here: x dropped, w = 1 − cos θ."""
    return polynomial_form(spoke_wheel(m, p), FormOptions(drop=("hub_x",), cosine="1-c"))


def wheel_options(form, **kw) -> VerifyOptions:
    """The exact reductions of the wheel's programs: mirror symmetry and λ_T = ±μ."""
    return VerifyOptions(symmetry=reflection(form, MIRROR), friction="vertices", **kw)


def initial_sets(p: RimlessWheelParams = FLAT):
    """G_O0 and G_I0 over ξ = (z̃, s, 1 − c, ẋ, ż, θ̇): G_O0 reaches θ ≈ α and |v| ≈ 1.5;
    G_I0 is ten times smaller in every direction's square."""
    sa = math.sin(p.half_angle)
    G_O = np.diag([25.0, 1.0 / sa ** 2 - 0.03, 20.0, 0.44, 0.44, 0.44])
    G_I = 10.0 * G_O + np.diag([0, 0, 10.0, 0, 0, 0])
    return G_I, G_O


def energy_level(p: RimlessWheelParams = FLAT) -> float:
    """E* = m g l (1 − cos α): the energy of the single-support (unstable) equilibrium."""
    return p.mass * p.gravity * p.spoke_length * (1 - math.cos(p.half_angle))


def _box_samples(rng, n, p: RimlessWheelParams = FLAT, G_O=()):
    """Uniform samples of (q, v) in a box holding the energy set {E < E*, |θ| < α} and
    every G_O given (its bounding box in ξ = (z̃, s, 1 − c, ẋ, ż, θ̇)): the volumes of
    the verified regions and of the energy set are compared on these."""
    a = p.half_angle
    z_hi, th_hi = energy_level(p) / (p.mass * p.gravity), a
    v_hi = np.full(3, math.sqrt(2 * energy_level(p) / min(p.mass, p.inertia)))
    for G in G_O:
        half = np.sqrt(np.diag(np.linalg.inv(np.asarray(G, float))))
        z_hi = max(z_hi, half[0])
        th_hi = max(th_hi, math.asin(min(1.0, half[1])))
        v_hi = np.maximum(v_hi, half[3:])
    th_hi = min(th_hi, 2 * a)
    q = np.column_stack([np.zeros(n), p.spoke_length * math.cos(a) + rng.uniform(0, z_hi, n),
                         rng.uniform(-th_hi, th_hi, n)])
    v = rng.uniform(-1, 1, (n, 3)) * v_hi
    return q, v


def _region_masks(form, res, q, v, p):
    g_O = quadratic(res.G_O, form.coordinates())
    verified = in_region(form, res.V, q, v, g_O=g_O)
    E = form.energy.with_vars(form.vars).evaluate(form.values(q, v))
    admissible = np.all([phi.with_vars(form.vars).evaluate(form.values(q, v)) >= 0
                         for phi in form.phi], axis=0)
    energy = admissible & (E < energy_level(p)) & (np.abs(q[:, 2]) < p.half_angle)
    return verified, energy


def _energy_fit(form, V):
    """V ≈ k E: k by least squares on the coefficients, and the relative misfit."""
    E = form.energy.with_vars(form.vars)
    V = V.with_vars(form.vars)
    rng = np.random.default_rng(0)
    x = form.values(np.column_stack([np.zeros(400), rng.uniform(0.85, 1.2, 400),
                                     rng.uniform(-0.4, 0.4, 400)]),
                    rng.uniform(-1, 1, (400, 3)))
    e, val = E.evaluate(x), V.evaluate(x)
    k = float(e @ val / (e @ e))
    return k, float(np.linalg.norm(val - k * e) / np.linalg.norm(val))


def _slice_figure(ctx, form, results, p):
    import matplotlib.pyplot as plt

    a = p.half_angle
    th, zz = np.meshgrid(np.linspace(-1.2, 1.2, 260), np.linspace(-0.25, 0.35, 200))
    q = np.column_stack([0 * th.ravel(), p.spoke_length * math.cos(a) + zz.ravel(), th.ravel()])
    x = form.values(q, np.zeros((q.shape[0], 3)))
    bad = np.any([phi.with_vars(form.vars).evaluate(x) < 0 for phi in form.phi], axis=0)
    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4.2), squeeze=False)
    for ax, (name, res) in zip(axes[0], results.items()):
        ax.contourf(th, zz, bad.reshape(th.shape), levels=[0.5, 1.5], colors=["#e88"])
        if res.V is not None:
            xi = form.coordinates()
            V = res.V.with_vars(form.vars).evaluate(x).reshape(th.shape)
            gO = quadratic(res.G_O, xi).with_vars(form.vars).evaluate(x).reshape(th.shape)
            good = (~bad.reshape(th.shape)) & (V < 1)
            ax.contourf(th, zz, (good & (gO < 1)).astype(float), levels=[0.5, 1.5],
                        colors=["#69c"])
            ax.contourf(th, zz, (good & (gO >= 1)).astype(float), levels=[0.5, 1.5],
                        colors="none", hatches=["//"])
            ax.contour(th, zz, V, levels=[1.0], colors="k", linestyles="--", linewidths=0.8)
            ax.contour(th, zz, gO, levels=[1.0], colors="m")
            if res.G_I is not None:
                gI = quadratic(res.G_I, xi).with_vars(form.vars).evaluate(x).reshape(th.shape)
                ax.contour(th, zz, gI, levels=[1.0], colors="k")
        E = form.energy.with_vars(form.vars).evaluate(x).reshape(th.shape)
        ax.contour(th, zz, E, levels=[energy_level(p)], colors="g", linewidths=0.8)
        h = p.spoke_length * (1 - math.cos(a))
        ax.plot([0, a, -a], [0, h, h], "k*")          # stable and single-support equilibria
        ax.set(xlabel="θ (rad)", ylabel="z − z0 (m)", title=f"{name} V, velocities zero")
    ctx.figure(fig, "verified_slices", "Figure 6-2 analogue: inadmissible set (red), "
               "verified component (blue), V = 1 (dashed), G_I (black), G_O (magenta), the "
               "part of Ω_1 ∩ A outside G_O, not verified (hatched), energy E* (green)")


def run(ctx: StudyRun) -> None:
    p = FLAT
    system = spoke_wheel(2, p)
    form = wheel_form(2, p)
    G_I0, G_O0 = initial_sets(p)
    iters = 2 if ctx.quick else 6
    options = wheel_options(form, max_iters=iters, rel_tol=1e-2)
    ctx.parameters.update(mass=p.mass, inertia=p.inertia, spoke_length=p.spoke_length,
                          mu=p.mu, alternations=iters, G_O0=np.diag(G_O0).tolist(),
                          G_I0=np.diag(G_I0).tolist(), energy_level=energy_level(p))
    results, times = {}, {}
    stages = (("quadratic", 2),) if ctx.quick else (("quadratic", 2), ("quartic", 4))
    if ctx.quick:
        ctx.notes.append("--quick runs the quadratic V only; the quartic alternation takes "
                         "minutes (see docs/verify.md)")
    for name, degree in stages:
        t0 = time.perf_counter()
        # the quartic's contact conditions get degree-6 certificates (contact_boost): at
        # the balanced degree 4 the alternation stays at energy
        # and the volume objective (min Trace(G_prev⁻¹ G_I)): with the trace, the height's
        # entry (≈ 175 of 183) is all the objective sees and the region stays at energy
        opts = options if degree == 2 else replace(
            options, max_iters=QUARTIC_ALTERNATIONS, rel_tol=1e-3, contact_boost=2,
            objective="volume", solve=SolveOptions(raise_on_failure=False, time_limit_s=900))
        res = verify_region(form, degree=degree, G_I0=G_I0, G_O0=G_O0, options=opts)
        times[name] = time.perf_counter() - t0
        results[name] = res
        res.save(ctx.out / f"certificate_{name}")
        ctx.check(f"{name}_certificate", res.verified, res.summary())
        ctx.metric(f"{name}_region_trace", float(np.trace(res.G_I)) if res.G_I is not None
                   else math.nan)
        ctx.metric(f"{name}_worst_margin", res.check.worst_margin)
        if res.G_I is not None:
            ctx.metric(f"{name}_G_I_det_root", float(np.linalg.det(res.G_I) ** (1 / len(res.G_I))))
        steps = [h for h in res.history if h.get("step") in ("A", "B")]
        n_alt = max(1, len(steps) // 2)
        ctx.metric(f"{name}_alternation_time_s",
                   sum(h["time_s"] for h in steps) / n_alt if steps else math.nan)
        ctx.metric(f"{name}_sdp", res.size)
    ctx.metric("alternation_time_s", ctx.metrics.get("quartic_alternation_time_s",
                                                     ctx.metrics.get("quadratic_alternation_time_s")))
    quad, quart = results["quadratic"], results.get("quartic")
    if quad.V is not None:
        k, misfit = _energy_fit(form, quad.V)
        ctx.metric("quadratic_energy_scale", k)
        ctx.metric("quadratic_energy_misfit", misfit)
        ctx.metric("quadratic_energy_level", 1.0 / k)
        ctx.check("quadratic_recovers_scaled_energy", misfit < 0.15,
                  f"‖V − kE‖/‖V‖ = {misfit:.3f} with k = {k:.3f}: the level V = 1 is E = "
                  f"{1 / k:.3f} (E* = {energy_level(p):.3f})")
    q, v = _box_samples(ctx.rng, 50000 if ctx.quick else 400000, p,
                        [r.G_O for r in results.values() if r.G_O is not None])
    counts = {}
    for name, res in results.items():
        if res.V is not None:
            verified, energy = _region_masks(form, res, q, v, p)
            counts[name], counts["energy"] = int(verified.sum()), int(energy.sum())
    if counts.get("energy"):
        for name in ("quadratic", "quartic"):
            if name in counts:
                ctx.metric(f"{name}_over_energy_volume_ratio", counts[name] / counts["energy"])
        ctx.metric("energy_region_samples", counts["energy"])
        if "quartic" in counts and "quadratic" in counts:
            # larger than the energy sublevel set (and than the quadratic's region) by more
            # than three standard errors of the Monte Carlo count
            margin = 3.0 * math.sqrt(counts["energy"])
            ctx.check("quartic_verifies_a_larger_region",
                      counts["quartic"] > counts["energy"] + margin and
                      counts["quartic"] > counts["quadratic"],
                      f"volume {counts['quartic']} samples vs energy {counts['energy']} "
                      f"and quadratic {counts['quadratic']}; det(G_I)^(1/n) "
                      f"{np.linalg.det(quart.G_I) ** (1 / 6):.3g} vs "
                      f"{np.linalg.det(quad.G_I) ** (1 / 6):.3g}")
    _slice_figure(ctx, form, results, p)
    _validate(ctx, system, form, results, p)


def _validate(ctx, system, form, results, p):
    n = 8 if ctx.quick else 60
    rng = ctx.rng
    a = p.half_angle
    m = 20000
    q = np.column_stack([np.zeros(m), p.spoke_length * math.cos(a) + rng.uniform(0, 0.15, m),
                         rng.uniform(-a, a, m)])
    v = rng.uniform(-1.2, 1.2, (m, 3))
    total_failed = 0
    for name, res in results.items():
        if res.V is None:
            continue
        g_O = quadratic(res.G_O, form.coordinates())
        inside = in_region(form, res.V, q, v, g_O=g_O)
        pick = np.concatenate([np.flatnonzero(inside)[: n // 2 + n % 2],
                               np.flatnonzero(~inside)[: n // 2]])
        val = validate_by_simulation(system, form, res.V, q[pick], v[pick], g_O=g_O,
                                     duration=8.0, tol=2e-2,
                                     converge_tol=0.1)
        val.save(ctx.out / f"simulation_{name}")
        total_failed += val.inside_that_failed
        ctx.metric(f"{name}_sampled_inside", val.n_inside)
        E = form.energy.with_vars(form.vars).evaluate(form.values(q[pick], v[pick]))
        # inside states above E*: the part of the region the energy cannot certify
        ctx.metric(f"{name}_sampled_inside_above_energy_level",
                   int(np.sum(val.inside & (E > energy_level(p)))))
        ctx.metric(f"{name}_sampled_inside_that_failed", val.inside_that_failed)
        ctx.metric(f"{name}_verified_fraction_of_sampled_roa", val.verified_fraction)
        ctx.check(f"{name}_simulations_agree", val.inside_that_failed == 0 and val.n_inside > 0,
                  f"{val.inside_that_failed} of {val.n_inside} sampled states inside the "
                  f"verified region left it or did not converge ({val.n_samples} simulated)")
    ctx.metric("sampled_states_inside_that_failed", total_failed)


STUDY = Study(name="rimless-wheel-lyapunov", description="rimless wheel on two spokes "
              "(6.4.2): quadratic and quartic Lyapunov functions by (6.25), validated by "
              "simulation", run=run)
