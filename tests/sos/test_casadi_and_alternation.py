"""CasADi graphs to polynomials; the bilinear alternation driver and bisection."""
import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactopt.errors import ModelError
from contactopt.sos.alternation import (AlternationOptions, StepOutcome, alternate, ball,
                                        bisect)
from contactopt.sos.casadi_convert import from_casadi


def test_casadi_conversion_matches_numeric_evaluation():
    q1, q2, v = ca.SX.sym("q1"), ca.SX.sym("q2"), ca.SX.sym("v")
    expr = ca.vertcat(v ** 3 - 2 * q1 * v + ca.sin(q1 + q2) / 2,
                      ca.cos(2 * q1) ** 2 - ca.sin(q2 - q1) * v,
                      (q1 - v) ** 4 / 3)
    conv = from_casadi(expr, [q1, q2, v])
    assert set(conv.trig) == {"q1", "q2"}
    func = ca.Function("f", [ca.vertcat(q1, q2, v)], [expr])
    rng = np.random.default_rng(0)
    for _ in range(20):
        pt = rng.uniform(-2, 2, size=3)
        vals = {"q1": pt[0], "q2": pt[1], "v": pt[2], "s_q1": np.sin(pt[0]),
                "c_q1": np.cos(pt[0]), "s_q2": np.sin(pt[1]), "c_q2": np.cos(pt[1])}
        row = np.array([[vals[n] for n in conv.vars]])
        got = [p.evaluate(row)[0] for p in conv.polys]
        np.testing.assert_allclose(got, func(pt).full().ravel(), atol=1e-12)
        for c in conv.constraints:
            assert abs(c.evaluate(row)[0]) < 1e-12


def test_casadi_mx_graphs_are_expanded():
    X = ca.MX.sym("X", 2)
    conv = from_casadi(X[0] * X[1] + X[0] ** 2, [X])
    assert conv.polys[0].evaluate(np.array([[2.0, 3.0]]))[0] == 10.0


@pytest.mark.parametrize("build, message", [
    (lambda x, y: ca.exp(x), "'exp'"),
    (lambda x, y: x / y, "division by a non-constant"),
    (lambda x, y: ca.sin(x * y), "sin/cos of"),
    (lambda x, y: x ** 0.5, "sqrt"),
    (lambda x, y: x ** 1.5, "power 1.5"),
])
def test_casadi_non_polynomial_operations_are_named(build, message):
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    with pytest.raises(ModelError, match=message):
        from_casadi(build(x, y), [x, y])


def test_bisection_finds_the_threshold():
    res = bisect(lambda t: (t <= 0.37, t), 0.0, 1.0, rel_tol=1e-6)
    assert res.value == pytest.approx(0.37, abs=1e-6)
    assert res.payload <= 0.37 < res.upper


def test_bisection_without_the_known_failing_end_probes_less_for_the_same_answer():
    seen = []

    def feasible(t):
        seen.append(t)
        return t <= 0.37, t

    full = bisect(feasible, 0.0, 1.0, rel_tol=1e-6)
    n_full, seen[:] = len(seen), []
    res = bisect(feasible, 0.0, 1.0, rel_tol=1e-6, check_hi=False)
    assert 1.0 not in seen and len(seen) == n_full - 1
    assert (res.value, res.payload, res.upper) == (full.value, full.payload, full.upper)


