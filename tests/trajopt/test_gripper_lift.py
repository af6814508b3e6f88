"""The gripper of 4.2.2: its model against hand geometry and finite differences, and the
``gripper-lift`` study (quick variant in the default run, full under ``-m slow``)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from contactopt.cli import main
from contactopt.robots import build_model
from contactopt.robots.gripper import GripperParams, grasp_configuration
from contactopt.trajopt import ContactImplicitResult
from contactopt.trajopt.tasks import force_closure_margin

P = GripperParams()
SYSTEM = build_model("gripper-ball")
NAMES = [c.name for c in SYSTEM.contacts]
EPS = 1e-6


def test_model_has_five_actuators_and_the_seven_contacts_of_figure_4_3():
    assert SYSTEM.nq == SYSTEM.nv == 8 and SYSTEM.nu == 5
    assert NAMES == ["left_ball", "center_ball", "right_ball", "ball_ground", "left_ground",
                     "center_ground", "right_ground"]
    assert list(SYSTEM.actuator_names) == ["gripper_x", "gripper_z", "left_hinge",
                                           "center_hinge", "right_hinge"]


def _tips_by_hand(q):
    """Fingertip centres from the joint angles: hinges at gx ± w/2 on the palm at gz; the
    right finger (axis +y) points along (−sin θ, −cos θ), the left (axis −y) along
    (sin θ, −cos θ), the centre one like the right."""
    gx, gz, tl, tc, tr = q[:5]
    half, L, Lc = P.palm_width / 2, P.finger_length, P.center_length
    return {"left": np.array([gx - half + L * np.sin(tl), gz - L * np.cos(tl)]),
            "center": np.array([gx - Lc * np.sin(tc), gz - Lc * np.cos(tc)]),
            "right": np.array([gx + half - L * np.sin(tr), gz - L * np.cos(tr)])}


@pytest.mark.parametrize("q", [
    np.array([0.02, 0.2, 0.3, -0.2, 0.5, 0.05, 0.08, 0.7]),
    np.array([-0.1, 0.12, -0.4, 0.4, 0.1, -0.03, 0.05, -2.0]),
])
def test_contact_distances_match_hand_geometry(q):
    phi = dict(zip(NAMES, SYSTEM.phi(q)))
    ball = q[5:7]
    for name, tip in _tips_by_hand(q).items():
        expect = np.linalg.norm(tip - ball) - P.ball_radius - P.tip_radius
        assert phi[f"{name}_ball"] == pytest.approx(expect, abs=1e-9)
        assert phi[f"{name}_ground"] == pytest.approx(tip[1] - P.tip_radius, abs=1e-12)
    assert phi["ball_ground"] == pytest.approx(q[6] - P.ball_radius, abs=1e-12)


def test_grasp_configuration_touches_with_all_three_fingertips():
    for lift, x in ((0.0, 0.0), (0.1, 0.03)):
        q = grasp_configuration(P, ball_x=x, lift=lift)
        phi = dict(zip(NAMES, SYSTEM.phi(q)))
        for f in ("left", "center", "right"):
            assert abs(phi[f"{f}_ball"]) < 1e-12 and phi[f"{f}_ground"] > 0.02
        assert phi["ball_ground"] == pytest.approx(lift, abs=1e-12)
        assert q[2] == pytest.approx(q[4]) and q[2] > 0      # mirror-symmetric, closed


def _states(rng, n=3):
    base = grasp_configuration(P)
    for _ in range(n):
        yield base + rng.uniform(-0.05, 0.05, 8), rng.uniform(-1, 1, 8)


def test_normal_rows_are_gradients_of_the_gaps():
    for q, v in _states(np.random.default_rng(11)):
        fd = (SYSTEM.phi(q + EPS * v) - SYSTEM.phi(q - EPS * v)) / (2 * EPS)
        np.testing.assert_allclose(SYSTEM.J_n(q) @ v, fd, atol=1e-7)


def _material_velocity(body, world_point, q, v):
    """Velocity of the point of ``body`` now at ``world_point``, by central differences
    of the body's pose along v."""
    names = [b.name for b in SYSTEM.tree.bodies]
    i = names.index(body)
    p, R = SYSTEM.body_poses(q)
    local = R[i].T @ (world_point - p[i])

    def at(qq):
        pp, RR = SYSTEM.body_poses(qq)
        return pp[i] + RR[i] @ local

    return (at(q + EPS * v) - at(q - EPS * v)) / (2 * EPS)


