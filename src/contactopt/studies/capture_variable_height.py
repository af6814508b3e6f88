"""capture-variable-height: 0- and 1-step inner and outer basins of the variable-height model
(thesis 7.4.2, Figure 7-4) on the (x, ẋ) slice with every other state at rest.

Metrics per N: ``inner_area_N``, ``outer_area_N`` (slice areas in |x| ≤ 1, |ẋ| ≤ 3),
``solve_time_s_N``, ``degrees_N``, and ``policy_capture_rate_inside_inner``,
``captured_outside_outer``. Certificates are saved in the run folder and re-checked.
"""
from __future__ import annotations

from ..robots.capture_models import variable_height_capture
from .capture_common import run_centroidal_study
from .contract import Study, StudyRun


def run(ctx: StudyRun) -> None:
    run_centroidal_study(ctx, variable_height_capture(), slice_box=((-1.0, -3.0), (1.0, 3.0)),
                         outer_degree=4, quick_outer_degree=4, inner_steps=1,
                         quick_inner_steps=0,
                         name="variable_height_basins")


STUDY = Study(
    name="capture-variable-height", description="capture basins: variable-height model (7.4.2)",
    run=run)
