"""SOS programs with known answers, infeasibility, certificates that must fail, and the
errors users see."""
import dataclasses
import math
import warnings

import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.sos import (CheckOptions, SolveOptions, Solver, SolveStatus, SosKind,
                            SosProgram, variables)
from contactopt.sos.examples import all_problems, goldstein_price, motzkin
from contactopt.sos.monomials import newton_basis

x, y = variables("x y")
MOTZKIN = motzkin()
GOLDSTEIN_PRICE = goldstein_price()


def lower_bound(p, **solve):
    prog = SosProgram("bound")
    t = prog.new_scalar("t")
    prog.add_sos(p - t, name="p - t")
    prog.maximize(t)
    with warnings.catch_warnings():     # an inaccurate status warns; check() decides below
        warnings.simplefilter("ignore", RuntimeWarning)
        return prog.solve(SolveOptions(**solve))


@pytest.mark.parametrize("problem, solver", [
    (p, s) for p in all_problems().values() for s in p.solvers])
def test_canonical_problems_on_every_backend(problem, solver):
    with warnings.catch_warnings():     # an inaccurate status warns; the check decides
        warnings.simplefilter("ignore", RuntimeWarning)
        res = problem.build().solve(SolveOptions(solver=solver, tol=1e-8))
    assert problem.check(res), (problem.description, res.status, res.objective)


def test_motzkin_newton_basis():
    assert sorted(newton_basis(MOTZKIN.exps).tolist()) == [[0, 0], [1, 1], [1, 2], [2, 1]]
    assert GOLDSTEIN_PRICE.evaluate(np.array([[0.0, -1.0]]))[0] == pytest.approx(3.0)


def test_equality_multiplier_of_the_circle_problem():
    # min x + y on x² + y² = 1 is −√2 at x = y = −1/√2; the multiplier q = −1/√2 (KKT)
    prog = all_problems()["circle"].build()
    res = prog.solve()
    assert res.objective == pytest.approx(-math.sqrt(2), abs=1e-6)
    sig, q = prog.claims[0].multipliers(res)
    assert q[0].scalar_value() == pytest.approx(-1 / math.sqrt(2), abs=1e-5)


def test_s_procedure_on_an_interval():
    # min of u(1 − u) + u/2 on [0, 1] is 0 (at u = 0); the set is {u(1 − u) ≥ 0}
    (u,) = variables("u")
    prog = SosProgram("interval")
    t = prog.new_scalar("t")
    prog.add_nonnegative_on(u * (1 - u) + 0.5 * u - t, ineqs=[u * (1 - u)],
                            multiplier_degree=0)
    prog.maximize(t)
    res = prog.solve()
    assert res.objective == pytest.approx(0.0, abs=1e-6)
    assert res.check().valid


def test_free_polynomial_equality_and_psd_matrix():
    prog = SosProgram("psd")
    P = prog.new_psd_matrix(2, name="P")
    # P − [[2, 1], [1, 2]] ⪰ 0 with minimal trace → P = [[2, 1], [1, 2]] (trace 4)
    a, b, c = prog.psd_entry(P, 0, 0), prog.psd_entry(P, 0, 1), prog.psd_entry(P, 1, 1)
    quad = prog.new_sos_poly(("x", "y"), 2, min_degree=2, name="s")[0]
    prog.add_equality(quad, (a - 2) * x ** 2 + 2 * (b - 1) * x * y + (c - 2) * y ** 2)
    prog.minimize(a + c)
    res = prog.solve()
    assert res.objective == pytest.approx(4.0, abs=1e-6)
    np.testing.assert_allclose(res.gram(P), [[2, 1], [1, 2]], atol=1e-5)
    assert res.check().valid


