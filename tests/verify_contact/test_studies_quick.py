"""The chapter-6 studies in their --quick form pass their own checks."""
import json

import pytest

from contactopt.cli import main


def _run(name, tmp_path):
    out = tmp_path / name
    code = main(["run", name, "--quick", "--out", str(out)])
    return code, json.loads((out / "metrics.json").read_text())


def test_bean_bag_quick(tmp_path):
    code, m = _run("bean-bag", tmp_path)
    assert code == 0 and m["success"]
    assert m["energy_certified"] and m["quartic_certified"]
