"""The trajopt studies end to end: ``--quick`` in the default run, full under ``-m slow``."""
from __future__ import annotations

import json

import pytest

from contactopt.cli import main


def run_study(name, out, quick=True):
    args = ["run", name, "--out", str(out)] + (["--quick"] if quick else [])
    code = main(args)
    metrics = json.loads((out / "metrics.json").read_text())
    return code, metrics


def test_finger_spin_quick(tmp_path):
    code, m = run_study("finger-spin", tmp_path)
    assert code == 0 and m["success"], m["checks"]
    assert m["ellipse_rotation_no_gravity_rad"] > 1.0 and m["contacts_made"] >= 1
    assert m["complementarity_residual"] <= 1e-6 and m["dynamics_residual"] <= 1e-6
    assert (tmp_path / "finger_spin.png").exists()


@pytest.mark.slow
def test_finger_spin_full(tmp_path):
    code, m = run_study("finger-spin", tmp_path, quick=False)
    assert code == 0 and m["success"], m["checks"]


def test_flamingo_walk_quick(tmp_path):
    code, m = run_study("flamingo-walk", tmp_path)
    assert code == 0 and m["success"], m["checks"]
    assert m["cost_of_transport"] < m["initial_cost_of_transport"]
    assert m["stride_length"] >= 0.3 - 1e-6
    assert m["complementarity_residual"] <= 1e-6 and m["dynamics_residual"] <= 1e-6


@pytest.mark.slow
def test_flamingo_walk_full(tmp_path):
    code, m = run_study("flamingo-walk", tmp_path, quick=False)
    assert code == 0 and m["success"], m["checks"]
