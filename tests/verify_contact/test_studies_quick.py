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


def test_rimless_wheel_quick(tmp_path):
    code, m = _run("rimless-wheel-lyapunov", tmp_path)
    assert m["checks"]["quadratic_certificate"]
    assert m["sampled_states_inside_that_failed"] == 0
    assert abs(m["quadratic_energy_misfit"]) < 0.15
    assert code == 0 and m["success"]


def test_contact_scaling_quick(tmp_path):
    code, m = _run("contact-scaling", tmp_path)
    assert code == 0 and m["success"]
    assert m["m2_psd_blocks"] < m["m3_psd_blocks"] < m["m4_psd_blocks"]
    assert m["psd_blocks_exponent"] <= 2.5


def test_glider_safety_quick(tmp_path):
    code, m = _run("glider-safety", tmp_path)
    assert code == 0 and m["success"]
    assert 0 < m["rho"] <= m["rho_upper_bound"]
    assert m["sampled_states_inside_that_failed"] == 0
