"""Task terms of 4.2.2 (contactopt.trajopt.tasks) against closed-form answers: partial
keyframes, force closure (its LP check and its NLP constraint), the contact-force cost."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.model import (ContactSystem, Ellipse, KinematicTree, ShapeContact,
                              prismatic, revolute)
from contactopt.trajopt import ContactImplicitProblem
from contactopt.trajopt.tasks import (add_contact_force_cost, add_force_closure,
                                      fix_coordinates, force_closure_margin)

from .trajopt_systems import point_mass

R, TIP, MU, MARGIN = 0.1, 0.01, 0.5, 0.01
DISC = ("disc_x", "disc_z", "disc_pitch")


def two_finger_disc():
    """A free disc at the origin and two point fingers on arms pivoting at the origin,
    so each fingertip stays on the disc's surface at polar angle ψ_i (no gravity)."""
    tree = KinematicTree("fixed", gravity=0.0, name="two-finger-disc")
    for i in (1, 2):
        tree.add_body(f"arm{i}", parent="world", mass=0.1, com=(R / 2, 0, 0), inertia=1e-3,
                      joint=revolute(f"psi{i}", "y", gear=1.0))
    tree.add_body("disc_x", parent="world", mass=0.0, joint=prismatic("disc_x", "x"))
    tree.add_body("disc_z", parent="disc_x", mass=0.0, joint=prismatic("disc_z", "z"))
    tree.add_body("disc", parent="disc_z", mass=1.0, inertia=5e-3,
                  joint=revolute("disc_pitch", "y"))
    contacts = [ShapeContact(f"finger{i}", f"arm{i}", (R + TIP, 0, 0), "disc", Ellipse(R, R),
                             mu=MU, radius=TIP) for i in (1, 2)]
    return ContactSystem(tree, contacts, planar=True, name="two-finger-disc")


def closure_margin(delta):
    """Two contacts π − δ apart on a disc: the only internal force is a squeeze along the
    chord, at δ/2 from each normal, so with Σc = 1 the margin is (μ − tan(δ/2))/2."""
    return 0.5 * (MU - np.tan(delta / 2))


@pytest.mark.parametrize("delta", [0.0, 0.6, 1.2])
def test_force_closure_lp_margin_of_two_fingers_on_a_disc(delta):
    system = two_finger_disc()
    q = np.array([0.0, np.pi - delta, 0.0, 0.0, 0.0])
    fc = force_closure_margin(system, q, ["finger1", "finger2"], DISC)
    assert fc.margin == pytest.approx(closure_margin(delta), abs=1e-9)
    assert fc.rank == 3 and fc.max_gap < 1e-12
    assert fc.holds() == (2 * np.arctan(MU) > delta)


def test_force_closure_lp_single_direction_has_no_closure():
    """Both fingers at the same point: G has rank 2 (no torque), never force closure."""
    fc = force_closure_margin(two_finger_disc(), np.zeros(5), ["finger1", "finger2"], DISC)
    assert fc.rank == 2 and not fc.holds()


def _closure_program(target_delta, margin=MARGIN):
    system = two_finger_disc()
    prob = ContactImplicitProblem(system, 1, duration=0.1)
    q0 = np.array([0.0, np.pi - 0.3, 0.0, 0.0, 0.0])
    prob.set_initial_state(q0, np.zeros(5))
    fix_coordinates(prob, 1, q={"psi1": 0.0, "disc_x": 0.0, "disc_z": 0.0, "disc_pitch": 0.0})
    add_force_closure(prob, ["finger1", "finger2"], DISC, knots=1, margin=margin)
    prob.add_final_cost("reach", (prob.symbol("q")[1] - (np.pi - target_delta)) ** 2)
    prob.add_running_cost("effort", 1e-8 * ca.sumsqr(prob.symbol("u")))
    prob.set_initial_guess(q=np.vstack([q0, q0]))
    return prob


