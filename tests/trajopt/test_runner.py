"""The FastRunner-class runner of 4.2.4: model structure, geometry against hand-written
planar kinematics, energy conservation, Jacobians by finite differences."""
from __future__ import annotations

import numpy as np
import pytest

from contactopt.model.validation import passive_energy_drift, without_dampers
from contactopt.robots import build_model
from contactopt.robots.runner import MOTORS, TOES, RunnerParams, motor_columns, runner

SYSTEM = build_model("runner")
P = RunnerParams()


def test_class_of_the_thesis_13_dof_6_contacts_16_limits_2_motors():
    s = SYSTEM
    assert (s.nq, s.nv) == (13, 13)
    kinds = [type(c.constraint).__name__ for c in s.contacts]
    assert kinds.count("PointContact") == 6 and kinds.count("JointLimit") == 16
    assert s.n_contacts == 22            # the thesis's 22 discrete variables
    assert [s.actuator_names[i] for i in motor_columns(s)] == list(MOTORS)
    bare = runner(RunnerParams(clutch_channels=False))
    assert bare.actuator_names == list(MOTORS)
    assert bare.nu == 2


def _tips_by_hand(q):
    """Toe tips from planar kinematics written out: rotation a about +y sends the local
    −z axis to (−sin a, −cos a); the knee turns about −y."""
    n = SYSTEM.q_names
    x, z, pitch = q[0], q[1], q[2]
    tips = []
    for side in ("left", "right"):
        a1 = pitch + q[n.index(f"{side}_hip")]
        knee = np.array([x, z]) + P.thigh_length * np.array([-np.sin(a1), -np.cos(a1)])
        a2 = a1 - q[n.index(f"{side}_knee")]
        foot = knee + P.shank_length * np.array([-np.sin(a2), -np.cos(a2)])
        for toe, length, alpha in zip(TOES, P.toe_lengths, P.toe_angles):
            a3 = a2 + alpha + q[n.index(f"{side}_{toe}_toe")]
            tips.append(foot + length * np.array([-np.sin(a3), -np.cos(a3)]))
    return np.array(tips)


def _random_q(rng):
    return SYSTEM.nominal_q + rng.uniform(-0.5, 0.5, SYSTEM.nq)


def test_contact_gaps_and_limit_gaps_match_hand_geometry():
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = _random_q(rng)
        phi = SYSTEM.phi(q)
        np.testing.assert_allclose(phi[:6], _tips_by_hand(q)[:, 1], atol=1e-12)
        n = SYSTEM.q_names
        knee = q[n.index("left_knee")]
        np.testing.assert_allclose(phi[6:8], [knee - P.knee_lower, P.knee_upper - knee],
                                   atol=1e-12)


def test_jacobians_by_finite_differences():
    rng = np.random.default_rng(2)
    eps = 1e-6
    for _ in range(3):
        q, v = _random_q(rng), rng.uniform(-1, 1, SYSTEM.nv)
        fd_phi = (SYSTEM.phi(q + eps * v) - SYSTEM.phi(q - eps * v)) / (2 * eps)
        np.testing.assert_allclose(SYSTEM.J_n(q) @ v, fd_phi, atol=1e-7)
        fd_x = (_tips_by_hand(q + eps * v)[:, 0] - _tips_by_hand(q - eps * v)[:, 0]) / (2 * eps)
        np.testing.assert_allclose(SYSTEM.J_t(q) @ v, fd_x, atol=1e-7)


def test_energy_conserved_with_dampers_off_and_lost_with_them():
    rng = np.random.default_rng(0)
    q0 = SYSTEM.nominal_q + np.r_[0, 2.0, 0, rng.uniform(-0.3, 0.3, SYSTEM.nq - 3)]
    v0 = rng.uniform(-1, 1, SYSTEM.nv)
    free = passive_energy_drift(without_dampers(SYSTEM), q0, v0, duration=0.5, h=1e-3)
    assert free.relative_drift <= 1e-6      # RK4 at h = 1e-3, as tests/model
    assert free.max_kinetic_energy > 1.0
    damped = passive_energy_drift(SYSTEM, q0, v0, duration=0.5, h=1e-3)
    assert damped.relative_drift > 1e-4