def test_alternation_converges_checkpoints_and_resumes(tmp_path):
    # coordinate descent on (a − 2b)² + (b − 1)², a convex function with minimum 0 at (2, 1)
    def f(a, b):
        return (a - 2 * b) ** 2 + (b - 1) ** 2

    calls = []

    def step_a(s):
        calls.append("A")
        a = 2 * s["b"]
        return StepOutcome({"a": a, "b": s["b"]}, float(f(a, s["b"])))

    def step_b(s):
        calls.append("B")
        b = (2 * s["a"] + 1) / 5        # argmin over b
        return StepOutcome({"a": s["a"], "b": b}, float(f(s["a"], b)))

    init = {"a": np.array(0.0), "b": np.array(0.0)}
    opts = AlternationOptions(max_iters=3, rel_tol=1e-12, checkpoint_dir=str(tmp_path))
    first = alternate([("A", step_a), ("B", step_b)], init, opts)
    assert first.iterations == 3 and not first.converged
    assert (tmp_path / "checkpoint.json").exists()
    # resume: continues from the stored state, not from init
    more = AlternationOptions(max_iters=200, rel_tol=1e-9, checkpoint_dir=str(tmp_path))
    res = alternate([("A", step_a), ("B", step_b)], init, more)
    assert res.converged and res.iterations > 3
    assert float(res.state["a"]) == pytest.approx(2.0, abs=1e-3)
    objs = [r.objective for r in res.history if r.step == "B"]
    assert all(b <= a + 1e-15 for a, b in zip(objs, objs[1:]))   # monotone (3.4.3)
    assert res.history[0].iteration == 0 and len(res.history) == 2 * res.iterations


def test_alternation_stops_on_a_failed_step():
    def bad(s):
        return StepOutcome(s, float("nan"), False, "infeasible")

    res = alternate([("A", lambda s: StepOutcome(s, 1.0)), ("B", bad)], {"z": np.zeros(1)})
    assert not res.converged and "step B failed" in res.reason


def test_ball_polynomial():
    b = ball(("x", "y"), 2.0)
    assert b.evaluate(np.array([[1.0, 1.0]]))[0] == pytest.approx(2.0)


@pytest.mark.parametrize("radius, certified", [(0.5, True), (2.0, False)])
def test_strict_feasibility_slack_with_a_ball(radius, certified):
    # 7.3.1.1: 1 − x² − y² ≥ 0 on x² + y² ≤ R² in slack form (p − σ·(R² − |x|²) + γ m'm SOS,
    # minimize γ): γ < 0 proves it strictly for R = 0.5; for R = 2 the claim is false, γ > 0
    # and check() refuses to call it certified
    from contactopt.sos import SosProgram, variables

    x, y = variables("x y")
    prog = SosProgram("ball")
    gamma = prog.new_scalar("gamma")
    prog.add_inequality(gamma + 1.0)
    claim = prog.add_nonnegative_on(1 - x ** 2 - y ** 2, ineqs=[ball(("x", "y"), radius)],
                                    multiplier_degree=0, slack=gamma)
    prog.minimize(gamma)
    res = prog.solve()
    assert (res.value(gamma) < 0) is certified
    assert res.check().valid is certified
    if not certified:
        assert "not certified" in res.check().summary()
    sigma, _ = claim.multipliers(res)
    assert sigma[0].scalar_value() >= -1e-8


def _random_expression(draw_ops, syms):
    """A CasADi expression from a list of drawn operations (a tiny stack machine)."""
    stack = [syms[0], syms[1]]
    for op, k in draw_ops:
        a = stack.pop() if len(stack) > 1 else stack[-1]
        b = stack[-1]
        if op == "add":
            stack.append(a + b)
        elif op == "mul":
            stack.append(a * b)
        elif op == "sub":
            stack.append(a - k * b)
        elif op == "pow":
            stack.append(a ** (k % 3))
        elif op == "sin":
            stack.append(ca.sin(syms[k % 2]) * a)
        else:
            stack.append(ca.cos(syms[k % 2] * (1 + k % 2)) + a)
    return stack[-1]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["add", "mul", "sub", "pow", "sin", "cos"]),
                          st.integers(0, 4)), min_size=1, max_size=7),
       st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
def test_random_casadi_graphs_convert_exactly(ops, a, b):
    q, v = ca.SX.sym("q"), ca.SX.sym("v")
    expr = _random_expression(ops, [q, v])
    conv = from_casadi(expr, [q, v])
    vals = {"q": a, "v": b, "s_q": np.sin(a), "c_q": np.cos(a), "s_v": np.sin(b),
            "c_v": np.cos(b)}
    got = conv.polys[0].evaluate(np.array([[vals[n] for n in conv.vars]]))[0]
    want = float(ca.Function("f", [q, v], [expr])(a, b))
    assert got == pytest.approx(want, rel=1e-9, abs=1e-9)
