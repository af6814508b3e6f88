"""The QP's swing-placement term (QPOptions.step_weight, step_gain): the swing corners'
horizontal accelerations pulled to p̈_des = p̈₀ + k_p (p₀ + Δ − p) + k_d (ṗ₀ − ṗ) with the
capture-point offset Δ = k (v_b − v_b₀)_xy √(z_b₀ / g), recomputed here from the model's
body poses and the LQR's nominal accelerations, never from the controller's profile."""
from dataclasses import replace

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


def test_capture_offset_backward_lateral_gains_and_clip(plan):
    """Δ with separate gains on the backward and the lateral component and a clip on |Δ|,
    against the formula written out per case (walking direction u = v_b₀/|v_b₀|)."""
    system, q_plan, lqr = plan
    z0, g = 0.9, 9.81
    c = np.sqrt(z0 / g)
    ctrl = QPController(system, lqr, step_weight=1.0, step_gain=1.5, step_gain_back=0.5)
    # walking along +x: the backward x component takes 0.5, the lateral one 1.5
    np.testing.assert_allclose(ctrl.capture_offset([-0.2, 0.1], [1.0, 0.0], z0),
                               c * np.array([0.5 * -0.2, 1.5 * 0.1]), rtol=1e-12)
    # a forward error is unchanged
    np.testing.assert_allclose(ctrl.capture_offset([0.2, 0.1], [1.0, 0.0], z0),
                               c * 1.5 * np.array([0.2, 0.1]), rtol=1e-12)
    # walking along (0.6, 0.8): e = −0.3 u + 0.2 u⊥
    u, perp = np.array([0.6, 0.8]), np.array([-0.8, 0.6])
    np.testing.assert_allclose(ctrl.capture_offset(-0.3 * u + 0.2 * perp, 2 * u, z0),
                               c * (0.5 * -0.3 * u + 1.5 * 0.2 * perp), rtol=1e-12,
                               atol=1e-15)
    # standing still (no walking direction): step_gain everywhere
    np.testing.assert_allclose(ctrl.capture_offset([-0.2, 0.1], [0.0, 0.0], z0),
                               c * 1.5 * np.array([-0.2, 0.1]), rtol=1e-12)
    # a lateral gain of 1 across the walking direction, the backward gain along it
    lat = QPController(system, lqr, step_weight=1.0, step_gain=1.5, step_gain_back=0.5,
                       step_gain_lateral=1.0)
    np.testing.assert_allclose(lat.capture_offset(-0.3 * u + 0.2 * perp, 2 * u, z0),
                               c * (0.5 * -0.3 * u + 1.0 * 0.2 * perp), rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(lat.capture_offset(0.3 * u + 0.2 * perp, 2 * u, z0),
                               c * (1.5 * 0.3 * u + 1.0 * 0.2 * perp), rtol=1e-12,
                               atol=1e-15)
    clip = QPController(system, lqr, step_weight=1.0, step_gain=1.5, step_clip=0.01)
    d = clip.capture_offset([0.3, -0.4], [1.0, 0.0], z0)      # |Δ| = 1.5·0.5·c ≈ 0.227
    np.testing.assert_allclose(d, 0.01 * np.array([0.6, -0.8]), rtol=1e-12)
    np.testing.assert_allclose(clip.capture_offset([1e-3, 0.0], [1.0, 0.0], z0),
                               [1.5e-3 * c, 0.0], rtol=1e-12)   # under the clip: as is
    with pytest.raises(ValueError, match="step_clip"):
        QPController(system, lqr, step_weight=1.0, step_clip=0.0)
    with pytest.raises(ValueError, match="step_gain_back"):
        QPController(system, lqr, step_weight=1.0, step_gain_back=np.inf)
    with pytest.raises(ValueError, match="step_gain_lateral"):
        QPController(system, lqr, step_weight=1.0, step_gain_lateral=np.nan)


def test_step_rows_use_the_clipped_offset(plan):
    """The clip moves p̈_des by k_p (Δ_clipped − Δ) on every selected row (p̈_des is
    linear in Δ), Δ recomputed here from the pelvis velocity (v₀ = 0 on the plan)."""
    system, q_plan, lqr = plan
    q, v = _state(system, q_plan)
    kp, kd, k = 400.0, 40.0, 1.5
    free = QPController(system, lqr, step_weight=1.0, step_gain=k, swing_gains=(kp, kd))
    clip = QPController(system, lqr, step_weight=1.0, step_gain=k, swing_gains=(kp, kd),
                        step_clip=0.02)
    r1, d1 = free.step_rows(0.3, q, v, system.phi(q), system.J_t(q))
    r2, d2 = clip.step_rows(0.3, q, v, system.phi(q), system.J_t(q))
    assert list(r1) == list(r2) and len(r1) == 8
    delta = k * np.array([0.25, 0.0]) * np.sqrt(q_plan[2] / 9.81)   # ≈ 0.121 m > 0.02
    shift = kp * (0.02 * delta / np.linalg.norm(delta) - delta)
    np.testing.assert_allclose(d2 - d1, np.tile(shift, 4), rtol=1e-9, atol=1e-9)


def test_step_ramp_scales_the_offset_by_the_time_to_touchdown(plan):
    """``step_ramp`` τ: Δ scaled by clip(1 − (t_td − t)/τ, 0, 1) with t_td the planned
    touchdown of the swinging corners (0.8 s here: the right corners join the active set
    there), so p̈_des moves by k_p (ramp − 1) Δ on every row; hand-computed ramps."""
    system, q_plan, q_lqr = plan
    n = 11
    left, right = corner_contacts("left"), corner_contacts("right")
    nom = Nominal.build(np.linspace(0.0, 1.0, n), np.tile(q_plan, (n, 1)),
                        np.zeros((n, system.nv)), np.zeros((n, system.nu)),
                        [left] * 8 + [left + right] * 3)
    assert nom.n_samples == n + 1 and nom.t[8] == nom.t[9] == 0.8
    # the term reads only the nominal and its accelerations: the constant plan's LQR
    # with its samples repeated at the inserted knot (a design of this plan is not needed)
    lqr = replace(q_lqr, nominal=nom, **{f: np.insert(getattr(q_lqr, f), 8,
                                                      getattr(q_lqr, f)[8], axis=0)
                                         for f in ("S", "K", "vdot")})
    q, v = _state(system, q_plan)
    kp, kd, k, tau = 400.0, 40.0, 1.5, 0.4
    delta = k * np.array([0.25, 0.0]) * np.sqrt(q_plan[2] / 9.81)
    full = QPController(system, lqr, step_weight=1.0, step_gain=k, swing_gains=(kp, kd))
    ramped = QPController(system, lqr, step_weight=1.0, step_gain=k, swing_gains=(kp, kd),
                          step_ramp=tau)
    for t, ramp in ((0.3, 0.0), (0.5, 0.25), (0.7, 0.75)):
        r1, d1 = full.step_rows(t, q, v, system.phi(q), system.J_t(q))
        r2, d2 = ramped.step_rows(t, q, v, system.phi(q), system.J_t(q))
        assert list(r1) == list(r2) and len(r1) == 8
        np.testing.assert_allclose(d2 - d1, np.tile(kp * (ramp - 1) * delta, 4),
                                   rtol=1e-9, atol=1e-9)
    # no touchdown ahead (the constant plan of the fixture): the full offset
    r1, d1 = QPController(system, q_lqr, step_weight=1.0, step_gain=k,
                          swing_gains=(kp, kd)).step_rows(0.3, q, v, system.phi(q),
                                                          system.J_t(q))
    r2, d2 = QPController(system, q_lqr, step_weight=1.0, step_gain=k, swing_gains=(kp, kd),
                          step_ramp=tau).step_rows(0.3, q, v, system.phi(q), system.J_t(q))
    np.testing.assert_allclose(d2, d1, rtol=1e-12)
    with pytest.raises(ValueError, match="step_ramp"):
        QPController(system, lqr, step_weight=1.0, step_ramp=-0.1)