@pytest.mark.parametrize("kind", [SosKind.DSOS, SosKind.SDSOS, SosKind.SOS])
def test_inner_approximations_are_ordered(kind):
    # (x − 2y)² + x² has minimum 0; DSOS ≤ SDSOS ≤ SOS lower bounds for p − t·(x²+y²)
    p = (x - 2 * y) ** 2 + 0.1 * x ** 2
    prog = SosProgram(kind.value)
    t = prog.new_scalar("t")
    prog.add_sos(p - t * (x ** 2 + y ** 2), kind=kind)
    prog.maximize(t)
    res = prog.solve()
    lam = np.linalg.eigvalsh([[1.1, -2.0], [-2.0, 4.0]])[0]
    assert res.check().valid
    if kind is SosKind.SOS:
        assert res.objective == pytest.approx(lam, abs=1e-6)
    else:
        assert res.objective <= lam + 1e-7
    if kind is SosKind.DSOS:  # diagonal dominance: max t with 1.1 − t ≥ 2 and 4 − t ≥ 2
        assert res.objective == pytest.approx(-0.9, abs=1e-6)


def test_tampered_certificate_is_invalid(tmp_path):
    prog = SosProgram("tamper")
    con = prog.add_sos(MOTZKIN * (x ** 2 + y ** 2 + 1))
    res = prog.solve()
    assert res.check().valid
    path = res.save(tmp_path / "cert")
    loaded = type(res).load(path)
    assert loaded.check().valid
    np.testing.assert_allclose(loaded.gram(loaded.sos_constraints[0]), res.gram(con))
    x_bad = res.x.copy()
    x_bad[con.grams[0].start] -= 0.5        # breaks the coefficient identity
    bad = type(res)(**{**res.__dict__, "x": x_bad})
    report = bad.check()
    assert not report.valid
    assert "coefficient residual" in report.summary()
    # flip the sign of the whole certificate of a positive polynomial: Q is then negative
    neg = type(res)(**{**res.__dict__, "x": -res.x})
    assert not neg.check().valid


def test_exact_certificate_after_projection():
    # x² + y² + 1 is strictly SOS: a perturbed Gram matrix is repaired exactly
    prog = SosProgram("strict")
    con = prog.add_sos(x ** 2 + y ** 2 + 1 + x * y)
    res = prog.solve()
    x_pert = res.x.copy()
    x_pert[con.grams[0].start] += 1e-9
    pert = type(res)(**{**res.__dict__, "x": x_pert})
    item = pert.check(CheckOptions(require_exact=True)).items[0]
    assert item.residual == pytest.approx(1e-9, rel=1e-3)
    assert item.exact and item.passed
    tight = pert.tightened().check(CheckOptions(require_exact=True)).items[0]
    assert tight.residual < 1e-14 and tight.exact


def test_errors_in_the_users_terms():
    prog = SosProgram("errors")
    with pytest.raises(ModelError, match="odd degree 3"):
        prog.add_sos(x ** 3 + y ** 2)
    with pytest.raises(ModelError, match="even degree"):
        prog.new_sos_poly(("x",), 3)
    with pytest.raises(ModelError, match="raise multiplier_degree to at least"):
        # x³ + 1 ≥ 0 on {1 − x² ≥ 0}: σ of degree 0 leaves the odd x³ unbalanced
        prog.add_nonnegative_on(x ** 3 + 1, ineqs=[1 - x ** 2], multiplier_degree=0)
    with pytest.raises(ModelError, match="odd degree"):
        prog.add_nonnegative_on(x ** 3 + 1, ineqs=[x], multiplier_degree=2)
    with pytest.raises(ModelError, match="already used"):
        prog.add_sos(x ** 2, name="a")
        prog.add_sos(y ** 2, name="a")
    with pytest.raises(ModelError, match="affine scalar"):
        prog.minimize(x ** 2)
    with pytest.raises(ModelError, match="unknown SolveOptions keys"):
        SolveOptions.from_dict({"solverr": "scs"})


