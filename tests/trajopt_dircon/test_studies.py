"""The dircon-accuracy and five-link-walk studies, --quick, through the CLI."""
import json

import pytest

from contactopt.cli import main


def run_quick(name, tmp_path):
    out = tmp_path / name
    status = main(["run", name, "--quick", "--out", str(out)])
    return status, json.loads((out / "metrics.json").read_text()), out


def test_dircon_accuracy_quick(tmp_path):
    status, m, out = run_quick("dircon-accuracy", tmp_path)
    assert status == 0 and m["success"], m["checks"]
    assert m["dircon_error_order"] >= 2.8
    assert m["dircon_max_drift"] < 1e-9 < m["accel_only_max_drift"]
    assert m["overconstrained_infeasible"] is True
    x, y = m["pendulum_final_xy_finest"]
    assert x == pytest.approx(0.40805, abs=1e-3) and y == pytest.approx(-0.28896, abs=1e-3)
    for key in ("solve_time_s", "iterations", "dynamics_residual"):
        assert key in m
    assert (out / "error_vs_h.png").stat().st_size > 10000


def test_five_link_walk_quick(tmp_path):
    status, m, out = run_quick("five-link-walk", tmp_path)
    assert status == 0 and m["success"], m["checks"]
    assert m["step_length"] == pytest.approx(0.3, abs=1e-6)
    assert m["max_manifold_violation"] < 1e-6 and m["seeds_converged"] >= 1
    assert 1.0 - 1e-6 <= m["duration_s"] <= 2.0 + 1e-6
    assert (out / "gait.json").exists() and (out / "gait.npz").exists()
