"""biped-walk-tracked --quick: the 5.4.1 toe/heel gait tracked over two steps by the QP
controller on the constrained/jump LQR in the time stepper (53 s at load 2: the
graded-mesh gait solve and the LQR design; in the default suite). The model itself is
tested cheaply in
tests/trajopt_dircon/test_biped_walk.py."""
import json

import numpy as np
import pytest

from contactopt.studies import biped_walk_tracked as bwt
from contactopt.studies.contract import StudyRun


def test_biped_walk_tracked_quick(tmp_path):
    run = StudyRun(study=bwt.STUDY.name, out=tmp_path / "track", quick=True)
    bwt.STUDY.run(run)
    m = json.loads(run.write().read_text())
    assert m["checks"]["gait_dynamically_feasible"] and m["gait_worst_residual"] < 1e-6
    assert m["steps_completed"] == m["heel_strikes_planned"] == 2
    assert m["checks"]["pelvis_stays_up"] and m["qp_failures"] == 0
    assert m["lqr_jumps"] == 3                 # heel strike, toe strike, heel strike
    assert m["distance_nominal_m"] == pytest.approx(0.8, abs=1e-6)
    assert m["distance_executed_m"] == pytest.approx(0.8, abs=0.02)
    # measured −1.9% over two steps (0.326 → 0.320), max pitch error 7e-4 rad
    assert m["checks"]["cost_of_transport_within_3_percent"]
    assert abs(m["cost_of_transport_increase"]) <= 0.03
    assert m["max_pitch_error_rad"] < 0.02 and m["max_joint_error_rad"] < 0.05
    assert m["qp_solve_time_median_s"] < 5e-4
    assert np.isfinite(m["qp_solve_time_p99_s"])
    assert m["success"] == all(m["checks"].values())
