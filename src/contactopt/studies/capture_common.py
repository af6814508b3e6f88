"""Shared parts of the capture-* studies (thesis 7.4): run the chain of basins for one
model, record the per-N metrics and checks, draw the slices. Not a study itself."""
from __future__ import annotations

import math

import numpy as np

from ..verify.capture.pipeline import run_chain, validate
from ..verify.capture.slices import Slice, area, basin_rows


def run_model(ctx, model, steps, inner, outer, sl: Slice, samples: int, prefix: str = "",
              inner_steps=None):
    """Basins for N = 0 … steps (saved in ``ctx.out``), validation, per-N metrics."""
    ins, outs = run_chain(model, steps, inner, outer, ctx.out, log=ctx.notes.append,
                          inner_steps=inner_steps)
    reports = validate(model, ins, outs, sl, ctx.rng, samples)
    for rep in reports:
        N = rep.steps
        ctx.metric(f"{prefix}inner_area_{N}", rep.inner_area)
        if N and rep.inner.verified:
            # the N-step set {V_N(0, ·) < 1} alone (the union above also holds basin N − 1):
            # 0 when the funnel adds nothing on the slice, or is empty
            ctx.metric(f"{prefix}inner_funnel_area_{N}", area(basin_rows([rep.inner], sl), sl))
        ctx.metric(f"{prefix}outer_area_{N}", rep.outer_area)
        ctx.metric(f"{prefix}solve_time_s_{N}", rep.inner.solve_time_s + rep.outer.solve_time_s)
        ctx.metric(f"{prefix}inner_solve_time_s_{N}", rep.inner.solve_time_s)
        ctx.metric(f"{prefix}outer_solve_time_s_{N}", rep.outer.solve_time_s)
        ctx.metric(f"{prefix}degrees_{N}", {"inner": rep.inner.degrees,
                                            "outer": rep.outer.degrees})
        ctx.metric(f"{prefix}outer_resolved_{N}", rep.outer.resolved)
        ctx.check(f"{prefix}inner_certificate_{N}", rep.inner.verified, rep.inner.message)
        ctx.check(f"{prefix}outer_certificate_{N}", rep.outer.verified, rep.outer.message)
        ctx.notes.append(f"{prefix}N={N}: inner {rep.inner.message}; outer {rep.outer.message}")
    return ins, outs, reports


def record_common(ctx, reports, prefix: str = "") -> None:
    """Record the policy capture rate inside the inner basins and the captures outside the
    outer ones (the two validation metrics every capture study reports)."""
    rates = [r.capture_rate_inside_inner for r in reports if r.inside_inner_samples]
    rate = min(rates) if rates else math.nan
    captured = sum(r.captured_outside_outer for r in reports)
    ctx.metric(f"{prefix}policy_capture_rate_inside_inner", rate)
    ctx.metric(f"{prefix}captured_outside_outer", captured)
    ctx.metric(f"{prefix}samples_inside_inner", [r.inside_inner_samples for r in reports])
    ctx.metric(f"{prefix}samples_outside_outer", [r.outside_outer_samples for r in reports])
    ctx.check(f"{prefix}policy_captures_inside_inner", rates != [] and rate == 1.0,
              f"capture rates per N {rates}")
    ctx.check(f"{prefix}nothing_captured_outside_outer", captured == 0,
              f"{captured} sampled states outside an outer basin were captured")


