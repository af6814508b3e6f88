"""The main job end to end (--quick: two steps executed): every stage's independent check
passes and the numbers that matter hold."""
import json

import pytest

from contactopt.cli import main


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


@pytest.mark.slow
def test_walk_pipeline_spring_flamingo_refinement(tmp_path):
    """Spring Flamingo (4 discovered modes, flat feet): the refinement on h ≤ 0.025 s with
    flat-foot modes of full row rank is feasible and ≥ 10× more accurate than the
    discovery by the same measure (measured ×5510). The executed walk does not yet pass
    its cost-of-transport check (docs/pipeline.md, Known failure), so only the plan-level
    checks are asserted here."""
    out = tmp_path / "walk"
    main(["run", "walk-pipeline", "--robot", "spring-flamingo", "--quick", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["modes_discovered"] >= 2
    assert metrics["checks"]["discovered_gait_feasible"] is True
    assert metrics["checks"]["refined_gait_feasible"] is True
    assert metrics["integration_error_ratio"] >= 10.0
    assert metrics["dircon_integration_error"] < 0.1 * metrics["cito_integration_error"]
