"""The QP's swing-placement term (QPOptions.step_weight, step_gain): the swing corners'
horizontal accelerations pulled to p̈_des = p̈₀ + k_p (p₀ + Δ − p) + k_d (ṗ₀ − ṗ) with the
capture-point offset Δ = k (v_b − v_b₀)_xy √(z_b₀ / g), recomputed here from the model's
body poses and the LQR's nominal accelerations, never from the controller's profile."""
import numpy as np
import pytest

from contactopt.control import Nominal, QPController, design_lqr, state_weight
from contactopt.control.qp import _solve
from contactopt.robots import build_model
from contactopt.robots.biped3d import corner_contacts


@pytest.fixture(scope="module")
def plan():
    """The 3D biped planned on its left corners with the pelvis 3 cm up (the right foot
    3 cm above the ground in the plan: swinging), a constant plan."""
    system = build_model("biped3d", jit=True)
    q_plan = np.array(system.nominal_q)
    q_plan[2] += 0.03
    n = 11
    nom = Nominal.build(np.linspace(0.0, 1.0, n), np.tile(q_plan, (n, 1)),
                        np.zeros((n, system.nv)), np.zeros((n, system.nu)),
                        [corner_contacts("left")] * n)
    lqr = design_lqr(system, nom, state_weight(system, 200.0, 1.5), 0.1)
    return system, q_plan, lqr


def _corners(system, q, names):
    p, R = system.body_poses(q)
    body = {b.name: i for i, b in enumerate(system.tree.bodies)}
    cons = {c.name: c.constraint for c in system.contacts}
    return np.array([p[body[cons[c].body]] + R[body[cons[c].body]] @ cons[c].point
                     for c in names])


def _state(system, q_plan):
    q = q_plan.copy()
    q[15] -= 0.08                    # right hip pitch: the right foot moved forward
    v = np.zeros(system.nv)
    v[0] = 0.25                      # pelvis moving forward (body frame = world here)
    v[16] = 0.3
    return q, v


def _achieved(system, ctrl, q, v, rows):
    data, ctx = ctrl.build(0.3, q, v)
    sol = _solve(ctrl.backend, data, ctx["n_ineq"])
    assert sol.success
    vdot = ctx["M"] @ sol.z + ctx["m0"]
    return (system.J_t(q) @ vdot + system.Jdot_v(q, v)[1])[rows], ctx


def test_step_term_targets_the_capture_point_offset(plan):
    system, q_plan, lqr = plan
    q, v = _state(system, q_plan)
    right = corner_contacts("right")
    info = {c.name: c for c in system.contacts}
    rows = np.array([info[c].tangent_rows for c in right]).reshape(-1)
    kp, kd, k = 400.0, 40.0, 1.5
    # independent p̈_des: v₀ = 0 on the plan, so ṗ₀ = 0 and p̈₀ = J_t(q₀) v̇₀
    kk, w = lqr.nominal.locate(0.3)
    vdot0 = (1 - w) * lqr.vdot[kk] + w * lqr.vdot[kk + 1]
    ddp0 = (system.J_t(q_plan) @ vdot0)[rows]
    delta = k * np.array([0.25, 0.0]) * np.sqrt(q_plan[2] / 9.81)
    p0 = _corners(system, q_plan, right)[:, :2]
    p = _corners(system, q, right)[:, :2]
    des = ddp0 + kp * (p0 + delta - p).reshape(-1) - kd * (system.J_t(q) @ v)[rows]
    ctrl = QPController(system, lqr, step_weight=1e4, step_gain=k, swing_gains=(kp, kd))
    r, d = ctrl.step_rows(0.3, q, v, system.phi(q), system.J_t(q))
    assert sorted(r) == sorted(rows)
    order = np.argsort(r)
    np.testing.assert_allclose(d[order], des[np.argsort(rows)], rtol=1e-9, atol=1e-9)
    # the QP follows it: a large weight brings the corners' horizontal acceleration
    # (four corners of one rigid foot, eight rows: least squares) far closer to p̈_des
    held, ctx = _achieved(system, ctrl, q, v, rows)
    free, ctx_free = _achieved(system, QPController(system, lqr), q, v, rows)
    assert ctx["n_step"] == 4 and ctx_free["n_step"] == 0
    assert np.linalg.norm(held - des) < 0.2 * np.linalg.norm(free - des)
    # the offset moves the foot along the velocity error: forward with a forward gain
    fwd, _ = _achieved(system, ctrl, q, v, rows)
    none, _ = _achieved(system, QPController(system, lqr, step_weight=1e4, step_gain=0.0,
                                             swing_gains=(kp, kd)), q, v, rows)
    assert np.mean(fwd[0::2] - none[0::2]) == pytest.approx(kp * delta[0], rel=0.2)


def test_step_term_checks_its_options_and_model(plan):
    system, q_plan, lqr = plan
    with pytest.raises(ValueError, match="step_weight"):
        QPController(system, lqr, step_weight=-1.0)
    with pytest.raises(ValueError, match="step_gain"):
        QPController(system, lqr, step_weight=1.0, step_gain=np.nan)
    planar = build_model("five-link-biped", jit=True)
    t = np.linspace(0.0, 1.0, 3)
    q = np.array(planar.nominal_q)
    nom = Nominal.build(t, np.tile(q, (3, 1)), np.zeros((3, planar.nv)),
                        np.zeros((3, planar.nu)), ["left_foot"] * 3)
    lqr2 = design_lqr(planar, nom, state_weight(planar, 100.0, 1.0), 0.01)
    with pytest.raises(ValueError, match="3D floating base"):
        QPController(planar, lqr2, step_weight=1.0)
    # off by default: no rows, the same input as before
    qq, v = _state(system, q_plan)
    assert QPController(system, lqr).build(0.3, qq, v)[1]["n_step"] == 0
