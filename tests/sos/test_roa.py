"""Regions of attraction with known answers, and the `contactopt roa` command."""
import json

import numpy as np
import pytest

from contactopt.cli import main
from contactopt.errors import ModelError
from contactopt.sos import Poly, variables
from contactopt.sos.roa import (RoaOptions, lie_derivative, lyapunov_quadratic, roa_for_v,
                                roa_search_v, sampled_rho_upper)

x, y = variables("x y")
VDP = [-y, x + (x ** 2 - 1) * y]          # Van der Pol in reversed time


def test_cubic_scalar_system_has_rho_one():
    (u,) = variables("u")
    res = roa_for_v(("u",), [-u + u ** 3], u ** 2)       # exact ROA |u| < 1
    assert res.certificate_valid
    assert res.rho == pytest.approx(1.0, abs=2e-3)
    assert res.rho <= 1.0


def test_lyapunov_equation_quadratic():
    V, P = lyapunov_quadratic(VDP, ("x", "y"))
    np.testing.assert_allclose(P, [[1.5, -0.5], [-0.5, 1.0]], atol=1e-12)
    A = np.array([[0.0, -1.0], [1.0, -1.0]])
    np.testing.assert_allclose(A.T @ P + P @ A, -np.eye(2), atol=1e-12)


def test_van_der_pol_level_matches_the_true_level_and_sampling():
    V, _ = lyapunov_quadratic(VDP, ("x", "y"))
    res = roa_for_v(("x", "y"), VDP, V)
    assert res.certificate_valid, res.report.summary()
    # the best level for this V: along the ray x = r(cos θ, sin θ), V̇ = a(θ) r² + b(θ) r⁴
    # (quadratic V, linear + cubic f), so V̇ first vanishes at r² = −a/b where b > 0 and the
    # level there is −a v(θ)/b with v(θ) = V(cos θ, sin θ): minimize over a fine θ grid
    vdot = lie_derivative(V, VDP, ("x", "y"))
    deg = vdot.exps.sum(axis=1)
    quad = Poly(vdot.vars, vdot.exps[deg == 2], vdot.const[deg == 2])
    quart = Poly(vdot.vars, vdot.exps[deg == 4], vdot.const[deg == 4])
    th = np.linspace(0, 2 * np.pi, 200001)
    ray = np.stack([np.cos(th), np.sin(th)], axis=1)
    a, b, v = quad.evaluate(ray), quart.evaluate(ray), V.evaluate(ray)
    assert np.all(a < 0)
    true_level = np.min(-a[b > 0] * v[b > 0] / b[b > 0])
    assert true_level == pytest.approx(2.31, abs=0.02)
    assert res.rho <= true_level + 1e-3
    assert res.rho == pytest.approx(true_level, rel=5e-3)
    # every sampled point of the certified set has V̇ < 0
    rng = np.random.default_rng(1)
    cand = rng.uniform(-3, 3, size=(40000, 2))
    inside = cand[(V.evaluate(cand) < res.rho) & (np.linalg.norm(cand, axis=1) > 1e-3)]
    assert inside.shape[0] > 1000
    assert lie_derivative(V, VDP, ("x", "y")).evaluate(inside).max() < 0


def test_sos_search_of_v_grows_the_region(tmp_path):
    V0, _ = lyapunov_quadratic(VDP, ("x", "y"))
    quad = roa_for_v(("x", "y"), VDP, V0)
    quart = roa_search_v(("x", "y"), VDP, 4,
                         RoaOptions(max_alternations=3, checkpoint_dir=str(tmp_path / "ck")))
    assert quart.certificate_valid
    pts = np.random.default_rng(0).uniform(-3, 3, size=(100000, 2))
    area_q = np.mean(quad.V.evaluate(pts) < quad.rho) * 36
    area_4 = np.mean(quart.V.evaluate(pts) < quart.rho) * 36
    assert area_4 > 1.3 * area_q
    assert (tmp_path / "ck" / "checkpoint.json").exists()
    vdot = lie_derivative(quart.V, VDP, ("x", "y")).evaluate(pts)
    inside = (quart.V.evaluate(pts) < quart.rho) & (np.linalg.norm(pts, axis=1) > 1e-2)
    assert vdot[inside].max() < 0


