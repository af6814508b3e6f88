"""The control studies run end to end (--quick) and pass their own checks."""
import pytest


def test_biped_stand_push_quick(run_study):
    code, metrics, out = run_study("biped-stand-push")
    assert code == 0
    assert metrics["success"] and metrics["recovered_fraction"] >= 0.75
    assert metrics["qp_solve_time_median_s"] < 5e-4
    assert metrics["qp_failures"] == 0
    assert (out / "push_tracking.png").exists()


def test_five_link_walk_tracked_quick(run_study):
    """Hybrid DIRCON gait + tracking over two steps (a few minutes: the gait solve)."""
    code, metrics, _ = run_study("five-link-walk-tracked")
    assert metrics["checks"]["gait_dynamically_feasible"]
    assert metrics["steps_completed"] == 2 and metrics["max_pitch_error_rad"] < 0.02
    assert metrics["qp_failures"] == 0 and metrics["lqr_jumps"] == 2
    assert abs(metrics["cost_of_transport_increase"]) <= 0.06
    assert metrics["success"] and code == 0