def test_force_closure_constraint_stops_the_finger_at_the_cone_boundary():
    """Pulled towards δ = 1.2 rad (no closure for μ = 0.5), the second finger stops where
    the margin constraint is active: (μ − tan(δ/2))/2 = m, δ* = 2 atan(μ − 2m)."""
    res = _closure_program(1.2).solve({"raise_on_failure": False})
    assert res.success, res.program.message
    delta = np.pi - res.q[1, 1]
    assert delta == pytest.approx(2 * np.arctan(MU - 2 * MARGIN), abs=1e-6)
    fc = force_closure_margin(res.system, res.q[1], ["finger1", "finger2"], DISC)
    assert fc.holds() and fc.margin == pytest.approx(MARGIN, abs=1e-6)


def test_force_closure_constraint_inactive_inside_the_cones():
    res = _closure_program(0.5).solve({"raise_on_failure": False})
    assert res.success and np.pi - res.q[1, 1] == pytest.approx(0.5, abs=1e-6)


def test_unreachable_force_closure_margin_is_reported_failed():
    """Two fingers reach at most margin μ/2 = 0.25 (antipodal): asking 0.3 must fail,
    with the violated group named, never a success."""
    res = _closure_program(0.5, margin=0.3).solve({"raise_on_failure": False,
                                                   "max_iter": 300})
    assert not res.success and "'force_closure:cone'" in res.program.message


def test_force_closure_refuses_bad_requests():
    prob = ContactImplicitProblem(two_finger_disc(), 2)
    with pytest.raises(ModelError, match="no contact 'thumb'"):
        add_force_closure(prob, ["finger1", "thumb"], DISC, knots=1)
    with pytest.raises(ModelError, match="no velocity coordinate"):
        add_force_closure(prob, ["finger1", "finger2"], ("disc_y",), knots=1)
    with pytest.raises(ModelError, match="margin must lie in"):
        add_force_closure(prob, ["finger1", "finger2"], DISC, knots=1, margin=0.6)
    with pytest.raises(ModelError, match="no configuration coordinate"):
        fix_coordinates(prob, 1, q={"psi3": 0.0})


def test_partial_keyframe_matches_the_least_norm_optimum():
    """A frictionless point mass from rest at 0 back to rest at 0, with only x held at a
    keyframe x_K = a: min Σ h u² under linear backward-Euler dynamics (4.2) is the
    least-norm solution of three linear conditions on u (solved here by NumPy)."""
    N, T, K, a, m = 10, 1.0, 4, 0.3, 1.0
    system = point_mass(mu=0.0)
    prob = ContactImplicitProblem(system, N, duration=T)
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state([0, 0], [0, 0])
    fix_coordinates(prob, K, q={"x": a})
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    res = prob.solve({"raise_on_failure": False})
    h = T / N
    j = np.arange(1, N + 1)
    A = np.vstack([np.ones(N), N - j + 1.0, np.where(j <= K, K - j + 1.0, 0.0)])
    b = np.array([0.0, 0.0, a * m / h ** 2])
    u = A.T @ np.linalg.solve(A @ A.T, b)
    assert res.success
    assert res.q[K, 0] == pytest.approx(a, abs=1e-9)
    np.testing.assert_allclose(res.u[:, 0], u, atol=1e-5)
    assert res.objective == pytest.approx(h * np.sum(u ** 2), rel=1e-7)


def test_contact_force_cost_trades_effort_against_normal_force():
    """A mass resting on the ground, lifted by an actuator u along z, minimizes
    Σ h (u² + w λ_N): each step u* = w/2 and λ_N* = mg − w/2 (the ground cannot launch it,
    so staying put is the only optimum)."""
    N, w, g = 8, 4.0, 9.81
    system = point_mass(actuated=("z",))
    prob = ContactImplicitProblem(system, N, duration=0.8)
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state([0, 0], [0, 0])
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    add_contact_force_cost(prob, ["ground"], weight=w)
    res = prob.solve({"raise_on_failure": False})
    assert res.success
    np.testing.assert_allclose(res.u[:, 0], w / 2, atol=1e-6)
    np.testing.assert_allclose(res.lambda_n[:, 0], g - w / 2, atol=1e-6)
    assert res.program.costs["contact_force"] == pytest.approx(0.8 * w * (g - w / 2),
                                                               rel=1e-7)
    with pytest.raises(ModelError, match="no contact 'toe'"):
        add_contact_force_cost(prob, ["toe"])
