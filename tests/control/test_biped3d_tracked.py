"""Constrained LQR on a quaternion floating base (the 3D biped of 5.4.3).

The linearization is taken in tangent coordinates x̃ = (q ⊖ q₀, v − v₀)
(contactopt.control.tangent); every block is checked against finite differences of the
nonlinear quantities it linearizes, computed through the chart's retraction only. The
biped3d-tracked study's --quick run is tested in test_biped3d_quick_chain.py.
"""
import numpy as np
import pytest

from contactopt.control.linearize import ActiveSet, ConstrainedDynamics
from contactopt.control.tangent import difference, retract, state_error
from contactopt.robots import build_model
from contactopt.robots.biped3d import corner_contacts


@pytest.fixture(scope="module")
def biped():
    return build_model("biped3d")


@pytest.fixture(scope="module")
def dyn(biped):
    return ConstrainedDynamics(biped)


def _state(biped, rng):
    q = np.array(biped.nominal_q)
    q[3:7] = [0.05, -0.03, 0.2, 1.0]
    q[3:7] /= np.linalg.norm(q[3:7])
    q[7:] += 0.1 * rng.normal(size=12)
    return q, rng.normal(size=biped.nv), 20 * rng.normal(size=biped.nu)


def test_chart_inverse_and_scale_invariance(biped):
    rng = np.random.default_rng(3)
    q0, _, _ = _state(biped, rng)
    d = 0.4 * rng.normal(size=biped.nv)
    q = retract(q0, d)
    np.testing.assert_allclose(difference(q, q0), d, atol=1e-12)
    q2 = q.copy()
    q2[3:7] *= -3.0  # the same rotation
    np.testing.assert_allclose(difference(q2, q0), d, atol=1e-12)
    x0 = np.r_[q0, np.zeros(biped.nv)]
    np.testing.assert_allclose(state_error(q0, np.zeros(18), x0, 18), 0.0, atol=1e-14)
    # planar models keep plain differences
    assert np.array_equal(state_error([1.0, 2.0], [3.0, 4.0], [0.5, 0.5, 1, 1], 2),
                          [0.5, 1.5, 2.0, 3.0])


@pytest.mark.parametrize("stance", ["left", "double"])
def test_linearization_matches_finite_differences(biped, dyn, stance):
    """A, B and F of the tangent-space linearization against central differences of
    v̇(q₀ ⊕ εδ, v₀ + εṽ, u₀ + εũ), of d/dt(q ⊖ q₀(t)) along both flows, and of the active
    φ and ψ = J v (flat feet: a rank-deficient active set reduced by rows_at)."""
    rng = np.random.default_rng(7)
    q0, v0, u0 = _state(biped, rng)
    names = corner_contacts("left") + (corner_contacts("right") if stance == "double"
                                       else ())
    rows = dyn.rows_at(q0, ActiveSet.of(names))
    assert len(rows) == (6 if stance == "left" else 12)
    lin = dyn.linearize(q0, v0, u0, rows)
    n = biped.nv
    d, dv, du = rng.normal(size=n), rng.normal(size=n), rng.normal(size=biped.nu)
    eps = 1e-6

    def vdot(e):
        return dyn.solve(retract(q0, e * d), v0 + e * dv, u0 + e * du, rows)[0]

    fd = (vdot(eps) - vdot(-eps)) / (2 * eps)
    pred = lin.A[n:] @ np.r_[d, dv] + lin.B[n:] @ du
    np.testing.assert_allclose(pred, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())

    def err_rate(e, h=1e-7):
        q = retract(q0, e * d)
        v = v0 + e * dv
        a = difference(biped.integrate(q, v, h), biped.integrate(q0, v0, h))
        return (a - difference(q, q0)) / h

    fd_kin = (err_rate(1e-4) - err_rate(-1e-4)) / 2e-4
    np.testing.assert_allclose(lin.A[:n] @ np.r_[d, dv], fd_kin, atol=2e-4)

    J_all = np.vstack([biped.J_n(q0), biped.J_t(q0)])
    assert np.allclose(lin.F[:len(rows), :n], J_all[rows], atol=1e-12)

    def psi(e):
        q = retract(q0, e * d)
        return np.vstack([biped.J_n(q), biped.J_t(q)])[rows] @ (v0 + e * dv)

    fd_psi = (psi(eps) - psi(-eps)) / (2 * eps)
    np.testing.assert_allclose(lin.F[len(rows):] @ np.r_[d, dv], fd_psi, rtol=1e-5,
                               atol=1e-6)


def test_impact_map_tangent_derivative(biped, dyn):
    """∂v₊/∂(δ, v₋) of the flat-foot touchdown against central differences."""
    rng = np.random.default_rng(11)
    q0, v0, _ = _state(biped, rng)
    rows = dyn.rows_at(q0, ActiveSet.of(corner_contacts("right")))
    vp, D = dyn.impact_map(q0, v0, rows)
    assert D.shape == (18, 36)
    J = np.vstack([biped.J_n(q0), biped.J_t(q0)])[rows]
    np.testing.assert_allclose(J @ vp, 0.0, atol=1e-9)
    d, dv = rng.normal(size=18), rng.normal(size=18)
    eps = 1e-6
    fd = (dyn.impact_map(retract(q0, eps * d), v0 + eps * dv, rows)[0]
          - dyn.impact_map(retract(q0, -eps * d), v0 - eps * dv, rows)[0]) / (2 * eps)
    np.testing.assert_allclose(D @ np.r_[d, dv], fd, rtol=1e-5, atol=1e-6)
