"""The QP controller (5.19): LQR equivalence (5.3's claim), limits, contact set, failures,
and closed-loop push recovery of the five-link biped standing in double support."""
import logging

import numpy as np
import pytest

from contactopt.control import (ClosedLoopResult, QPController, design_lqr,
                                run_closed_loop, state_weight, static_nominal)
from contactopt.control.qp_solvers import QPSolution
from contactopt.robots import CartPoleParams, build_model, cart_pole
from contactopt.sim import Disturbance

from .systems import biped_double_support

FEET = ["left_foot", "right_foot"]


@pytest.fixture(scope="module")
def biped():
    system = build_model("five-link-biped", jit=True)
    q = biped_double_support(system)
    nominal = static_nominal(system, q, FEET, duration=3.0, samples=151)
    lqr = design_lqr(system, nominal, state_weight(system, 100.0, 1.0), 0.01)
    return system, q, nominal, lqr


def on_manifold_velocity(lqr, rng, size):
    P = lqr.P[0][0]
    x = P.T @ rng.normal(size=P.shape[0])
    return size * x[len(x) // 2:] / np.linalg.norm(x[len(x) // 2:])


def test_qp_without_active_inequalities_returns_the_lqr_input(biped, rng):
    system, q, nominal, lqr = biped
    ctrl = QPController(system, lqr, force_regularization=1e-12)
    assert np.allclose(ctrl(0.0, q, np.zeros(system.nv)), nominal.u[0], atol=1e-6)
    for _ in range(3):
        v = on_manifold_velocity(lqr, rng, 0.2)
        u_qp, u_lqr = ctrl(0.1, q, v), lqr.policy(0.1, q, v)
        assert np.abs(u_qp - u_lqr).max() < 1e-5 * np.abs(u_lqr - nominal.u[0]).max()
    # off the nominal configuration the two agree to second order in x̃
    errs = []
    for size in (1e-2, 5e-3):
        dq = size * np.r_[0, 0, 1.0, 0.5, -0.5, 0.3, 0.2]
        errs.append(np.abs(ctrl(0.1, q + dq, np.zeros(7)) - lqr.policy(0.1, q + dq,
                                                                       np.zeros(7))).max())
    assert errs[1] < 0.35 * errs[0]
    assert not any(ctrl.stats.failed)


def test_cart_pole_qp_is_lqr_and_saturates_at_the_input_limit():
    limited = cart_pole(CartPoleParams(force_limit=5.0))
    q0 = np.array([0.0, np.pi])
    nominal = static_nominal(limited, q0, duration=3.0, samples=151)
    lqr = design_lqr(limited, nominal, np.diag([10.0, 10, 1, 1]), 0.1)
    ctrl = QPController(limited, lqr)
    small, large = np.array([0.0, np.pi + 1e-3]), np.array([0.0, np.pi + 0.3])
    v = np.array([0.01, -0.02])                       # q = q₀: exactly the LQR input
    assert np.allclose(ctrl(0.0, q0, v), lqr.policy(0.0, q0, v), rtol=1e-9, atol=1e-9)
    assert np.allclose(ctrl(0.0, small, np.zeros(2)), lqr.policy(0.0, small, np.zeros(2)),
                       rtol=1e-5)
    assert np.abs(lqr.policy(0.0, large, np.zeros(2))).max() > 5.0
    assert np.allclose(np.abs(ctrl(0.0, large, np.zeros(2))), 5.0)


def _right_foot_up_plan(q):
    """A constant plan standing on the left foot with the base 3 cm above ``q``, so the
    right foot, on the ground at ``q``, is an unplanned contact there."""
    from contactopt.control import Nominal
    q_plan = q.copy()
    q_plan[1] += 0.03
    t = np.linspace(0.0, 1.0, 11)
    return Nominal.build(t, np.tile(q_plan, (11, 1)), np.zeros((11, 7)), np.zeros((11, 4)),
                         ["left_foot"])


def test_unplanned_contact_enters_the_qp(biped):
    """The plan has the right foot 3 cm up; on the ground it is an unplanned contact."""
    system, q, _, _ = biped
    plan = _right_foot_up_plan(q)
    ctrl = QPController(system, design_lqr(system, plan, 1.0, 1.0))
    contacts, unplanned = ctrl.contact_set(0.0, q, system.phi(q))
    assert {c.name for c, _ in contacts} == {"left_foot", "right_foot"} and unplanned == 1
    up = q.copy()
    up[1] += 0.01                           # both feet 1 cm up: the planned one stays in
    contacts, unplanned = ctrl.contact_set(0.0, up, system.phi(up))
    assert [c.name for c, _ in contacts] == ["left_foot"] and unplanned == 0
    u = ctrl(0.0, q, np.zeros(7))
    assert np.all(np.isfinite(u)) and ctrl.stats.unplanned == [1]


def test_unplanned_contact_modes_sticking_released_best(biped):
    """An unplanned contact (the right foot on the ground, planned 3 cm up): "sticking"
    holds its normal acceleration at zero; "released" gives it no force and only keeps it
    from accelerating into the ground; "best" applies the cheaper of the two QPs, their
    costs recomputed here from the data each one solves."""
    from contactopt.control.qp import _solve
    system, q, _, _ = biped
    plan = _right_foot_up_plan(q)
    lqr = design_lqr(system, plan, state_weight(system, 100.0, 1.0), 0.01)
    right = {c.name: c.index for c in system.contacts}["right_foot"]
    v = np.zeros(system.nv)
    out = {}
    for mode in ("sticking", "released"):
        ctrl = QPController(system, lqr, unplanned=mode)
        data, ctx = ctrl.build(0.0, q, v)
        sol = _solve(ctrl.backend, data, ctx["n_ineq"])
        assert sol.success and ctx["unplanned"] == 1
        vdot = ctx["M"] @ sol.z + ctx["m0"]
        out[mode] = (system.J_n(q)[right] @ vdot, 0.5 * sol.z @ data[0] @ sol.z
                     + data[1] @ sol.z, sol.z[:system.nu], ctx)
    assert abs(out["sticking"][0]) < 1e-8
    assert out["released"][0] > -1e-9 and out["released"][3]["n_ineq"] == 1
    assert out["released"][3]["nb"] < out["sticking"][3]["nb"]    # no force on it
    best = QPController(system, lqr, unplanned="best")
    cheaper = min(out.values(), key=lambda o: o[1])
    assert np.allclose(best(0.0, q, v), cheaper[2], atol=1e-9)
    with pytest.raises(ValueError, match="unplanned"):
        QPController(system, lqr, unplanned="maybe")


class FailingBackend:
    name = "failing"

    def solve(self, H, f, A, b, lb, ub):
        return QPSolution(np.full(len(f), np.nan), False, "forced failure", 0, 0.0)


def test_a_failed_qp_falls_back_and_is_logged(biped, caplog):
    system, q, nominal, lqr = biped
    ctrl = QPController(system, lqr, slack_weight=None)
    ctrl.backend = FailingBackend()
    v = np.zeros(system.nv)
    v[0] = 0.05
    with caplog.at_level(logging.WARNING, logger="contactopt.control"):
        u = ctrl(0.2, q, v)
    assert np.all(np.isfinite(u))
    assert np.allclose(u, np.clip(lqr.policy(0.2, q, v), -300, 300))
    assert ctrl.stats.failed == [True] and "fallback lqr" in caplog.text
    relaxed = QPController(system, lqr)
    relaxed.backend = FailingBackend()
    u2 = relaxed(0.2, q, v)                # the relaxed QP (with slacks) takes over
    assert relaxed.stats.relaxed == [True] and relaxed.stats.failed == [False]
    assert np.abs(u2 - u).max() < 1.0


def test_biped_standing_recovers_from_a_push(biped, tmp_path):
    system, q, nominal, lqr = biped
    ctrl = QPController(system, lqr)
    push = np.zeros(system.nv)
    push[0] = -4.0                            # N·s backward at the torso
    res = run_closed_loop(system, ctrl, nominal, duration=2.5, control_rate=500,
                          disturbances=[Disturbance(0.5, push)])
    err = np.abs(res.position_error())
    assert err[600:].max() > 5e-3             # the push did move the robot …
    assert err[-1].max() < 1e-2               # … and the controller brought it back
    assert res.min_gap(system) > -1e-4
    assert not res.stats["qp_failed"].any()
    assert len(res.qp_solve_times()) == 1250
    back = ClosedLoopResult.load(res.save(tmp_path / "push"))
    assert np.array_equal(back.sim.q, res.sim.q) and back.control_rate == 500
    assert np.array_equal(back.stats["qp_solve_time"], res.stats["qp_solve_time"])


def test_osqp_backend_gives_the_same_input(biped, rng):
    pytest.importorskip("osqp")
    system, q, nominal, lqr = biped
    daqp_ctrl, osqp_ctrl = QPController(system, lqr), QPController(system, lqr, solver="osqp")
    for _ in range(3):
        v = on_manifold_velocity(lqr, rng, 0.3)
        assert np.allclose(daqp_ctrl(0.1, q, v), osqp_ctrl(0.1, q, v), atol=1e-3)
    from contactopt.errors import SolverUnavailable
    with pytest.raises(SolverUnavailable, match="unknown QP solver"):
        QPController(system, lqr, solver="proxsuite")


def test_tracking_a_simulated_swing_of_the_cart_pole():
    """Any simulated trajectory is a consistent nominal: track one from a perturbed start
    and compare with the same start left open loop."""
    from contactopt.control import Nominal
    from contactopt.sim import simulate
    system = cart_pole()
    force = lambda t, q, v: np.array([3.0 * np.sin(4 * t)])   # noqa: E731
    sim = simulate(system, [0.0, 0.4], [0.0, 0.0], 2.0, h=2e-3, controller=force)
    nominal = Nominal.from_simulation(sim)
    lqr = design_lqr(system, nominal, np.diag([100.0, 100.0, 1.0, 1.0]), 1e-3)
    q0 = np.array([0.05, 0.5])
    closed = run_closed_loop(system, QPController(system, lqr), nominal, h=2e-3,
                             control_rate=None, q0=q0)
    opened = run_closed_loop(system, lambda t, q, v: nominal.sample(t)[2], nominal,
                             h=2e-3, control_rate=None, q0=q0)
    e_closed = np.abs(closed.position_error()[-1]).max()
    e_open = np.abs(opened.position_error()[-1]).max()
    assert e_closed < 0.05 * e_open and e_closed < 5e-3, (e_closed, e_open)
