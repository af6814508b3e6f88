"""climb-step-tracked --quick: the climb planned by hybrid DIRCON, executed by the
constrained/jump LQR + QP controller in the time stepper. Slow: the plan alone is an IPOPT
solve of several minutes here; the tracking adds a 3.4 s simulation at 2 kHz. It fails
while the plan misses its own knots (climb-step's integration_error): tracked to 0.011
until the right touchdown, then the foot lands 1.2 cm high and the robot falls."""
import json

import pytest

from contactopt.cli import main


@pytest.mark.slow
def test_climb_step_tracked_quick(tmp_path):
    out = tmp_path / "climb_tracked"
    code = main(["run", "climb-step-tracked", "--quick", "--out", str(out)])
    m = json.loads((out / "metrics.json").read_text())
    assert m["checks"]["plan_feasible"], m["checks"]
    assert m["lqr_jumps"] >= 1                       # the left touchdown's impact
    assert m["final_height_gain"] > 0.9 * m["nominal_height_gain"] > 0.27
    assert m["feet_on_step"] and m["max_tracking_error"] < 0.1
    assert m["qp_failures"] == 0 and m["qp_solve_time_median_s"] < 1e-3
    assert code == (0 if m["success"] else 1)
