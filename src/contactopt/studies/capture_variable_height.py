"""capture-variable-height: 0- and 1-step inner and outer basins of the variable-height model
(thesis 7.4.2, Figure 7-4) on the (x, ẋ) slice with every other state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, and ``policy_capture_rate_inside_inner``,
``captured_outside_outer``. Certificates are saved in the run folder and re-checked.
"""
from __future__ import annotations

from ..robots.capture_models import variable_height_capture
from .capture_common import FUNNEL_2_4, run_centroidal_study
from .contract import Study, StudyRun


def run(ctx: StudyRun) -> None:
    # full: outer degree 6 backed off by 1e-5, (O1) with its 70 × 70 blocks SDSOS (247 s),
    # (O2) all SDSOS (its 5 × 126 + 16 × 56 blocks dense did not finish in 28 min, 4.8 GB);
    # the inner funnel V_1 homogeneous of degree 2 in x + 4 in t, solved in τ = t/T with one
    # alternation iteration (10 % bisection on c*), warm-started from the 2 + 2 funnel
    # (solved in t, four iterations: the seventh session's committed funnel). Before: the
    # free 2 + 4 funnel was certified but empty (min V_1 = 1.46), the homogeneous 2 + 4 one
    # in t did not finish in 20 min. --quick: outer degree 4 SOS at N = 0, 2 at N = 1
    # (measured at load 2-3.5: with 4 at N = 1 too, 227 s of CPU, 290 s in that (O2),
    # outer area 5.33 of the box's 12; now 26 s, the degree-2 N = 1 basin the whole
    # box), inner N = 0
    run_centroidal_study(ctx, variable_height_capture(), slice_box=((-1.0, -3.0), (1.0, 3.0)),
                         outer_degree=6, quick_outer_degree=(4, 2), inner_steps=1,
                         quick_inner_steps=0, full_outer_margin=1e-5,
                         outer_kind=("sos", "sdsos"), outer_relax=[(60, "sdsos"), None],
                         inner_time_degree=2, inner_homogeneous=True,
                         funnel_options=FUNNEL_2_4, name="variable_height_basins")


STUDY = Study(
    name="capture-variable-height", description="capture basins: variable-height model (7.4.2)",
    run=run)
