"""The main job end to end (--quick: two steps executed): every stage's independent check
passes and the numbers that matter hold."""
import json

import pytest

from contactopt.cli import main

# about 110 s in CI (measured, twelfth session): run first (tests/conftest.py)
pytestmark = pytest.mark.long(110)


def test_walk_pipeline_quick(tmp_path):
    out = tmp_path / "walk"
    code = main(["run", "walk-pipeline", "--quick", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    assert code == 0, metrics["checks"]
    assert metrics["success"] is True
    assert metrics["modes_discovered"] >= 2
    assert metrics["integration_error_ratio"] >= 10.0
    assert metrics["steps_completed"] == metrics["touchdowns_planned"] >= 2
    plan, executed = metrics["dircon_cost_of_transport"], metrics["executed_cost_of_transport"]
    assert abs(executed / plan - 1.0) <= 0.05
    assert (out / "executed_walk.gif").stat().st_size > 10_000
    for name in ("discovered", "refined", "executed"):
        assert (out / f"{name}.json").exists()


def _assert_flamingo_walk(out, code, touchdowns):
    metrics = json.loads((out / "metrics.json").read_text())
    assert code == 0, metrics["checks"]
    assert metrics["modes_discovered"] == 4             # toe + flat, flat + flat, ...
    assert metrics["integration_error_ratio"] >= 10.0
    assert metrics["touchdowns_planned"] == touchdowns
    assert metrics["steps_completed"] == touchdowns
    plan, executed = metrics["dircon_cost_of_transport"], metrics["executed_cost_of_transport"]
    assert abs(executed / plan - 1.0) <= 0.05
    assert metrics["min_torso_height_m"] > 0.7
    return metrics


def test_walk_pipeline_spring_flamingo_quick(tmp_path):
    """Spring Flamingo (4 discovered modes, flat feet), two half gaits executed: the
    refinement on h ≤ 0.035 s (measured ×60 over the discovery), R = 0.1 with the
    mode-end layer of the Riccati solution held (control.design ``end_layer``): every
    touchdown happens and the executed cost of transport is the plan's (measured −1.1 %;
    it was +16.5 % and, before the run was cut at the plan's end, +244 %)."""
    out = tmp_path / "walk"
    code = main(["run", "walk-pipeline", "--robot", "spring-flamingo", "--quick",
                 "--out", str(out)])
    _assert_flamingo_walk(out, code, touchdowns=3)


@pytest.mark.slow
def test_walk_pipeline_spring_flamingo_four_half_gaits(tmp_path):
    """The default run: refinement on h ≤ 0.025 s (measured ×5510), four half gaits, 7 of
    7 touchdowns (it fell in the third before the mode-end layer was held), executed cost
    of transport within 5 % (measured 0.59860 against 0.59861)."""
    out = tmp_path / "walk"
    code = main(["run", "walk-pipeline", "--robot", "spring-flamingo", "--out", str(out)])
    metrics = _assert_flamingo_walk(out, code, touchdowns=7)
    assert metrics["dircon_integration_error"] < 1e-3 * metrics["cito_integration_error"]
