"""Lemke against exhaustive enumeration; native against NumPy; PGS; failures carry data."""
import numpy as np
import pytest

from contactopt.errors import DimensionError, SolveError
from contactopt.sim.lcp import (LCPStatus, Lemke, enumerate_solutions, lemke, pgs,
                                residual)


def _random_problem(rng, kind):
    n = int(rng.integers(1, 7))
    A = rng.normal(size=(n, n))
    if kind == "p-matrix":   # positive definite (nonsymmetric), hence a P-matrix
        M = A @ A.T + 0.1 * np.eye(n) + (A - A.T)
    else:  # positive semidefinite, rank-deficient: integer data, so the rank is exact
        r = int(rng.integers(0, n + 1))
        B = rng.integers(-2, 3, size=(n, r)).astype(float)
        S = np.triu(rng.integers(-2, 3, size=(n, n)).astype(float), 1)
        M = B @ B.T + (S - S.T if kind == "psd-skew" else 0.0)
    q = rng.normal(size=n)
    if rng.random() < 0.3:           # integer q as well: ties in the ratio test
        q = np.round(2 * q)
    if rng.random() < 0.2:
        q[: n // 2] = 0.0
    return M, q


@pytest.mark.parametrize("kind", ["p-matrix", "psd", "psd-skew"])
def test_lemke_agrees_with_enumeration(kind):
    rng = np.random.default_rng({"p-matrix": 1, "psd": 2, "psd-skew": 3}[kind])
    solver = Lemke()
    infeasible = 0
    for _ in range(1500):
        M, q = _random_problem(rng, kind)
        found = enumerate_solutions(M, q)
        sol = solver.solve(M, q, check=False)
        if found:
            assert sol.success, (M, q, sol)
            assert residual(M, q, sol.z) < 1e-8
            if kind == "p-matrix":     # the solution is unique
                assert len(found) == 1
                np.testing.assert_allclose(sol.z, found[0], atol=1e-7)
            else:                      # w is unique for monotone LCPs with symmetric M
                if kind == "psd":
                    np.testing.assert_allclose(sol.w, M @ found[0] + q, atol=1e-7)
        else:
            infeasible += 1
            assert not sol.success       # infeasible, or inaccurate on a near-singular M
    if kind != "p-matrix":
        assert infeasible > 50       # the infeasible branch really was exercised


def test_native_and_numpy_pivot_identically():
    rng = np.random.default_rng(7)
    native, ref = Lemke("native"), Lemke("numpy")
    for _ in range(500):
        M, q = _random_problem(rng, ["p-matrix", "psd", "psd-skew"][rng.integers(3)])
        a, b = native.solve(M, q, check=False), ref.solve(M, q, check=False)
        assert a.status == b.status and a.iterations == b.iterations
        np.testing.assert_allclose(a.z, b.z, atol=1e-10)


def test_failure_raises_with_problem_and_iterate():
    M, q = np.array([[0.0, 0.0], [0.0, 1.0]]), np.array([-1.0, -1.0])
    with pytest.raises(SolveError, match="no solution") as err:
        lemke(M, q)
    assert err.value.status is LCPStatus.INFEASIBLE
    np.testing.assert_array_equal(err.value.problem[0], M)
    z = err.value.last_iterate       # the best almost-complementary iterate: z ≥ 0
    assert z.shape == (2,) and np.all(z >= 0) and np.all(np.isfinite(z))


def test_covering_vector_and_trivial_cases():
    M = np.array([[2.0, 1.0], [1.0, 2.0]])
    q = np.array([-1.0, -1.0])
    for d in (None, [1.0, 3.0], [0.2, 5.0]):
        np.testing.assert_allclose(lemke(M, q, d).z, [1 / 3, 1 / 3], atol=1e-12)
    assert lemke(M, np.array([1.0, 0.0])).iterations == 0
    with pytest.raises(DimensionError, match="covering vector"):
        lemke(M, q, [1.0, -1.0])
    with pytest.raises(DimensionError, match="2×2"):
        lemke(np.eye(3), q)


def test_pgs_solves_spd_and_refuses_zero_diagonal():
    rng = np.random.default_rng(3)
    for _ in range(50):
        A = rng.normal(size=(5, 5))
        M, q = A @ A.T + np.eye(5), rng.normal(size=5)
        np.testing.assert_allclose(pgs(M, q, tol=1e-14).z, lemke(M, q).z, atol=1e-9)
    with pytest.raises(SolveError, match="positive diagonal"):
        pgs(np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([-1.0, 1.0]))
    with pytest.raises(SolveError, match="did not converge"):
        pgs([[1.0, 0.9], [0.9, 1.0]], [-1.0, -1.0], max_iter=2)
