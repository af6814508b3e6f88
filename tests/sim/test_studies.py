"""The sim studies run end to end (--quick) and their metrics match the closed forms."""
import json

import numpy as np
import pytest

from contactopt.cli import main
from contactopt.robots import BlockParams, RimlessWheelParams

G = 9.81


def _run(name, tmp_path):
    out = tmp_path / name
    assert main(["run", name, "--quick", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is True and all(metrics["checks"].values())
    assert (out / "report.html").exists()
    return metrics, out


def test_sim_block_study(tmp_path):
    m, out = _run("sim-block", tmp_path)
    v0, mu, h = 2.0, BlockParams().mu, 1e-3
    assert m["block_stop_time_closed_form_s"] == pytest.approx(v0 / (mu * G))
    assert m["block_stop_distance_closed_form"] == pytest.approx(v0 ** 2 / (2 * mu * G))
    assert abs(m["block_stop_time_s"] - v0 / (mu * G)) <= h
    assert abs(m["block_stop_distance"] - v0 ** 2 / (2 * mu * G)) <= v0 * h
    assert m["ball_impact_time_closed_form_s"] == pytest.approx(np.sqrt(2 / G))
    assert abs(m["ball_impact_time_s"] - np.sqrt(2 / G)) <= 2 * h
    assert 0.0 <= m["ball_max_penetration"] <= 1e-9
    assert (out / "block_timestepping.npz").exists() and (out / "block_and_ball.png").exists()


def test_sim_rimless_wheel_study(tmp_path):
    m, _ = _run("sim-rimless-wheel", tmp_path)
    p = RimlessWheelParams()
    a, g = np.pi / 8, 0.08
    J = p.inertia + p.mass * p.spoke_length ** 2
    rho = (p.inertia + p.mass * p.spoke_length ** 2 * np.cos(2 * a)) / J
    K = 4 * p.mass * G * p.spoke_length * np.sin(a) * np.sin(g) / J
    w_star = rho * np.sqrt(K / (1 - rho ** 2))
    assert m["limit_cycle_post_impact_rate_closed_form"] == pytest.approx(w_star, rel=1e-12)
    assert abs(m["limit_cycle_post_impact_rate"] - w_star) <= 1e-6
    assert abs(m["timestepping_post_impact_rate"] - w_star) <= 0.01 * w_star
    # the point-mass formula of MODELS.md is the I = 0 limit, not this wheel's
    point = np.sqrt(4 * G * np.sin(a) * np.sin(g)) / np.tan(2 * a)
    assert m["closed_form_point_mass_hub"] == pytest.approx(point)
    assert abs(m["limit_cycle_post_impact_rate"] - point) > 0.1


def test_sim_impacts_study(tmp_path):
    m, out = _run("sim-impacts", tmp_path)
    for case in ("a", "b"):
        assert m[f"case_{case}_impulse_n"] == pytest.approx(m[f"case_{case}_impulse_n_hand"],
                                                            rel=1e-12)
        assert m[f"case_{case}_impulse_t"] == pytest.approx(m[f"case_{case}_impulse_t_hand"],
                                                            rel=1e-9)
    assert m["case_a_phases"] == "0:slip- → 0:stick"
    assert m["case_b_phases"] == "0:slip- → 0:slip+"
    assert m["two_corner_sequential_outcomes"] == 2
    assert (out / "routh_paths.png").stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sim-block", "sim-rimless-wheel", "sim-impacts"])
def test_full_sim_studies(name, tmp_path):
    out = tmp_path / name
    assert main(["run", name, "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is True and metrics["quick"] is False
