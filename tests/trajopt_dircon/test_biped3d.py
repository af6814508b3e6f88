"""Quaternion floating bases in DIRCON, and the biped3d studies (thesis 5.4.3).

The fast tests transcribe a tumbling free rigid body (q̇ = N(q) v with a quaternion):
the Hermite–Simpson end point converges to DOP853's at fourth order, and the quaternion
norm, pinned only at the first knot, drifts by the scheme's local error only. The
biped3d-walk and biped3d-halt studies' --quick runs are tested in
tests/control/test_biped3d_quick_chain.py (one chain with biped3d-tracked).
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from contactopt.model import ContactSystem, KinematicTree
from contactopt.trajopt.dircon import DirconProblem, Mode
from contactopt.trajopt.quaternion import (add_unit_quaternion, quaternion_norm_error,
                                           quaternion_rows)


def _free_body():
    tree = KinematicTree("3d", name="brick")
    tree.add_floating_base("brick", mass=2.0, com=(0.0, 0.0, 0.0), inertia=(0.1, 0.25, 0.3))
    return ContactSystem(tree, [])


def _tumble(system, q0, v0, T, knots, pin_norm):
    prob = DirconProblem(system, [Mode("flight", (), knots, T)])
    if pin_norm:  # q free at knot 0 except its position: the norm is a free direction
        prob.bound("q", np.r_[q0[:3], -np.inf * np.ones(4)],
                   np.r_[q0[:3], np.inf * np.ones(4)], knots=0)
        prob.program.add_constraint("start_attitude", prob.program.var("q", 0)[3:6] - q0[3:6],
                                    knots=0)
        prob.set_state(0, v=v0)
        add_unit_quaternion(prob)
    else:
        prob.set_initial_state(q0, v0)
    prob.set_initial_guess(q=np.tile(q0, (knots, 1)), v=np.tile(v0, (knots, 1)))
    return prob.solve({"plugin_options": {"print_level": 0}})


def _reference(system, q0, v0, T):
    def f(_, x):
        q, v = x[:7], x[7:]
        return np.r_[system.qdot(q, v), system.forward_dynamics(q, v)]

    return solve_ivp(f, (0, T), np.r_[q0, v0], method="DOP853", rtol=1e-12,
                     atol=1e-12).y[:, -1]


def test_quaternion_rows():
    system = _free_body()
    assert quaternion_rows(system) == [[3, 4, 5, 6]]
    assert quaternion_norm_error(system, [[0, 0, 0, 0, 0, 0, 2.0]]) == pytest.approx(1.0)


def test_free_body_collocation_fourth_order():
    """A brick spun near its unstable middle axis, under gravity, over 1 s: end-point
    error of the quaternion collocation against DOP853 falls at order ≥ 3.5 in h, and
    the norm pinned at knot 0 stays within 1e-6 of 1 elsewhere."""
    system = _free_body()
    q0 = np.r_[0, 0, 1.0, 0.1, 0.0, 0.0, np.sqrt(1 - 0.01)]
    v0 = np.r_[0.5, 0.0, 3.0, 0.3, 4.0, 0.2]
    T = 1.0
    ref = _reference(system, q0, v0, T)
    errors = []
    for knots in (9, 17, 33):
        r = _tumble(system, q0, v0, T, knots, pin_norm=True)
        assert r.success
        x = np.r_[r.q[-1], r.v[-1]]
        errors.append(np.abs(x - ref).max())
        assert quaternion_norm_error(system, r.q) < 1e-6
        assert abs(np.linalg.norm(r.q[0, 3:7]) - 1) < 1e-12
    order = np.polyfit(np.log([1 / 8, 1 / 16, 1 / 32]), np.log(errors), 1)[0]
    assert order >= 3.5, (errors, order)
    assert errors[-1] < 1e-4


def test_free_body_fixed_start_matches_pinned_norm():
    """A fully fixed unit start (the norm then needs no pin) gives the same trajectory."""
    system = _free_body()
    q0 = np.r_[0, 0, 1.0, 0.0, 0.0, 0.0, 1.0]
    v0 = np.r_[0.0, 0.0, 2.0, 1.0, 2.0, -1.0]
    a = _tumble(system, q0, v0, 0.5, 9, pin_norm=False)
    b = _tumble(system, q0, v0, 0.5, 9, pin_norm=True)
    np.testing.assert_allclose(a.q, b.q, atol=1e-8)
    np.testing.assert_allclose(a.v, b.v, atol=1e-8)
    chk = a.check()
    assert chk.passed and chk.integration_error < 1e-4
