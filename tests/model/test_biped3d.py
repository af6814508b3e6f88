"""The Atlas-like 3D biped (thesis 5.4.3): dimensions, H and C against Pinocchio on its
exported URDF, contact geometry, left/right symmetry, energy of free flight."""
import numpy as np
import pytest

from contactopt.model.validation import passive_energy_drift
from contactopt.robots import build_model
from contactopt.robots.biped3d import corner_contacts, mirror_maps

from .trees import random_quaternion


@pytest.fixture(scope="module")
def biped():
    return build_model("biped3d")


def _random_state(system, rng, spread=0.6):
    q = np.array(system.nominal_q)
    q[:3] += rng.uniform(-0.5, 0.5, 3)
    q[3:7] = random_quaternion(rng)
    q[7:] += rng.uniform(-spread, spread, system.nq - 7)
    return q, rng.uniform(-2, 2, system.nv)


def test_dimensions_and_standing_pose(biped):
    """36 states in minimal terms (nq = nv + 1 with the quaternion), 12 actuated joints,
    8 sole corners flat on the ground in the nominal pose, knee limits as extra rows."""
    assert (biped.nq, biped.nv, biped.nu) == (19, 18, 12)
    assert 2 * biped.nv == 36
    names = [c.name for c in biped.contacts]
    corners = corner_contacts("left") + corner_contacts("right")
    assert names[:8] == list(corners)
    assert names[8:] == ["limit:left_knee:lower", "limit:left_knee:upper",
                         "limit:right_knee:lower", "limit:right_knee:upper"]
    phi = biped.phi(biped.nominal_q)
    np.testing.assert_allclose(phi[:8], 0.0, atol=1e-12)
    # the pelvis sits above the soles by the leg's vertical extent in the crouch
    p = biped.parameters
    expected = (p.hip_drop + (p.thigh_length + p.shin_length) * np.cos(0.3) + p.sole_depth)
    assert biped.nominal_q[2] == pytest.approx(expected, abs=1e-12)
    # flat feet: a foot's four corners have rank-6 sticking Jacobian (12 rows)
    Jn, Jt = biped.J_n(biped.nominal_q), biped.J_t(biped.nominal_q)
    rows = [biped.contacts[i] for i in range(4)]
    J = np.vstack([Jn[[c.index for c in rows]]] + [Jt[list(c.tangent_rows)] for c in rows])
    assert J.shape == (12, 18) and np.linalg.matrix_rank(J) == 6
    total = sum(b.mass for b in biped.tree.bodies)
    assert total == pytest.approx(p.total_mass)


def test_against_pinocchio(biped):
    """H, C (gravity, Coriolis) and every corner's Jacobian agree with Pinocchio's crba,
    nonLinearEffects and frame Jacobians of the exported URDF to 1e-9."""
    pin = pytest.importorskip("pinocchio")
    from .test_pinocchio_oracle import _contact_jacobian_pin, _pin_model, _to_pin

    system = biped.with_options(joint_limits=False)
    model, _ = _pin_model(system)
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, v = _random_state(system, rng)
        qp, vp, P = _to_pin(system, model, q, v)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(system.mass_matrix(q), P @ M @ P.T, atol=1e-9, rtol=0)
        np.testing.assert_allclose(system.bias(q, v),
                                   P @ pin.nonLinearEffects(model, data, qp, vp),
                                   atol=1e-9, rtol=0)
        Jn, Jt = system.J_n(q), system.J_t(q)
        for c in system.contacts:
            J3 = _contact_jacobian_pin(system, model, data, qp, c.constraint) @ P.T
            np.testing.assert_allclose(Jn[c.index], J3[2], atol=1e-9)
            np.testing.assert_allclose(Jt[list(c.tangent_rows)], J3[[0, 1]], atol=1e-9)


def test_left_right_symmetry(biped):
    """The reflection y → −y with the legs swapped maps solutions to solutions:
    H(M q) = M_v H(q) M_vᵀ, C(M q, M v) = M_v C(q, v), gaps and energy preserved,
    and the maps are involutions."""
    Mq, Mv = mirror_maps(biped)
    np.testing.assert_allclose(Mq @ Mq, np.eye(19), atol=0)
    np.testing.assert_allclose(Mv @ Mv, np.eye(18), atol=0)
    swap = list(range(4, 8)) + list(range(4)) + [10, 11, 8, 9]
    rng = np.random.default_rng(2)
    for _ in range(3):
        q, v = _random_state(biped, rng)
        qm, vm = Mq @ q, Mv @ v
        np.testing.assert_allclose(biped.mass_matrix(qm), Mv @ biped.mass_matrix(q) @ Mv.T,
                                   atol=1e-10)
        np.testing.assert_allclose(biped.bias(qm, vm), Mv @ biped.bias(q, v), atol=1e-9)
        np.testing.assert_allclose(biped.phi(qm), biped.phi(q)[swap], atol=1e-12)
        assert biped.energy(qm, vm) == pytest.approx(biped.energy(q, v), rel=1e-12)
        # the mirrored base pose is the reflection of the pose: y negated, pitch kept
        p, R = biped.body_poses(q)
        pm, Rm = biped.body_poses(qm)
        S = np.diag([1.0, -1.0, 1.0])
        np.testing.assert_allclose(pm[0], S @ p[0], atol=1e-12)
        np.testing.assert_allclose(Rm[0], S @ R[0] @ S, atol=1e-12)


def test_free_flight_conserves_energy_and_momentum(biped):
    """Passive flight tumbling in 3D: energy drift (RK4, h = 1e-3, 0.5 s) below 1e-7 of
    the kinetic energy, the quaternion stays on the unit sphere, and the horizontal
    linear momentum (independently computed from the bodies' centres of mass) is kept."""
    rng = np.random.default_rng(0)
    q0, v0 = np.array(biped.nominal_q), rng.uniform(-1.5, 1.5, biped.nv)
    q0[2] += 1.0
    result = passive_energy_drift(biped, q0, v0, duration=0.5, h=1e-3, record_every=50)
    assert result.relative_drift < 1e-7 and result.max_kinetic_energy > 10.0
    norms = np.linalg.norm(result.q[:, 3:7], axis=1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-9)

    def com(q):
        p, R = biped.body_poses(q)
        bodies = biped.tree.bodies
        m = np.array([b.mass for b in bodies])
        return sum(mi * (pi + Ri @ b.com) for mi, pi, Ri, b in zip(m, p, R, bodies)) / m.sum()

    # horizontal COM motion is uniform: x(t) linear in t, sampled at the recorded times
    c = np.array([com(q) for q in result.q])
    t = result.t
    fit = np.polyfit(t, c[:, :2], 1)
    resid = c[:, :2] - np.outer(t, fit[0]) - fit[1]
    assert np.abs(resid).max() < 1e-8
    # and vertically a parabola with curvature −g/2
    assert np.polyfit(t, c[:, 2], 2)[0] == pytest.approx(-biped.tree.gravity / 2, rel=1e-7)
