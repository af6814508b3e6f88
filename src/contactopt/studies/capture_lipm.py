"""capture-lipm: 0-, 1- and 2-step inner and outer basins of the LIPM against the exact
regions of Koolen et al. (thesis 7.4.1, Figure 7-3 with the exact boundaries drawn).

Metrics per N: ``inner_area_N``, ``outer_area_N``, ``exact_area_N`` in the box |x| ≤ 1,
|ẋ| ≤ 3, ``max_boundary_gap_N`` (largest distance along x between either approximation's
boundary and the exact one), ``solve_time_s_N``; and ``policy_capture_rate_inside_inner``,
``captured_outside_outer``. Every basin's certificate is saved in the run folder and
re-checked from the file. ``--quick``: N ≤ 1, degree 4 outer, fewer iterations and samples.
"""
from __future__ import annotations

from ..robots.capture_models import LipmParams, lipm_capture
from ..verify.capture.exact import exact_area, exact_row
from ..verify.capture.inner import InnerOptions
from ..verify.capture.outer import OuterOptions
from ..verify.capture.slices import Slice, basin_rows, boundary_gap, reference_rows
from .capture_common import plot_slices, record_common, record_degrees, run_model
from .contract import Study, StudyRun

BOX = Slice((0, 1), (-1.0, -3.0), (1.0, 3.0), rows=1200)


def run(ctx: StudyRun) -> None:
    p = LipmParams()
    model = lipm_capture(p)
    steps = 1 if ctx.quick else 2
    # full: a long ball (the barriers must be long along the stable direction), degree 4 in
    # t, and the step condition of Appendix 7.A at degree 8 (q_V = (1 + zᵀz)³; see
    # verify/capture/linkage.py); quick: the cheap degree-2 condition
    inner = InnerOptions(radius=6.0 if ctx.quick else 10.0, max_iters=3 if ctx.quick else 12,
                         time_degree=2 if ctx.quick else 4, rel_tol=1e-2 if ctx.quick else 1e-3,
                         linkage_degree=2 if ctx.quick else 8,
                         bisection_rel_tol=1e-2 if ctx.quick else 2e-3)
    outer = OuterOptions(degree=4 if ctx.quick else 6, radius=1.5)
    sl = Slice(BOX.axes, BOX.lower, BOX.upper, rows=200 if ctx.quick else 1200)
    ctx.parameters.update({"model": model.name, **model.parameters, "steps": steps,
                           "inner": repr(inner), "outer": repr(outer)})
    ins, outs, reports = run_model(ctx, model, steps, inner, outer, sl,
                                   samples=100 if ctx.quick else 600)
    record_common(ctx, reports, prefix="")
    record_degrees(ctx, ins, outs, target=6)
    refs = []
    for N, rep in enumerate(reports):
        ref = reference_rows(exact_row(p, N), sl)
        refs.append(ref)
        exact = exact_area(p, N)
        ctx.metric(f"exact_area_{N}", exact)
        gap = max(boundary_gap(basin_rows(ins[:N + 1], sl), ref),
                  boundary_gap(basin_rows(outs[:N + 1], sl), ref))
        ctx.metric(f"max_boundary_gap_{N}", gap)
        tol = 2e-3 * exact + 2 * sl.row_height
        ctx.check(f"inner_inside_exact_{N}", rep.inner_area <= exact + tol,
                  f"inner {rep.inner_area:.4f} vs exact {exact:.4f}")
        ctx.check(f"outer_contains_exact_{N}", rep.outer_area >= exact - tol,
                  f"outer {rep.outer_area:.4f} vs exact {exact:.4f}")
        if not ctx.quick:
            for kind, value in (("inner", rep.inner_area), ("outer", rep.outer_area)):
                rel = abs(value - exact) / exact
                ctx.check(f"{kind}_within_2pct_{N}", rel <= 0.02,
                          f"{kind} area {value:.4f} is {100 * rel:.2f}% from exact {exact:.4f}")
    plot_slices(ctx, model, ins, outs, sl, "lipm_basins",
                "LIPM inner (solid) and outer (dashed) basins with the exact regions (dotted)",
                exact=[(lambda N: exact_row(p, N))(N) for N in range(steps + 1)])


STUDY = Study(name="capture-lipm",
              description="LIPM N-step capture basins (7.4.1), inner/outer vs exact (Koolen)",
              run=run)
