"""capture-impacts: 0- and 1-step inner and outer basins of the variable-height model
with impacts (thesis 7.4.3, Figure 7-6) on the (x, ẋ) slice with every other state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, ``outer_resolved_N``, and
``policy_capture_rate_inside_inner``, ``captured_outside_outer``. Certificates are saved in
the run folder and re-checked.

Full run (seventh session): (O1) at degree 6 (Gram blocks of ≥ 60 monomials SDSOS),
(O2) at degree 6 all SDSOS, both backed off by 1e-5; (O2) with the impulse eliminated
(Λ* = −h₀/h₁), discounted by β = ω and linked (``outer_goal_degree=2``) to a degree-2 (O1)
(``outer0_goal2``; the eliminated goal has 3 × the degree of V₀). The degree-4 dense (O2)
of the sixth session (Λ kept, linked to a degree-4 (O1)) was tighter (union 5.549) but
below the degree target; the degree-6 one is nearly trivial (docs/capture.md). The 1-step
inner funnel goes through program (R) (Λ eliminated, S-procedure on the goal set), degree
2 in x, homogeneous (``inner_homogeneous``: with free constant terms the funnel ended an
empty set), 4 in t (ninth session, ``FUNNEL_2_4``): solved in τ = t/T with one alternation
iteration, warm-started from the 2 + 2 funnel (solved in t, four iterations). In t and
from the κ-shrunk balancing barrier the 2 + 4 start was not strictly feasible for step (A)
(γ 1.53, then solver failures); in τ from the 2 + 2 funnel it is (γ −0.041).
"""
from __future__ import annotations

import math

from ..robots.capture_models import impact_capture
from .capture_common import FUNNEL_2_4, run_centroidal_study
from .contract import Study, StudyRun


def run(ctx: StudyRun) -> None:
    model = impact_capture()
    omega = math.sqrt(model.parameters["gravity"] / model.parameters["height"])
    run_centroidal_study(ctx, model, slice_box=((-1.0, -3.0), (1.0, 3.0)),
                         outer_degree=6, quick_outer_degree=2, inner_steps=1,
                         quick_inner_steps=1, full_outer_margin=1e-5,
                         outer_kind=("sos", "sdsos"), outer_relax=[(60, "sdsos"), None],
                         outer_goal_degree=2, outer_eliminate=True,
                         outer_step_discount=omega, inner_time_degree=2,
                         inner_homogeneous=True, funnel_options=FUNNEL_2_4,
                         name="impacts_basins")


STUDY = Study(
    name="capture-impacts", description="capture basins: variable height with impacts (7.4.3)",
    run=run)
