"""The QP's swing-height term (QPOptions.swing_weight): the swing foot's normal
acceleration pulled to φ̈_des = φ̈₀ + k_p (φ₀ − φ) + k_d (φ̇₀ − φ̇), recomputed here from
the model and the LQR's nominal accelerations, never from the controller's profile."""
import numpy as np
import pytest

from contactopt.control import Nominal, QPController, design_lqr, state_weight
from contactopt.robots import build_model

from .systems import biped_double_support


@pytest.fixture(scope="module")
def swing():
    """The five-link biped planned on its left foot with the base 3 cm up (the right foot
    3 cm above the ground in the plan), a constant plan."""
    system = build_model("five-link-biped", jit=True)
    q = biped_double_support(system)
    q_plan = q.copy()
    q_plan[1] += 0.03
    t = np.linspace(0.0, 1.0, 11)
    plan = Nominal.build(t, np.tile(q_plan, (11, 1)), np.zeros((11, 7)),
                         np.zeros((11, 4)), ["left_foot"])
    lqr = design_lqr(system, plan, state_weight(system, 100.0, 1.0), 0.01)
    right = {c.name: c.index for c in system.contacts}["right_foot"]
    return system, q_plan, lqr, right


def _achieved(system, ctrl, q, v, right):
    """(φ̈ of the right foot under the QP's solution, the solution's input)."""
    from contactopt.control.qp import _solve
    data, ctx = ctrl.build(0.3, q, v)
    sol = _solve(ctrl.backend, data, ctx["n_ineq"])
    assert sol.success
    vdot = ctx["M"] @ sol.z + ctx["m0"]
    return (system.J_n(q)[right] @ vdot + system.Jdot_v(q, v)[0][right],
            sol.z[:system.nu], ctx)


def test_swing_term_tracks_the_desired_gap_acceleration(swing):
    system, q_plan, lqr, right = swing
    q = q_plan.copy()
    q[5] -= 0.05                   # a right-leg joint off the plan: the foot lower
    v = np.zeros(system.nv)
    v[5] = 0.2
    phi, phi0 = system.phi(q)[right], system.phi(q_plan)[right]
    assert 0.002 < phi0 - phi and phi > 0           # below its nominal, not touching
    kp, kd = 400.0, 40.0
    k, w = lqr.nominal.locate(0.3)
    vdot0 = (1 - w) * lqr.vdot[k] + w * lqr.vdot[k + 1]
    ddphi0 = system.J_n(q_plan)[right] @ vdot0      # v₀ = 0: no J̇v term
    des = ddphi0 + kp * (phi0 - phi) + kd * (0.0 - system.J_n(q)[right] @ v)
    free, u_free, ctx_free = _achieved(system, QPController(system, lqr), q, v, right)
    held, u_held, ctx = _achieved(system, QPController(system, lqr, swing_weight=1e6,
                                                       swing_gains=(kp, kd)), q, v, right)
    assert ctx["n_swing"] == 1 and ctx_free["n_swing"] == 0
    assert abs(held - des) < 1e-3 * abs(des)
    assert abs(free - des) > 0.1 * abs(des)         # without the term it is not tracked
    # a moderate weight lies between: the LQR's choice moved toward φ̈_des
    mid, _, _ = _achieved(system, QPController(system, lqr, swing_weight=1.0,
                                               swing_gains=(kp, kd)), q, v, right)
    assert abs(mid - des) < abs(free - des)
    # one-sided: above its nominal height the foot is left to the LQR
    up = q_plan.copy()
    up[5] += 0.05
    assert system.phi(up)[right] > phi0
    one = QPController(system, lqr, swing_weight=1e6, swing_below=0.0)
    _, u_one, ctx_one = _achieved(system, one, up, np.zeros(7), right)
    _, u_ref, _ = _achieved(system, QPController(system, lqr), up, np.zeros(7), right)
    assert ctx_one["n_swing"] == 0 and np.allclose(u_one, u_ref, atol=1e-9)


def test_swing_term_is_off_for_planned_contacts_and_checks_its_options(swing):
    system, q_plan, lqr, right = swing
    from contactopt.control import static_nominal
    q = biped_double_support(system)
    stand = static_nominal(system, q, ["left_foot", "right_foot"], duration=1.0,
                           samples=11)
    lqr2 = design_lqr(system, stand, state_weight(system, 100.0, 1.0), 0.01)
    v = np.full(system.nv, 0.05)
    on = QPController(system, lqr2, swing_weight=10.0)
    off = QPController(system, lqr2)
    assert on.build(0.2, q, v)[1]["n_swing"] == 0   # both feet planned: no swing rows
    assert np.allclose(on(0.2, q, v), off(0.2, q, v), atol=1e-12)
    with pytest.raises(ValueError, match="swing_weight"):
        QPController(system, lqr, swing_weight=-1.0)
    with pytest.raises(ValueError, match="swing_gains"):
        QPController(system, lqr, swing_gains=(1.0,))
    with pytest.raises(ValueError, match="swing_below"):
        QPController(system, lqr, swing_below=-1e-3)