def test_tangent_rows_are_relative_sliding_velocities():
    """J_T v is the tangential velocity of the fingertip's surface point relative to the
    ball's material point under it (finger–ball), or of the surface point on the ground."""
    poses = {b.name: k for k, b in enumerate(SYSTEM.tree.bodies)}
    for q, v in _states(np.random.default_rng(12)):
        Jt = SYSTEM.J_t(q) @ v
        p, _ = SYSTEM.body_poses(q)
        ball = p[poses["ball"]]
        for f, tip in _tips_by_hand(q).items():
            tip3 = np.array([tip[0], 0.0, tip[1]])
            n = (tip3 - ball) / np.linalg.norm(tip3 - ball)         # outward from the ball
            t = np.array([n[2], 0.0, -n[0]])
            rel = (_material_velocity(f"{f}_finger", tip3 - P.tip_radius * n, q, v)
                   - _material_velocity("ball", ball + P.ball_radius * n, q, v))
            c = SYSTEM.contacts[NAMES.index(f"{f}_ball")]
            assert Jt[c.tangent_rows[0]] == pytest.approx(t @ rel, abs=1e-6)
            g = SYSTEM.contacts[NAMES.index(f"{f}_ground")]
            foot = tip3 - np.array([0.0, 0.0, P.tip_radius])
            assert Jt[g.tangent_rows[0]] == pytest.approx(
                _material_velocity(f"{f}_finger", foot, q, v)[0], abs=1e-6)


def _run(out, quick=True):
    code = main(["run", "gripper-lift", "--out", str(out)] + (["--quick"] if quick else []))
    return code, json.loads((out / "metrics.json").read_text())


def _independent_checks(out, m):
    """From the saved trajectory alone: the goal height, the grasp, force closure."""
    res = ContactImplicitResult.load(out / "gripper_lift", system=SYSTEM)
    K = res.N // 2
    assert res.q[-1, 6] == pytest.approx(P.ball_radius + 0.1, abs=1e-6)
    fc = force_closure_margin(SYSTEM, res.q[K], ["left_ball", "center_ball", "right_ball"],
                              ("ball_x", "ball_z", "ball_pitch"))
    assert fc.holds(0.02 - 1e-6) and fc.rank == 3
    report = res.check()
    assert report.passed and report.resim_max_state_error < 1e-4
    assert report.complementarity_residual == pytest.approx(m["complementarity_residual"],
                                                            rel=1e-6, abs=1e-12)


def test_gripper_lift_quick(tmp_path):
    code, m = _run(tmp_path)
    assert code == 0 and m["success"], m["checks"]
    assert m["ball_final_height"] == pytest.approx(m["goal_height"], abs=1e-6)
    assert m["grasp_contacts"] == 3 and m["lift_contacts"] >= 2
    assert m["complementarity_residual"] <= 1e-6 and m["dynamics_residual"] <= 1e-6
    assert m["resim_max_state_error"] < 1e-4
    assert m["iterations"] > 0 and m["solve_time_s"] > 0
    for name in ("gripper_lift_frames.png", "gripper_lift_forces.png", "gripper_lift.gif"):
        assert (tmp_path / name).exists()
    _independent_checks(tmp_path, m)


@pytest.mark.slow
def test_gripper_lift_full(tmp_path):
    code, m = _run(tmp_path, quick=False)
    assert code == 0 and m["success"], m["checks"]
    _independent_checks(tmp_path, m)
