"""The transcription core: programs, placeholders, strategies, results, errors."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from contactopt.errors import DimensionError, ModelError, SolveError
from contactopt.trajopt import (ConstraintKind, ExactPenalty, FischerBurmeister, ProgramResult,
                                Relaxation, SolverOptions, Status, TrajectoryProgram,
                                solve_program)
from contactopt.trajopt.result import read_bundle, write_bundle


def double_integrator(N=21, h=0.05, placeholders=True):
    p = TrajectoryProgram(N, name="double integrator")
    p.add_variables("x", 2)
    p.add_variables("u", 1, knots=range(1, N))
    if placeholders:
        x, x1, u1 = p.symbol("x"), p.symbol("x", 1), p.symbol("u", 1)
        p.add_constraint("dynamics", x1 - x - h * ca.vertcat(x1[1], u1), knots=range(N - 1))
    else:
        p.add_constraint("dynamics", lambda k: k.next("x") - k.x
                         - h * ca.vertcat(k.next("x")[1], k.next("u")), knots=range(N - 1))
    p.add_cost("effort", h * ca.sumsqr(p.symbol("u")), knots=range(1, N))
    p.fix("x", [0, 0], 0)
    p.fix("x", [1, 0], -1)
    return p


def test_double_integrator_matches_the_least_squares_answer():
    N, h = 21, 0.05
    res = solve_program(double_integrator(N, h))
    # the same problem solved as a linear least-norm problem
    n = N - 1
    A = np.vstack([np.ones(n), np.arange(n, 0, -1.0)]) * np.array([[h], [h * h]])
    u = np.linalg.lstsq(A, np.array([0.0, 1.0]), rcond=None)[0]
    assert res.success and res.status is Status.SOLVED
    assert res.objective == pytest.approx(h * np.sum(u ** 2), rel=1e-8)
    np.testing.assert_allclose(res.values["u"].ravel(), u, atol=1e-6)
    assert res.residuals["dynamics"] < 1e-9


def test_callables_and_placeholders_build_the_same_program():
    a = solve_program(double_integrator(placeholders=True))
    b = solve_program(double_integrator(placeholders=False))
    assert a.objective == pytest.approx(b.objective, rel=1e-10)


def test_handles_and_classification():
    p = double_integrator()
    h = p.add_constraint("speed", lambda k: k.x[1], lower=-5, upper=5)
    assert h.kind is ConstraintKind.INEQUALITY and h.knots == tuple(range(21))
    assert p.groups["dynamics"].handle.kind is ConstraintKind.EQUALITY
    c = p.add_complementarity("toy", lambda k: k.x[0] + 1, lambda k: k.x[0] + 2, knots=0)
    assert c.kind is ConstraintKind.COMPLEMENTARITY and c.rows_per_knot == 1
    assert "complementarity toy" in p.describe()


@pytest.mark.parametrize("strategy", [Relaxation(), ExactPenalty(), FischerBurmeister()])
def test_each_strategy_solves_a_small_mpcc(strategy):
    # min (a−1)² + (b−2)² s.t. 0 ≤ a ⊥ b ≥ 0: the optimum is (0, 2) with J = 1
    p = TrajectoryProgram(1)
    p.add_variables("z", 2)
    z = p.symbol("z")
    p.add_cost("c", (z[0] - 1) ** 2 + (z[1] - 2) ** 2)
    p.add_complementarity("cp", z[0], z[1])
    res = solve_program(p, {"strategy": strategy})
    assert res.objective == pytest.approx(1.0, abs=1e-6)
    assert res.residuals["cp"] < 1e-6
    assert len(res.stages) == len(strategy.schedule)


def test_relaxation_schedule_ends_at_zero_and_reports_progress(capsys):
    p = TrajectoryProgram(1)
    p.add_variables("z", 2)
    z = p.symbol("z")
    p.add_cost("c", (z[0] - 1) ** 2 + (z[1] - 1) ** 2)
    p.add_complementarity("cp", z[0], z[1])
    res = solve_program(p, {"progress": True})
    out = capsys.readouterr().out
    assert "compl=" in out and "J=" in out and "p=1.0e-02" in out and "inf=" in out
    assert res.stages[-1].parameter == 0.0
    assert res.stages[0].complementarity > res.stages[-1].complementarity


def test_infeasible_program_raises_with_last_iterate():
    p = TrajectoryProgram(2)
    p.add_variables("x", 1)
    p.add_constraint("a", lambda k: k.x, lower=1, upper=2, knots=0)
    p.add_constraint("b", lambda k: k.x, lower=3, upper=4, knots=0)
    with pytest.raises(SolveError) as err:
        solve_program(p)
    assert isinstance(err.value.last_iterate, ProgramResult)
    assert not err.value.last_iterate.success
    res = solve_program(p, {"raise_on_failure": False})
    assert res.status in (Status.INFEASIBLE, Status.INACCURATE) and res.max_residual > 0.1


def test_warm_start_from_an_earlier_result_converges_at_once():
    first = solve_program(double_integrator())
    again = double_integrator()
    again.pack(first.values)
    warm = solve_program(again)
    assert warm.objective == pytest.approx(first.objective, rel=1e-10)
    assert warm.iterations <= 2
    with pytest.raises(DimensionError, match="warm start: block 'u' needs shape"):
        again.pack({"u": np.zeros((3, 1))})


def test_check_recomputes_residuals_and_catches_tampering():
    p = double_integrator()
    res = solve_program(p)
    passed, residuals = res.check(p)
    assert passed and set(residuals) == {"dynamics", "bounds"}
    bad = dict(res.values, u=res.values["u"] + 0.1)
    passed, residuals = dataclasses.replace(res, values=bad).check(p)
    assert not passed and residuals["dynamics"] > 1e-3


def test_result_round_trips(tmp_path):
    res = solve_program(double_integrator())
    write_bundle(tmp_path / "r", res.to_json(), res.arrays())
    meta, arrays = read_bundle(tmp_path / "r.json")
    back = ProgramResult.from_json(meta, arrays)
    assert back.status is res.status and back.objective == res.objective
    np.testing.assert_array_equal(back.values["u"], res.values["u"])
    assert back.stages == res.stages


def test_tampered_result_is_refused(tmp_path):
    res = solve_program(double_integrator())
    meta = res.to_json()
    meta["blocks"]["u"] = [3, 3]
    write_bundle(tmp_path / "r", meta, res.arrays())
    with pytest.raises(DimensionError, match="block 'u' has shape"):
        ProgramResult.from_json(*read_bundle(tmp_path / "r"))


def test_other_nlp_solver_by_name():
    quiet = {"print_iter": False, "print_header": False}
    plugin = {"qpsol": "qrqp", "print_time": False, "qpsol_options": quiet,
              "print_iteration": False, "print_header": False}
    res = solve_program(double_integrator(), {"solver": "sqpmethod", "plugin_options": plugin})
    assert res.success and res.solver == "sqpmethod"


@pytest.mark.parametrize("call, message", [
    (lambda p: p.set_guess("x", np.zeros((3, 3))), "needs 2 values per knot"),
    (lambda p: p.var("u", 0), "do not exist at knot 0"),
    (lambda p: p.block("w"), "no variable block 'w'"),
    (lambda p: p.add_constraint("dynamics", 0), "exists already"),
    (lambda p: p.add_cost("bad", lambda k: k.u, knots=0), "knot 0"),
    (lambda p: p.add_periodicity("per", "x", symmetry=np.eye(3)), "symmetry map must be 2×2"),
    (lambda p: p.knots(40), "outside"),
])
def test_bad_input_is_named(call, message):
    with pytest.raises((DimensionError, ModelError), match=message):
        call(double_integrator())


def test_unknown_options_and_strategies_are_refused():
    with pytest.raises(ModelError, match="unknown solver option"):
        SolverOptions.from_dict({"tolerance": 1})
    with pytest.raises(ModelError, match="unknown complementarity strategy"):
        solve_program(double_integrator(), {"strategy": "magic"})
    with pytest.raises(ModelError, match="must stay positive"):
        FischerBurmeister(schedule=(1e-2, 0.0))


def test_bounds_after_a_fix_keep_the_fixed_values_or_refuse():
    # the order trap: bounding a whole block after fixing its first knot used to undo the fix
    p = double_integrator()
    p.set_bounds("x", [-5, -5], [5, 5])
    b = p.block("x")
    np.testing.assert_array_equal(b.lower[0], [0, 0])
    np.testing.assert_array_equal(b.upper[-1], [1, 0])
    np.testing.assert_array_equal(b.lower[5], [-5, -5])
    with pytest.raises(ModelError, match=r"entry 0 at knot 20 is fixed to 1, outside the new "
                                         r"upper bound 0.5"):
        p.set_bounds("x", upper=[0.5, 5])
    p.fix("x", [0.5, 0], -1)     # a new fix replaces the old one
    np.testing.assert_array_equal(b.upper[-1], [0.5, 0])


def test_variable_scale_changes_the_solver_variables_not_the_problem():
    """add_variables(scale=): the solver sees value / scale, the program's units stay. The
    scaled double integrator (u in units of 1e3, a bound on u given in its own units)
    has the least-squares answer of the unscaled one; the decision vector holds the scaled
    bounds and guess; check() recomputes the residuals in the program's units."""
    N, h = 21, 0.05

    def build(scale):
        p = TrajectoryProgram(N, name="double integrator")
        p.add_variables("x", 2)
        p.add_variables("u", 1, knots=range(1, N), lower=-50.0, upper=50.0, guess=2.0,
                        scale=scale)
        x, x1, u1 = p.symbol("x"), p.symbol("x", 1), p.symbol("u", 1)
        p.add_constraint("dynamics", x1 - x - h * ca.vertcat(x1[1], u1), knots=range(N - 1))
        p.add_cost("effort", h * ca.sumsqr(p.symbol("u")), knots=range(1, N))
        p.fix("x", [0, 0], 0)
        p.fix("x", [1, 0], -1)
        return p

    plain, scaled = build(None), build(1e3)
    _, lo, up, x0 = scaled.decision_vector()
    d = scaled.scales()
    assert d.max() == 1e3 and np.count_nonzero(d == 1e3) == N - 1
    np.testing.assert_allclose((lo * d)[d == 1e3], -50.0)
    np.testing.assert_allclose((x0 * d)[d == 1e3], 2.0)
    a, b = solve_program(plain), solve_program(scaled)
    assert b.success and b.objective == pytest.approx(a.objective, rel=1e-8)
    np.testing.assert_allclose(b.values["u"], a.values["u"], atol=1e-6)
    passed, residuals = b.check(scaled)
    assert passed and residuals["dynamics"] < 1e-9
    bad = dict(b.values, u=b.values["u"] + 0.1)
    assert dataclasses.replace(b, values=bad).check(scaled)[1]["dynamics"] > 1e-3
    with pytest.raises(ModelError, match="scale must be finite and > 0"):
        TrajectoryProgram(3).add_variables("u", 2, scale=[1.0, 0.0])
