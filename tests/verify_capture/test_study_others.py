"""The capture studies of the extended models (7.4.2–7.4.4) end to end through the CLI:
--quick variants, all three in the default suite (user CPU on 2 shared cores: variable
height about 26 s, height + inertia 71 s and impacts 78 s since the quick inner settings
of capture_common.QUICK_INNER (120 s and 128 s before); --quick bisects c* to 10 % and
solves the variable-height model's 1-step outer basin at degree 2, its 0-step one at 4)."""
import json

import pytest

from contactopt.cli import main

# about 180 s in CI (measured, twelfth session): run first (tests/conftest.py)
pytestmark = pytest.mark.long(180)


@pytest.mark.parametrize("study", [
    "capture-variable-height", "capture-impacts", "capture-height-inertia"])
def test_quick_capture_study_passes_its_checks(study, tmp_path):
    code = main(["run", study, "--quick", "--out", str(tmp_path)])
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert code == 0 and metrics["success"], metrics["checks"]
    assert metrics["policy_capture_rate_inside_inner"] == 1.0
    assert metrics["captured_outside_outer"] == 0
    # the LIPM's exact 0-step area in the same box (0.5998): an outer basin of a model
    # with more control authority cannot be smaller
    assert metrics["outer_area_0"] >= 0.5998 * 0.99
    assert metrics["inner_area_0"] > 0
    assert (tmp_path / "inner0.cert.json").exists() and (tmp_path / "outer1.cert.json").exists()
    # issue 9's degree target is recorded against what --quick used (below it)
    assert metrics["degree_target"] == (4 if study == "capture-height-inertia" else 6)
    assert metrics["outer_degree_max"] == max(metrics[f"degrees_{N}"]["outer"]["V"]
                                              for N in (0, 1))
    assert not metrics["degree_target_met"]
    if study == "capture-impacts":
        # the inner 1-step basin through program (R) (impulse eliminated), certified
        assert metrics["checks"]["inner_certificate_1"]
        assert (tmp_path / "inner1.cert.json").exists()
        assert metrics["degrees_1"]["inner"]["goal_R"] >= 4
        # homogeneous in x, the funnel is a nonempty set (free constant terms: empty)
        assert metrics["degrees_1"]["inner"]["homogeneous"]
        assert metrics["inner_funnel_area_1"] > 0
