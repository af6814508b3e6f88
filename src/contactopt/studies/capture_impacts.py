"""capture-impacts: 0- and 1-step inner and outer basins of the variable-height model
with impacts (thesis 7.4.3, Figure 7-6) on the (x, ẋ) slice with every other state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, ``outer_resolved_N``, and
``policy_capture_rate_inside_inner``, ``captured_outside_outer``. Certificates are saved in
the run folder and re-checked.

Full run: (O1) at degree 6 (Gram blocks of ≥ 60 monomials SDSOS, backed off by 1e-5); (O2)
at degree 4, dense SOS, unbacked, linked (``outer_goal_degree=4``) to a degree-4 (O1)
(``outer0_goal4``) with the impulse kept (h = 0 an equality of the linkage, as printed):
1-step union 5.549 against 7.333 with Λ eliminated (whose goal has 3 × the degree of V₀,
so it had to be linked to a degree-2 (O1)) and β = ω. Linked to the degree-6 (O1) itself
(goal of degree 12), (O2) failed its checks at degrees 4 and 6; degree-2 (O2)s of this
model certify only V ≡ 0 (``outer_resolved_1`` false in --quick, whose 1-step outer basin
is then all of X); the degree-6 (O2) that finishes (all SDSOS) is nearly trivial (union
11.74 of 12): docs/capture.md. The 1-step inner funnel goes through program (R) (Λ
eliminated, S-procedure on the goal set), degree 2 in x and 2 in t (with 4 in t it was
never strictly feasible from an (O2) frame: γ 0.761).
"""
from __future__ import annotations

from ..robots.capture_models import impact_capture
from .capture_common import run_centroidal_study
from .contract import Study, StudyRun


def run(ctx: StudyRun) -> None:
    model = impact_capture()
    run_centroidal_study(ctx, model, slice_box=((-1.0, -3.0), (1.0, 3.0)),
                         outer_degree=(6, 4), quick_outer_degree=2, inner_steps=1,
                         quick_inner_steps=1, full_outer_margin=(1e-5, 0.0),
                         outer_relax=[(60, "sdsos"), None],
                         outer_goal_degree=4, outer_eliminate=False,
                         name="impacts_basins")


STUDY = Study(
    name="capture-impacts", description="capture basins: variable height with impacts (7.4.3)",
    run=run)
