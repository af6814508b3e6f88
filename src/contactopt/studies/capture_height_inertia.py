"""capture-height-inertia: 0- and 1-step inner and outer basins of the variable-height and
rotational-inertia model (thesis 7.4.4, Figure 7-8) on the (x, ẋ) slice with every other
state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, and ``policy_capture_rate_inside_inner``,
``captured_outside_outer``. Certificates are saved in the run folder and re-checked.
"""
from __future__ import annotations

from ..robots.capture_models import height_inertia_capture
from .capture_common import run_centroidal_study
from .contract import Study, StudyRun


def run(ctx: StudyRun) -> None:
    # full: (O1)/(O2) at degree 4 with SDSOS Gram blocks backed off by 1e-5 (dense SOS (O1)
    # at degree 4 did not finish in 25 min, 5.3 GiB); inner funnel V_1 homogeneous, of degree
    # 2 + 2 in t (the free funnel was an empty set, min V_1 = 1.007), one alternation
    # iteration with a 10 % bisection on c* (each funnel solve takes ~90 s under load: four
    # iterations, or one at 1 %, did not finish within a 40-min run)
    run_centroidal_study(ctx, height_inertia_capture(), slice_box=((-1.0, -3.0), (1.0, 3.0)),
                         outer_degree=4, quick_outer_degree=2, inner_steps=1,
                         quick_inner_steps=0, degree_target=4, outer_kind="sdsos",
                         full_outer_margin=1e-5, inner_homogeneous=True,
                         funnel_options={"max_iters": 1, "bisection_rel_tol": 0.1},
                         name="height_inertia_basins")


STUDY = Study(
    name="capture-height-inertia",
    description="capture basins: variable height and rotational inertia (7.4.4)",
    run=run)
