"""capture-impacts: 0- and 1-step inner and outer basins of the variable-height model
with impacts (thesis 7.4.3, Figure 7-6) on the (x, ẋ) slice with every other state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, ``outer_resolved_N``, and
``policy_capture_rate_inside_inner``, ``captured_outside_outer``. Certificates are saved in
the run folder and re-checked.

Full run: (O1) at degree 6 (Gram blocks of ≥ 60 monomials SDSOS, backed off by 1e-5); (O2)
at degree 4, dense SOS, not backed off (measured so: solved, certificate valid), with the impulse eliminated from the linkage
and the discount β = ω, linked to a degree-2 (O1) (``outer0_goal2``: the eliminated goal
has 3 × the degree of V₀, 18 for the degree-6 one). Degree-2 (O2)s of this model certify
only V ≡ 0 (with Λ kept or eliminated: ``outer_resolved_1`` false in --quick, whose 1-step
outer basin is then all of X), and the degree-6 (O2) that finishes here (all SDSOS) is
nearly trivial (union 11.74 of 12): measured in docs/capture.md. The 1-step inner funnel
goes through program (R) (Λ eliminated, S-procedure on the goal set), degree 2 in x and 2
in t: with 4 in t it was never strictly feasible from this (O2)'s frame (γ 0.761; with 2,
γ −3.56).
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
                         outer_step_discount=model.parameters["gravity"] ** 0.5
                         / model.parameters["height"] ** 0.5,
                         outer_goal_degree=2,
                         name="impacts_basins")


STUDY = Study(
    name="capture-impacts", description="capture basins: variable height with impacts (7.4.3)",
    run=run)
