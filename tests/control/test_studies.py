"""The control studies run end to end (--quick) and pass their own checks."""
import json

import pytest

from contactopt.cli import main


def test_biped_stand_push_quick(tmp_path):
    out = tmp_path / "push"
    assert main(["run", "biped-stand-push", "--quick", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] and metrics["recovered_fraction"] >= 0.75
    assert metrics["qp_solve_time_median_s"] < 5e-4
    assert metrics["qp_failures"] == 0
    assert (out / "push_tracking.png").exists()


@pytest.mark.slow
def test_five_link_walk_tracked_quick(tmp_path):
    """Hybrid DIRCON gait + tracking over two steps (a few minutes: the gait solve)."""
    out = tmp_path / "walk"
    code = main(["run", "five-link-walk-tracked", "--quick", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["checks"]["gait_dynamically_feasible"]
    assert metrics["steps_completed"] == 2 and metrics["max_pitch_error_rad"] < 0.02
    assert metrics["qp_failures"] == 0 and metrics["lqr_jumps"] == 2
    assert code == (0 if metrics["success"] else 1)