def test_saved_result_rechecks_and_a_tampered_rho_fails(tmp_path):
    from dataclasses import replace

    from contactopt.sos.roa import RoaResult

    (u,) = variables("u")
    res = roa_for_v(("u",), [-u + u ** 3], u ** 2)
    loaded = RoaResult.load(res.save(tmp_path / "roa"))
    assert loaded.check().valid and loaded.rho == res.rho
    tampered = replace(loaded, rho=1.5)          # claims more than the certificate proves
    report = tampered.check()
    assert not report.valid
    assert any("identity is (*)" in i.name and not i.passed for i in report.items)


def test_unstable_or_shifted_origin_is_refused():
    with pytest.raises(ModelError, match="not stable"):
        lyapunov_quadratic([x + y, -y], ("x", "y"))
    with pytest.raises(ModelError, match="not an equilibrium"):
        lyapunov_quadratic([x + 1, -y], ("x", "y"))


def test_sampled_upper_bound_is_an_upper_bound():
    (u,) = variables("u")
    hi = sampled_rho_upper(("u",), [-u + u ** 3], u ** 2, RoaOptions(), 1.0)
    assert 1.0 <= hi < 1.05


SPEC = """states: [x, y]
dynamics:            # one polynomial per state; ^ or ** for powers
  x: "-x + y"
  y: "-y - x^3 + x*y"
lyapunov: lyapunov
multiplier_degree: 2
"""


def test_roa_command_writes_metrics_and_plot(tmp_path, capsys):
    spec = tmp_path / "ode.yaml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    assert main(["roa", str(spec), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["certificate_valid"] is True and metrics["success"] is True
    assert 0.5 < metrics["rho"] < 1.0 and metrics["solve_time_s"] > 0
    assert (out / "region.png").exists() and (out / "report.html").exists()
    from contactopt.sos.roa import RoaResult

    loaded = RoaResult.load(out / "roa.json")
    assert loaded.certificate_valid and loaded.rho == metrics["rho"]


def test_roa_command_with_an_sos_search_of_v(tmp_path):
    spec = tmp_path / "ode.yaml"
    spec.write_text(SPEC.replace("lyapunov: lyapunov", "lyapunov: {degree: 4}"))
    out = tmp_path / "out"
    assert main(["roa", str(spec), "--out", str(out), "--quick"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["certificate_valid"] is True and metrics["rho"] > 0
    assert (out / "alternation" / "checkpoint.json").exists()


@pytest.mark.parametrize("text, rho", [
    # ẋ = −x + x³: V = x²/2 from the Lyapunov equation, exact region |x| < 1, so ρ → 1/2
    ('states: [x]\ndynamics:\n  x: "-x + x^3"\n', 0.5),
    # three states, a cubic coupling: any certified level will do, the plot is a slice
    ('states: [x, y, z]\ndynamics:\n  x: "-x + y*z"\n  y: "-2*y + x^3"\n  z: "-z"\n', None),
])
def test_roa_command_in_one_and_three_dimensions(tmp_path, text, rho):
    spec = tmp_path / "ode.yaml"
    spec.write_text(text)
    out = tmp_path / "out"
    assert main(["roa", str(spec), "--out", str(out), "--quick"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["certificate_valid"] is True and (out / "region.png").exists()
    if rho is not None:
        assert metrics["rho"] == pytest.approx(rho, abs=2e-3) and metrics["rho"] <= rho


@pytest.mark.parametrize("text, message", [
    ('states: [x]\ndynamics:\n  x: "-x + z"\n', "unknown symbol 'z'"),
    ('states: [x]\ndynamics:\n  x: "-x + sin(x)"\n', "sin() is not polynomial"),
    ('states: [x]\ndynamics:\n  x: "x^0.5"\n', "not a nonnegative integer"),
    ('states: [x]\ndynamics:\n  x: "x - x^3"\n', "not stable"),
    ('states: [x]\ndynamics:\n  x: "-x"\nlyapunov: {degree: 3}\n', "even integer"),
    ('states: [x]\ndynamics:\n  x: "-x"\nmystery: 1\n', "unknown spec keys ['mystery']"),
    ('states: [x, y]\ndynamics:\n  x: "-x"\n', "missing ['y']"),
    ('states: [x]\ndynamics:\n  x: "__import__(\'os\')"\n', "not polynomial"),
])
def test_bad_specs_exit_2_and_name_the_problem(tmp_path, capsys, text, message):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    assert main(["roa", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
