"""Property tests of the polynomial algebra: ring axioms, derivative rules, substitution
and evaluation against plain numeric arithmetic, closed-form integrals."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactopt.errors import ModelError
from contactopt.sos.polynomial import Poly, variable, variables

VARS = ("x", "y", "z")


@st.composite
def polys(draw, max_terms=5, max_exp=3):
    n = draw(st.integers(0, max_terms))
    exps = draw(st.lists(st.lists(st.integers(0, max_exp), min_size=3, max_size=3),
                         min_size=n, max_size=n))
    coefs = draw(st.lists(st.integers(-5, 5), min_size=n, max_size=n))
    return Poly(VARS, np.array(exps, dtype=np.int64).reshape(-1, 3), np.array(coefs, float))


points = st.lists(st.floats(-2, 2, allow_nan=False), min_size=3, max_size=3).map(
    lambda v: np.array(v).reshape(1, 3))

FAST = settings(max_examples=60, deadline=None)


@FAST
@given(polys(), polys(), polys())
def test_ring_axioms(p, q, r):
    assert (p + q) == (q + p)
    assert (p * q) == (q * p)
    assert ((p + q) + r) == (p + (q + r))
    assert ((p * q) * r) == (p * (q * r))
    assert (p * (q + r)) == (p * q + p * r)
    assert (p + 0.0) == p and (p * 1.0) == p
    assert (p - p).nterms == 0
    assert (p * 0.0).nterms == 0


@FAST
@given(polys(), polys(), points)
def test_evaluation_is_a_homomorphism(p, q, pt):
    pv, qv = p.evaluate(pt)[0], q.evaluate(pt)[0]
    assert (p + q).evaluate(pt)[0] == pytest.approx(pv + qv, abs=1e-9)
    assert (p * q).evaluate(pt)[0] == pytest.approx(pv * qv, rel=1e-9, abs=1e-9)
    assert (p ** 2).evaluate(pt)[0] == pytest.approx(pv ** 2, rel=1e-9, abs=1e-9)


@FAST
@given(polys(), polys(), st.sampled_from(VARS))
def test_derivative_rules(p, q, v):
    assert (p + q).diff(v) == p.diff(v) + q.diff(v)
    assert (p * q).diff(v) == p.diff(v) * q + p * q.diff(v)     # product rule
    assert (3.0 * p).diff(v) == 3.0 * p.diff(v)
    assert p.diff("x").diff("y") == p.diff("y").diff("x")


@FAST
@given(polys(max_terms=4, max_exp=2), polys(max_terms=3, max_exp=2), points)
def test_substitution_matches_numeric_composition(p, q, pt):
    composed = p.subs({"x": q})
    qv = q.evaluate(pt)[0]
    expected = p.evaluate(np.array([[qv, pt[0, 1], pt[0, 2]]]))[0]
    assert composed.evaluate(pt)[0] == pytest.approx(expected, rel=1e-8, abs=1e-8)


@FAST
@given(polys(max_terms=3, max_exp=2), polys(max_terms=3, max_exp=2))
def test_chain_rule(p, q):
    # d/dy p(q(x,y,z), y, z) = p_x(q, y, z) q_y + p_y(q, y, z)
    lhs = p.subs({"x": q}).diff("y")
    rhs = p.diff("x").subs({"x": q}) * q.diff("y") + p.diff("y").subs({"x": q})
    assert (lhs - rhs).is_zero(1e-9)


@FAST
@given(polys(max_terms=4, max_exp=4))
def test_box_integral_matches_gauss_legendre(p):
    nodes, weights = np.polynomial.legendre.leggauss(4)
    lo, hi = np.array([-1.0, 0.0, 0.5]), np.array([0.5, 2.0, 1.5])
    pts = [0.5 * (hi[i] - lo[i]) * nodes + 0.5 * (hi[i] + lo[i]) for i in range(3)]
    w = [0.5 * (hi[i] - lo[i]) * weights for i in range(3)]
    X = np.array(np.meshgrid(*pts, indexing="ij")).reshape(3, -1).T
    W = np.einsum("i,j,k->ijk", *w).reshape(-1)
    quad = float(W @ p.evaluate(X))
    assert p.integrate_box(lo, hi).scalar_value() == pytest.approx(quad, rel=1e-9, abs=1e-9)


def test_ball_integrals_closed_forms():
    x, y, z = variables("x y z")
    one = Poly.constant(1.0, ("x", "y", "z"))
    assert one.integrate_ball(2.0).scalar_value() == pytest.approx(4 / 3 * math.pi * 8)
    # ∫ x² over the unit n-ball = vol(Bⁿ)/(n + 2)
    assert (x ** 2).integrate_ball(1.0).scalar_value() == pytest.approx(4 / 3 * math.pi / 5)
    assert (x * y ** 2).integrate_ball(1.0).scalar_value() == 0.0
    u, v = variables("u v")
    assert (u ** 2 + v ** 2).integrate_ball(1.0, center=[1.0, 0.0]).scalar_value() == \
        pytest.approx(math.pi / 2 + math.pi)


def test_affine_coefficients_and_bilinear_refusal():
    x = variable("x")
    a = Poly.affine(1.0, [0.0, 2.0])          # 1 + 2 z1
    p = a * x ** 2 + x
    assert p.at([0.0, 3.0]) == 7.0 * x ** 2 + x
    assert (p.integrate_box([0.0], [1.0])).at([0.0, 1.0]).scalar_value() == pytest.approx(1.5)
    with pytest.raises(ModelError, match="bilinear"):
        _ = p * a


def test_gradient_and_vectorized_evaluation():
    x, y = variables("x y")
    p = x ** 2 * y + 3 * y
    pts = np.array([[1.0, 2.0], [0.5, -1.0]])
    np.testing.assert_allclose(p.evaluate(pts), [8.0, -3.25])
    np.testing.assert_allclose(p.evaluate_gradient(pts), [[4.0, 4.0], [-1.0, 3.25]])
    np.testing.assert_allclose(p.evaluate({"x": [1.0, 0.5], "y": [2.0, -1.0]}), [8.0, -3.25])


@st.composite
def affine_polys(draw, nd=3):
    p = draw(polys(max_terms=4, max_exp=2))
    lin = draw(st.lists(st.lists(st.integers(-2, 2), min_size=nd, max_size=nd),
                        min_size=p.nterms, max_size=p.nterms))
    return Poly(VARS, p.exps, p.const, np.array(lin, float).reshape(p.nterms, nd))


@FAST
@given(affine_polys(), affine_polys(), polys(max_terms=3, max_exp=2),
       st.lists(st.integers(-3, 3), min_size=3, max_size=3), st.sampled_from(VARS))
def test_affine_coefficients_commute_with_fixing_the_decision(a, b, q, z, v):
    z = np.array(z, float)
    before = (a.exps.copy(), a.const.copy(), None if a.lin is None else a.lin.toarray())
    assert (a + b).at(z) == a.at(z) + b.at(z)
    assert (a - b).at(z) == a.at(z) - b.at(z)
    assert (a * q).at(z) == a.at(z) * q
    assert a.diff(v).at(z) == a.at(z).diff(v)
    assert a.subs({"x": q}).at(z) == a.at(z).subs({"x": q})
    assert a.integrate_box([0, 0, 0], [1, 2, 1]).at(z).scalar_value() == pytest.approx(
        a.at(z).integrate_box([0, 0, 0], [1, 2, 1]).scalar_value()) if a.nterms else True
    # operations never mutate their operands
    np.testing.assert_array_equal(a.exps, before[0])
    np.testing.assert_array_equal(a.const, before[1])
    if before[2] is not None:
        np.testing.assert_array_equal(a.lin.toarray(), before[2])


@FAST
@given(st.integers(0, 2**31 - 1), st.integers(1, 3), st.integers(0, 2))
def test_gram_map_matches_the_quadratic_form(seed, n, degree):
    # the coefficients of m(x)ᵀ Q m(x) from the Gram map (3.25) equal the quadratic form
    from contactopt.sos.monomials import gram_pairs, monomial_basis
    from contactopt.sos.polynomial import monomial_values

    rng = np.random.default_rng(seed)
    basis = monomial_basis(n, degree)
    a = rng.normal(size=(basis.shape[0], basis.shape[0]))
    q = a + a.T
    gm = gram_pairs(basis)
    coef = np.bincount(gm.target, weights=q[gm.rows, gm.cols] * gm.weights,
                       minlength=gm.monomials.shape[0])
    pts = rng.normal(size=(5, n))
    m = monomial_values(pts, basis)
    np.testing.assert_allclose(monomial_values(pts, gm.monomials) @ coef,
                               np.einsum("ki,ij,kj->k", m, q, m), rtol=1e-9, atol=1e-9)
