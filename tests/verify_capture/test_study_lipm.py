"""The capture-lipm study end to end through the CLI (--quick)."""
import json

import pytest

from contactopt.cli import main


def test_capture_lipm_quick_runs_and_passes_its_checks(tmp_path):
    code = main(["run", "capture-lipm", "--quick", "--out", str(tmp_path)])
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert code == 0 and metrics["success"], metrics["checks"]
    assert metrics["policy_capture_rate_inside_inner"] == 1.0
    assert metrics["captured_outside_outer"] == 0
    for N in (0, 1):
        exact = metrics[f"exact_area_{N}"]
        assert metrics[f"inner_area_{N}"] <= exact * 1.002
        assert metrics[f"outer_area_{N}"] >= exact * 0.998
    assert abs(metrics["outer_area_0"] - metrics["exact_area_0"]) < 0.02 * metrics["exact_area_0"]
    assert abs(metrics["inner_area_0"] - metrics["exact_area_0"]) < 0.05 * metrics["exact_area_0"]
    for name in ("inner0", "outer0", "inner1", "outer1"):
        assert (tmp_path / f"{name}.cert.json").exists()
    assert (tmp_path / "lipm_basins.png").exists()
    # --quick runs below issue 9's degree 6 (outer 4, inner 2 in x + 2 in t) and says so
    assert (metrics["degree_target"], metrics["outer_degree_max"],
            metrics["inner_degree_max"], metrics["degree_target_met"]) == (6, 4, 4, False)


@pytest.mark.slow
def test_capture_lipm_full_within_2pct_and_sound(tmp_path):
    """The full study (about 5–14 minutes on 2 shared cores). Measured: inner 99.7 / 98.0 /
    98.9 % and outer 100.0 % of the exact areas for N = 0, 1, 2 (docs/capture.md)."""
    main(["run", "capture-lipm", "--out", str(tmp_path)])
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    failed = {k for k, ok in metrics["checks"].items() if not ok}
    assert not failed and metrics["success"], failed
    for N in (0, 1, 2):
        exact = metrics[f"exact_area_{N}"]
        assert abs(metrics[f"outer_area_{N}"] - exact) <= 0.02 * exact
        assert 0.98 * exact <= metrics[f"inner_area_{N}"] <= exact * 1.002
    assert metrics["policy_capture_rate_inside_inner"] == 1.0
    assert metrics["captured_outside_outer"] == 0
    # degree 6: outer (O1)/(O2) V of degree 6, inner V_N quadratic in x and quartic in t
    assert (metrics["outer_degree_max"], metrics["inner_degree_max"]) == (6, 6)
    assert metrics["degree_target_met"]