def record_degrees(ctx, ins, outs, target: int, prefix: str = "") -> None:
    """Record the polynomial degrees used (outer: V of (O1)/(O2); inner: V_N's degree in the
    state plus in t) against issue 9's target (6 for the LIPM-class models, 4 for height and
    inertia), as metrics: a shortfall is reported, not hidden. The target is met when
    *every* outer basin (each N, also one re-solved at a lower degree by the fallbacks) and
    every inner funnel (N ≥ 1) reaches it; an outer basin whose V vanishes to within the
    check's resolution (``Basin.resolved`` false: a trivial certificate) counts as degree
    0. The 0-step inner barrier is quadratic by construction (Algorithm 7.1's V = xᵀQx
    from LQR; Appendix 7.A's step condition needs a quadratic V_0): it is recorded as
    ``inner_balancing_degree`` and not counted. A funnel that is the empty set
    (``Basin.start_minimum() >= 1``: V_N(0, ·) ≥ 1 everywhere) counts as degree 0, like a
    trivial outer certificate; ``inner_start_minimum`` records min V_N(0, ·) per N."""
    outer = [b.degrees.get("V", 0) if b.resolved else 0 for b in outs]
    start_min = [b.start_minimum() if b.degrees.get("V_x", 2) <= 2 else math.nan
                 for b in ins]
    inner = [0 if N and m >= b.level else b.degrees.get("V_x", 0) + b.degrees.get("V_t", 0)
             for N, (b, m) in enumerate(zip(ins, start_min))]
    ctx.metric(f"{prefix}inner_start_minimum", start_min)
    ctx.metric(f"{prefix}outer_degree_max", max(outer, default=0))
    ctx.metric(f"{prefix}inner_degree_max", max(inner, default=0))
    ctx.metric(f"{prefix}outer_degree_min", min(outer, default=0))
    ctx.metric(f"{prefix}inner_funnel_degree_min", min(inner[1:], default=0))
    ctx.metric(f"{prefix}inner_balancing_degree", inner[0] if inner else 0)
    ctx.metric(f"{prefix}degree_target", target)
    ctx.metric(f"{prefix}degree_target_met",
               bool(outer and min(outer) >= target and len(inner) > 1
                    and min(inner[1:]) >= target))