def test_sign_symmetry_blocks_are_exact():
    from contactopt.sos.monomials import sign_symmetry_classes

    p = x ** 4 + y ** 4 - 1.5 * x ** 2 * y ** 2 + x ** 2 + 0.5 * y ** 2    # even in x and y
    basis = newton_basis((p - 1).exps)
    blocks = sign_symmetry_classes((p - 1).exps, basis)
    assert sorted(len(b) for b in blocks) == [1, 1, 1, 3]   # {1, x², y², xy} split by parity
    values = []
    for block in (True, False):
        prog = SosProgram(f"blocks={block}")
        t = prog.new_scalar("t")
        con = prog.add_sos(p - t, block_diagonalize=block)
        prog.maximize(t)
        res = prog.solve()
        assert res.check().valid
        values.append(res.objective)
        assert len(con.grams) == (4 if block else 1)
    assert values[0] == pytest.approx(values[1], abs=1e-7)
    # p is positive definite with p(0) = 0: the bound is 0
    assert values[0] == pytest.approx(0.0, abs=1e-6)


def test_mosek_without_licence_is_a_clear_error():
    try:
        import mosek  # noqa: F401
        pytest.skip("MOSEK is installed here")
    except ImportError:
        pass
    from contactopt.errors import SolverUnavailable

    with pytest.raises(SolverUnavailable, match="MOSEK is not installed"):
        lower_bound(x ** 2 + 1, solver=Solver.MOSEK)


def test_global_lyapunov_search_finds_a_certificate():
    # ẋ = −x − 2y², ẏ = −y − xy − 2y³ (Parrilo's example); V = x² + 2y² works
    from contactopt.sos.roa import lie_derivative

    f = [-x - 2 * y ** 2, -y - x * y - 2 * y ** 3]
    prog = SosProgram("lyapunov")
    V = prog.new_free_poly(("x", "y"), 2, min_degree=2, name="V")
    prog.add_sos(V - 0.01 * (x ** 2 + y ** 2), name="V positive")
    prog.add_sos(-lie_derivative(V, f, ("x", "y")) - 0.01 * y ** 2, name="Vdot")
    prog.add_equality(V.subs({"x": 1.0, "y": 0.0}), 1.0, name="normalize")
    res = prog.solve()
    assert res.status is SolveStatus.SOLVED and res.check().valid
    Vn = res.value(V)
    pts = np.random.default_rng(0).normal(size=(2000, 2))
    assert np.all(Vn.evaluate(pts) > 0)
    assert np.all(lie_derivative(Vn, f, ("x", "y")).evaluate(pts) < 0)
    # the same search for the unstable ẋ = x, ẏ = −y is infeasible
    prog = SosProgram("unstable")
    V = prog.new_free_poly(("x", "y"), 2, min_degree=2, name="V")
    prog.add_sos(V - 0.01 * (x ** 2 + y ** 2))
    prog.add_sos(-lie_derivative(V, [x, -y], ("x", "y")) - 0.01 * (x ** 2 + y ** 2))
    res = prog.solve()
    assert res.status is SolveStatus.INFEASIBLE and not res.check().valid


def test_duals_are_the_moments_of_the_minimizer():
    # max t s.t. (x − 1)² + (y + 2)² − t SOS: the dual is the moment vector of the point
    # (1, −2): the multiplier of x^a y^b is 1^a·(−2)^b (up to the solver's sign convention)
    prog = SosProgram("moments")
    t = prog.new_scalar("t")
    con = prog.add_sos((x - 1) ** 2 + (y + 2) ** 2 - t, block_diagonalize=False)
    prog.maximize(t)
    res = prog.solve()
    monos, y_dual = res.dual(con)
    moments = np.prod(np.array([1.0, -2.0]) ** monos, axis=1)
    scale = y_dual[np.flatnonzero(monos.sum(axis=1) == 0)[0]]
    np.testing.assert_allclose(y_dual / scale, moments, rtol=1e-4, atol=1e-4)
    with pytest.raises(ModelError, match="no dual stored"):
        res.dual("nope")


