"""capture-impacts: 0- and 1-step inner and outer basins of the variable-height model
with impacts (thesis 7.4.3, Figure 7-6) on the (x, ẋ) slice with every other state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, and ``policy_capture_rate_inside_inner``,
``captured_outside_outer``. Certificates are saved in the run folder and re-checked.
An outer basin whose certificate fails is re-solved (``pipeline.outer_fallbacks``): the
degree-4 (O2) ends "AlmostSolved" (Gram eigenvalue −1.1e-6) unbacked and a solver error
backed off; the 1-step outer basin is then a degree-2 (O2) one, chained on the degree-4
(O1). The full run backs the outer programs off by 1e-5 from the start: (O1) so backed
off gives the volume-proxy frame from which the 1-step inner funnel starts (measured in
docs/capture.md; unbacked, no start was strictly feasible).
"""
from __future__ import annotations

from ..robots.capture_models import impact_capture
from .capture_common import run_centroidal_study
from .contract import Study, StudyRun


def run(ctx: StudyRun) -> None:
    run_centroidal_study(ctx, impact_capture(), slice_box=((-1.0, -3.0), (1.0, 3.0)),
                         outer_degree=4, quick_outer_degree=2, inner_steps=1,
                         quick_inner_steps=1, full_outer_margin=1e-5,
                         name="impacts_basins")


STUDY = Study(
    name="capture-impacts", description="capture basins: variable height with impacts (7.4.3)",
    run=run)