def plot_slices(ctx, model, ins, outs, sl: Slice, name: str, caption: str, exact=None):
    """Plot inner and outer basins (and the exact one, if known) on a 2D slice."""
    import matplotlib.pyplot as plt

    a = np.linspace(sl.lower[0], sl.upper[0], 301)
    b = np.linspace(sl.lower[1], sl.upper[1], 301)
    A, B = np.meshgrid(a, b)
    x = sl.points(A, B, model.n)
    fig, ax = plt.subplots(figsize=(6.5, 5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for N, (ib, ob) in enumerate(zip(ins, outs)):
        c = colors[N % len(colors)]
        for basin, style in ((ib, "solid"), (ob, "dashed")):
            inside = np.zeros(x.shape[0], dtype=bool)
            for k in range(N + 1):
                inside |= (ins if basin.kind == "inner" else outs)[k].contains(x)
            ax.contour(A, B, inside.reshape(A.shape).astype(float), levels=[0.5], colors=[c],
                       linestyles=style)
        if exact is not None:
            iv = [exact[N](v) for v in b]
            ax.plot([p[0][0] for p in iv], b, ":", color="k")
            ax.plot([p[0][1] for p in iv], b, ":", color="k")
        ax.plot([], [], color=c, label=f"N = {N}")
    ax.set_xlim(sl.lower[0], sl.upper[0])
    ax.set_ylim(sl.lower[1], sl.upper[1])
    ax.set_xlabel(model.states[sl.axes[0]])
    ax.set_ylabel(model.states[sl.axes[1]])
    ax.legend(loc="upper right")
    ax.set_title(caption, fontsize=9)
    ctx.figure(fig, name, caption)


def rest_slice(states, box, rows: int) -> Slice:
    """The (x, ẋ) slice of the figures of 7.4 with every other state at rest (0), over
    ``box`` = ((x_lo, ẋ_lo), (x_hi, ẋ_hi)); ``states``: the model's state names."""
    states = tuple(states)
    axes = (states.index("x"), states.index("xd"))
    fixed = {k: 0.0 for k in range(len(states)) if k not in axes}
    return Slice(axes, tuple(box[0]), tuple(box[1]), fixed, rows=rows)


# --quick's bisection on c* in the inner alternation's step (B) (Algorithm 7.1): 10 %,
# as the full runs' funnels use, instead of the base 1 % (measured: capture-impacts
# --quick spent 112 of 168 s in 34 bisection probes)
QUICK_BISECTION_REL_TOL = 0.1

# --quick's inner basins (twelfth session; InnerOptions fields): one alternation iteration
# (QUICK_MAX_ITERS; the full runs' funnels use one too); step (B) finds c₀ = min ∫V with
# γ ≤ −margin and probes c₀(1 + 5 %) (the bisection's 10 % guarantee in two solves instead
# of five); no program solved twice (the level search's last probe is the alternation's
# first step (A)); the certificate first with the multipliers of step (B) (a smaller
# program; impacts: the free one failed numerically, 12–21 s); program (R)'s bisection on
# log κ in 3 solves (κ ∈ [1, 64]: its first midpoint, κ = 8, where 6 found 6.17)
QUICK_MAX_ITERS = 1
QUICK_INNER = {"volume_search": "direct", "reuse_solves": True, "certify_fixed_first": True,
               "goal_bisection_evals": 3}

# The full runs' 1-step funnel of degree 2 + 4 (ninth session): solved in τ = t/T, one
# alternation iteration with a 10 % bisection on c*, warm-started from the 2 + 2 funnel
# solved in t with the base options (four iterations, 1 % bisection); for
# ``run_centroidal_study(funnel_options=…)``
FUNNEL_2_4 = {"time_degree": 4, "unit_time": True, "max_iters": 1, "bisection_rel_tol": 0.1,
              "warm_time_degree": 2,
              "warm_options": {"unit_time": False, "max_iters": 4, "bisection_rel_tol": 1e-2}}


def with_funnel(inner, funnel_options: dict) -> list:
    """Per-N inner options for ``run_chain``: ``inner`` at N = 0, ``inner`` changed by
    ``funnel_options`` (e.g. FUNNEL_2_4) for the funnels N ≥ 1."""
    from dataclasses import replace

    return [inner, replace(inner, **funnel_options)]


def run_centroidal_study(ctx, model, *, slice_box, outer_degree,
                         quick_outer_degree: int | tuple,
                         inner_steps: int = 1, quick_inner_steps: int | None = None,
                         full_outer_margin=0.0, degree_target: int = 6,
                         outer_kind: str = "sos", outer_relax: tuple | None = None,
                         outer_step_discount: float = 0.0, outer_goal_degree: int | None = None,
                         outer_eliminate: bool = True,
                         inner_time_degree: int = 2,
                         inner_linkage_degree: int = 2, inner_homogeneous: bool = False,
                         inner_unit_time: bool = False, funnel_options: dict | None = None,
                         inner_warm_time_degree: int | None = None,
                         name: str) -> None:
    """0- and 1-step basins of a centroidal model of 7.4 on the (x, ẋ) slice with every other
    state at 0 (Figures 7-4, 7-6, 7-8). An outer basin whose certificate fails is
    re-solved by :func:`~..verify.capture.pipeline.outer_fallbacks`; the full run backs
    the outer programs off by ``full_outer_margin`` from the start (--quick solves them
    at ``quick_outer_degree``, unbacked, dense SOS; a tuple gives one degree per N), uses
    the Gram cone ``outer_kind`` ("sos", "sdsos", "dsos") for them (or,
    ``outer_relax = (size, kind)``, only for their Gram blocks of at least ``size``
    monomials; a tuple of kinds / a list of
    relaxes / a tuple of degrees or margins gives one per N), the (O2) programs' discount β
    (``outer_step_discount``), linkage goal degree (``outer_goal_degree``) and impulse
    elimination (``outer_eliminate``; all
    :class:`~..verify.capture.outer.OuterOptions`, also in --quick), and the inner funnels' degree
    ``inner_time_degree`` in t with the step condition (7.7) at ``inner_linkage_degree``
    (--quick: dense SOS, degree 2 in t, (7.7) at 2), homogeneous in x when
    ``inner_homogeneous`` (:attr:`~..verify.capture.inner.InnerOptions.homogeneous`, also in
    --quick), solved in τ = t/T when ``inner_unit_time`` (``InnerOptions.unit_time``, also
    in --quick), warm-started from the funnel of degree ``inner_warm_time_degree`` in t (full
    run; ``InnerOptions.warm_time_degree``); ``funnel_options``: InnerOptions fields that the full run
    changes for N ≥ 1 (e.g. fewer alternation iterations than N = 0's 4)."""
    from ..verify.capture.inner import InnerOptions
    from ..verify.capture.outer import OuterOptions

    steps = 1
    if ctx.quick and quick_inner_steps is not None:
        inner_steps = quick_inner_steps
    inner = InnerOptions(radius=3.0, max_iters=QUICK_MAX_ITERS if ctx.quick else 4,
                         bisection_rel_tol=QUICK_BISECTION_REL_TOL if ctx.quick
                         else InnerOptions.bisection_rel_tol,
                         time_degree=2 if ctx.quick else inner_time_degree,
                         linkage_degree=2 if ctx.quick else inner_linkage_degree,
                         homogeneous=inner_homogeneous, unit_time=inner_unit_time,
                         warm_time_degree=None if ctx.quick else inner_warm_time_degree,
                         **(QUICK_INNER if ctx.quick else {}))
    if not ctx.quick and funnel_options:
        inner = with_funnel(inner, funnel_options)
    kinds = outer_kind if isinstance(outer_kind, (tuple, list)) else (outer_kind,)
    relaxes = outer_relax if isinstance(outer_relax, list) else [outer_relax]
    degree = quick_outer_degree if ctx.quick else outer_degree
    degrees = degree if isinstance(degree, (tuple, list)) else (degree,)
    margins = (full_outer_margin if isinstance(full_outer_margin, (tuple, list))
               else (full_outer_margin,))
    outer = [OuterOptions(degree=degrees[min(N, len(degrees) - 1)], radius=1.5,
                          margin=0.0 if ctx.quick else margins[min(N, len(margins) - 1)],
                          kind="sos" if ctx.quick else kinds[min(N, len(kinds) - 1)],
                          relax=None if ctx.quick else relaxes[min(N, len(relaxes) - 1)],
                          step_discount=outer_step_discount if N else 0.0,
                          goal_degree=outer_goal_degree if N else None,
                          eliminate=outer_eliminate)
             for N in range(steps + 1)]
    sl = rest_slice(model.states, slice_box, rows=200 if ctx.quick else 800)
    ctx.parameters.update({"model": model.name, **model.parameters, "inner": repr(inner),
                           "outer": repr(outer)})
    ins, outs, reports = run_model(ctx, model, steps, inner, outer, sl,
                                   samples=60 if ctx.quick else 300, inner_steps=inner_steps)
    if len(ins) < steps + 1:
        ctx.notes.append(f"inner basins computed for N <= {len(ins) - 1} only"
                         + (" (--quick)" if ctx.quick else ""))
    for N in range(len(ins), inner_steps + 1):
        ctx.check(f"inner_certificate_{N}", False,
                  f"the inner {N}-step basin could not be built (see the notes)")
    for N, ob in enumerate(outs):
        if N >= len(ins):
            ctx.metric(f"outer_area_{N}", area(basin_rows(outs[:N + 1], sl), sl))
            ctx.metric(f"outer_solve_time_s_{N}", ob.solve_time_s)
            ctx.metric(f"degrees_{N}", {"outer": ob.degrees})
            ctx.metric(f"outer_resolved_{N}", ob.resolved)
            ctx.check(f"outer_certificate_{N}", ob.verified, ob.message)
    record_common(ctx, reports)
    record_degrees(ctx, ins, outs, degree_target)
    plot_slices(ctx, model, ins, outs, sl, name,
                f"{model.name}: inner (solid) and outer (dashed) basins, slice at rest")