def test_save_load_keeps_duals_and_rejects_garbage(tmp_path):
    prog = SosProgram("io")
    t = prog.new_scalar("t")
    con = prog.add_sos(x ** 2 + y ** 2 + 2 * x - t, name="c")
    prog.maximize(t)
    res = prog.solve()
    loaded = type(res).load(res.save(tmp_path / "r"))
    m1, d1 = res.dual(con)
    m2, d2 = loaded.dual("c")
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_allclose(d1, d2)
    assert loaded.objective == pytest.approx(-1.0, abs=1e-6)
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    with pytest.raises(ModelError, match="not a saved SOS result"):
        type(res).load(tmp_path / "bad.json")
    (tmp_path / "old.json").write_text('{"format": "contactopt.sos.result/1"}')
    with pytest.raises(ModelError, match="old format.*solve again"):
        type(res).load(tmp_path / "old.json")


@pytest.mark.parametrize("seed", range(6))
def test_basis_reductions_never_lose_a_true_sos(seed):
    # p = Σ q_i² of sparse random q_i is SOS: the Newton-polytope basis and the sign-symmetry
    # blocks must keep it feasible (both reductions are exact)
    from contactopt.sos.polynomial import Poly

    rng = np.random.default_rng(seed)
    names = ("x", "y", "z")
    p = Poly.constant(0.0, names)
    for _ in range(3):
        exps = rng.integers(0, 3, size=(3, 3))
        p = p + Poly(names, exps, rng.normal(size=3)) ** 2
    prog = SosProgram(f"true sos {seed}")
    con = prog.add_sos(p)
    with warnings.catch_warnings():   # a rank-3 Gram matrix has no interior: may be inaccurate
        warnings.simplefilter("ignore", RuntimeWarning)
        res = prog.solve()
    assert res.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE), con.basis.tolist()
    assert res.check().valid


def test_check_refuses_a_multiplier_that_is_not_sos():
    """p = u² + 1 ≥ 0 on {1 − u² ≥ 0} with a constant multiplier σ: the identity
    p − σ·(1 − u²) = (1 + σ)u² + (1 − σ) holds with an SOS right side for σ = −0.5 too,
    so only the multiplier's own eigenvalue tells that this "certificate" is not one."""
    from contactopt.sos.monomials import triu_indices_colmajor

    (u,) = variables("u")
    prog = SosProgram("multiplier")
    prog.add_nonnegative_on(u ** 2 + 1, ineqs=[1 - u ** 2], multiplier_degree=0)
    res = prog.solve()
    assert res.check().valid and len(res.multipliers) == 1
    x = res.x.copy()
    sigma = res.multipliers[0]
    x[sigma.start] = -0.5
    for gram in res.sos_constraints[0].grams:       # (1 + σ)u² + (1 − σ) = 0.5u² + 1.5
        rows, cols = triu_indices_colmajor(gram.size)
        for k, (i, j) in enumerate(zip(rows, cols)):
            e = gram.basis[i, 0]
            x[gram.start + k] = 0.0 if i != j else (1.5 if e == 0 else 0.5)
    forged = dataclasses.replace(res, x=x)
    report = forged.check()
    assert not report.valid
    failed = [item for item in report.items if not item.passed]
    assert [item.name for item in failed] == [sigma.name]
    # and the identity itself holds, so the old check would have passed it
    assert all(item.passed for item in report.items if item.name != sigma.name)


def test_saved_results_keep_their_multipliers(tmp_path):
    from contactopt.sos import SosResult

    (u,) = variables("u")
    prog = SosProgram("multiplier")
    prog.add_nonnegative_on(u ** 2 + 1, ineqs=[1 - u ** 2], multiplier_degree=2)
    res = prog.solve()
    back = SosResult.load(res.save(tmp_path / "r"))
    assert [g.name for g in back.multipliers] == [g.name for g in res.multipliers]
    assert back.multipliers[0].size == 2
    np.testing.assert_array_equal(back.multipliers[0].matrix(back.x),
                                  res.multipliers[0].matrix(res.x))
    assert back.check().valid
