"""The control studies run end to end (--quick) and pass their own checks."""
import json

from contactopt.cli import main


def test_biped_stand_push_quick(tmp_path):
    out = tmp_path / "push"
    assert main(["run", "biped-stand-push", "--quick", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] and metrics["recovered_fraction"] >= 0.75
    assert metrics["qp_solve_time_median_s"] < 5e-4
    assert metrics["qp_failures"] == 0
    assert (out / "push_tracking.png").exists()
