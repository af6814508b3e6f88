"""J_N, J_T and J̇v against finite differences of φ and of the contact points (one harness
for every model: STYLE.md principle 9)."""
import numpy as np
import pytest

from contactopt.model import ContactSystem, PointContact, ShapeContact
from contactopt.robots import all_models, build_model

from .trees import quadruped_tree, random_state

EPS = 1e-6


def _fd_along(f, q, dq, system):
    """Central difference of f along the velocity dq (through q̇ = N(q) v)."""
    qd = system.qdot(q, dq)
    plus = system.normalize(q + EPS * qd) if system.has_quaternion else q + EPS * qd
    minus = system.normalize(q - EPS * qd) if system.has_quaternion else q - EPS * qd
    return (f(plus) - f(minus)) / (2 * EPS)


def _systems():
    for name in all_models():
        yield name, build_model(name)
    tree, contacts = quadruped_tree(np.random.default_rng(7))
    yield "quadruped", ContactSystem(tree, contacts)


SYSTEMS = dict(_systems())


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_normal_rows_are_gradients_of_phi(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = random_state(system, rng)
        if name == "finger-ellipse":  # keep the tip outside the ellipse, where φ is smooth
            q = system.nominal_q + rng.uniform(-0.2, 0.2, system.nq)
        if system.n_contacts == 0:
            continue
        np.testing.assert_allclose(system.J_n(q) @ v, _fd_along(system.phi, q, v, system),
                                   atol=2e-6)


def _tangent_rate_fd(system, c, q, v):
    """d/dt of Tᵀ p for a point contact on a terrain with constant normal and tangents."""
    import casadi as ca

    contact = c.constraint
    body = [b.name for b in system.tree.bodies].index(contact.body)
    _phi, _n, T = contact.terrain.distance(ca.SX.zeros(3), system.planar)
    T = np.asarray(T, float)

    def point(qq):
        p, R = system.body_poses(qq)
        return T.T @ (p[body] + R[body] @ contact.point)

    return _fd_along(point, q, v, system)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_tangent_rows_are_point_velocities(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(4)
    q, v = random_state(system, rng)
    Jt = system.J_t(q)
    checked = 0
    for c in system.contacts:
        if isinstance(c.constraint, PointContact) and c.constraint.radius == 0:
            np.testing.assert_allclose(Jt[list(c.tangent_rows)] @ v,
                                       _tangent_rate_fd(system, c, q, v), atol=2e-6)
            checked += 1
    assert checked or not any(isinstance(c.constraint, PointContact) and
                              c.constraint.radius == 0 for c in system.contacts)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_jdot_v(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(5)
    q, v = random_state(system, rng)
    if name == "finger-ellipse":
        q = system.nominal_q + rng.uniform(-0.2, 0.2, system.nq)
    Jdn, Jdt = system.Jdot_v(q, v)
    np.testing.assert_allclose(Jdn, _fd_along(lambda qq: system.J_n(qq) @ v, q, v, system),
                               atol=1e-5)
    np.testing.assert_allclose(Jdt, _fd_along(lambda qq: system.J_t(qq) @ v, q, v, system),
                               atol=1e-5)
    if system.n_bilateral:
        np.testing.assert_allclose(
            system.bilateral_Jdot_v(q, v),
            _fd_along(lambda qq: system.bilateral_J(qq) @ v, q, v, system), atol=1e-5)
        np.testing.assert_allclose(system.bilateral_J(q) @ v,
                                   _fd_along(system.bilateral_phi, q, v, system), atol=1e-6)


def test_shape_contact_normal_row_against_fd():
    system = build_model("finger-ellipse")
    assert isinstance(system.unilateral[0], ShapeContact)
    rng = np.random.default_rng(6)
    for _ in range(20):
        q = system.nominal_q + rng.uniform(-0.4, 0.4, 3)
        q[2] = rng.uniform(-np.pi, np.pi)
        if system.phi(q)[0] < 0.005:
            continue
        v = rng.normal(size=3)
        np.testing.assert_allclose(system.J_n(q) @ v, _fd_along(system.phi, q, v, system),
                                   atol=1e-6)
