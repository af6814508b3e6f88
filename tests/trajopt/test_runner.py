"""The FastRunner-class runner of 4.2.4: model structure, geometry against hand-written
planar kinematics, energy conservation, Jacobians by finite differences."""
from __future__ import annotations

import json

import numpy as np
import pytest

from contactopt.cli import main
from contactopt.trajopt import ContactImplicitResult
from contactopt.trajopt.costs import symmetry_map
from contactopt.studies.runner_gait import SWAP

from contactopt.model.validation import passive_energy_drift, without_dampers
from contactopt.robots import build_model
from contactopt.robots.runner import (MOTORS, TOES, RunnerParams, SolidGround,
                                      motor_columns, runner)

# about 305 s in CI (measured, twelfth session): run first (tests/conftest.py)
pytestmark = pytest.mark.long(305)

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


def _run(out, quick=True):
    code = main(["run", "runner", "--out", str(out)] + (["--quick"] if quick else []))
    return code, json.loads((out / "metrics.json").read_text())


def _independent_checks(out, m):
    """From the saved trajectories alone: speed, symmetry, clutch, cost of transport,
    modes, and the variants' terrain and end states."""
    best = ContactImplicitResult.load(out / "runner_min_cot", system=SYSTEM)
    speed = (best.q[-1, 0] - best.q[0, 0]) / np.sum(best.h)
    assert speed >= 9.0 - 1e-6 and speed == pytest.approx(m["speed_mps"], rel=1e-9)
    S = symmetry_map(SYSTEM, SWAP)
    gap = np.r_[best.q[-1] - S @ best.q[0], best.v[-1] - S @ best.v[0]][1:]
    assert np.max(np.abs(gap)) < 1e-6
    # (4.22) by hand: hip power only, over m g d
    hips = [SYSTEM.v_names.index(j) for j in MOTORS]
    cols = motor_columns(SYSTEM)
    work = sum(best.h[k] * np.sum(np.abs(best.u[k, cols] * best.v[k + 1, hips]))
               for k in range(best.N))
    mass = sum(b.mass for b in SYSTEM.tree.bodies)
    cot = work / (mass * 9.81 * (best.q[-1, 0] - best.q[0, 0]))
    assert cot == pytest.approx(m["cost_of_transport"], rel=1e-9)
    assert cot < m["initial_cost_of_transport"]
    # modes over the cycle: the half gait's rows and the same with "left"/"right" swapped
    names = [c.name for c in SYSTEM.contacts]
    swap = [names.index(n.replace("left", "@").replace("right", "left").replace("@", "right"))
            for n in names]
    active = best.lambda_n > 1e-6
    modes = {tuple(row) for row in active} | {tuple(row[swap]) for row in active}
    assert len(modes) == m["distinct_modes_visited"] >= 2
    assert len({tuple(row) for row in active}) == m["half_gait_distinct_modes"]
    report = best.check()
    assert report.passed and report.resim_max_state_error < 1e-4
    # the knee channels carry exactly the clutched spring: u = −c K (q − q₀), c ∈ {0, 1}
    for side in ("left", "right"):
        c = best.program.values[f"clutch_{side}_knee"].ravel()
        assert np.all(np.minimum(np.abs(c), np.abs(c - 1)) < 1e-6)
        knee = best.q[1:, SYSTEM.q_names.index(f"{side}_knee")] - P.clutch_neutral
        u = best.u[:, SYSTEM.actuator_names.index(f"{side}_knee")]
        np.testing.assert_allclose(u, -c * P.clutch_stiffness * knee, atol=1e-6)
        assert np.all(np.abs(np.diff(c) * knee[1:]) < 1e-6)
    # ... and across the cycle boundary: the next half starts with the legs swapped
    for side, other in (("left", "right"), ("right", "left")):
        c_end = best.program.values[f"clutch_{side}_knee"].ravel()[-1]
        c_next = best.program.values[f"clutch_{other}_knee"].ravel()[0]
        knee_next = best.q[1, SYSTEM.q_names.index(f"{other}_knee")] - P.clutch_neutral
        assert abs((c_next - c_end) * knee_next) < 1e-6
    stride = 2 * (best.q[-1, 0] - best.q[0, 0])
    for kind, (dx, dz) in (("up", (0.0, 0.2)), ("down", (0.0, -0.2)), ("gap", (0.4, 0.0))):
        if m[f"{kind}_success"]:
            _variant_checks(out, m, best, kind, stride, dx, dz)


def _variant_checks(out, m, best, kind, stride, dx, dz):
    """A variant from its saved answer: residuals and re-simulation on its own ground,
    tips never inside the ground (hand kinematics), the second stance on the new ground
    (up: loaded tips 0.2 m high; down: −0.2 m; gap: beyond the gap and none over it), on
    the gait at the start, and at the end as the metrics say: when it rejoins the gait,
    its final state is the gait's last half-gait state under the symmetry map (4.23)
    (the next stride's start, computed from the gait's other end), z moved with the
    ground."""
    from contactopt.studies.runner_rejoin import REJOIN_TOL
    from contactopt.studies.runner_variants import variant_terrain

    ground, _ = variant_terrain(kind, SYSTEM, best)
    res = ContactImplicitResult.load(out / f"runner_{kind}", system=runner(terrain=ground))
    report = res.check()
    assert report.passed and report.resim_max_state_error < 1e-4
    assert report.complementarity_residual <= 1e-6 and report.dynamics_residual <= 1e-6
    phi = _ground_phi(ground)
    tips = np.array([_tips_by_hand(q) for q in res.q[1:]])          # N × 6 × (x, z)
    assert min(phi(x, z)[0][0] for x, z in tips.reshape(-1, 2)) >= -1e-6
    loaded = tips[res.lambda_n[:, :6] > 1e-6]
    (_, near, _), (far, _, height) = ground.blocks
    if kind == "gap":
        assert not np.any((loaded[:, 0] > near) & (loaded[:, 0] < far))
        assert np.any(loaded[:, 0] >= far) and far - near == pytest.approx(0.3)
    else:
        assert np.any(np.abs(loaded[:, 1] - dz) < 1e-6) and height == pytest.approx(dz)
    np.testing.assert_allclose(np.r_[res.q[0], res.v[0]], np.r_[best.q[0], best.v[0]],
                               atol=1e-9)
    end = np.r_[res.q[-1, 1:] - best.q[0, 1:] - np.r_[dz, np.zeros(11)], res.v[-1] - best.v[0]]
    assert np.max(np.abs(end)) == pytest.approx(m[f"{kind}_end_state_gap"], abs=1e-12)
    assert np.max(np.abs(end[11:])) == pytest.approx(m[f"{kind}_end_rate_gap"], abs=1e-12)
    assert m[f"{kind}_rejoins_gait"] == (np.max(np.abs(end)) <= REJOIN_TOL)
    if m[f"{kind}_rejoins_gait"]:
        S = symmetry_map(SYSTEM, SWAP)
        nxt = np.r_[(S @ best.q[-1])[1:] + np.r_[dz, np.zeros(11)], S @ best.v[-1]]
        assert np.max(np.abs(np.r_[res.q[-1, 1:], res.v[-1]] - nxt)) < 2e-6
    strides = res.N // (2 * best.N)
    assert res.N == 2 * best.N * strides and strides == m[f"{kind}_strides"]
    assert res.q[-1, 0] >= best.q[0, 0] + strides * stride + dx - 1e-6
    assert (res.q[-1, 0] - res.q[0, 0]) / np.sum(res.h) >= 9.0 - 1e-6


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The quick study, run once (the default suite's longest module; measured alone
    before the rejoin cap: 277 s of CPU, of which 126 s building the 22 IPOPT solvers'
    derivatives): 3 gait solves, 4 continuation solves per variant, and each variant's
    rejoin of two strides."""
    out = tmp_path_factory.mktemp("runner")
    code, m = _run(out)
    return out, code, m


GAIT_CHECKS = ("initial gait", "optimized gait", "cost of transport")


def test_runner_quick_gait(quick_run):
    """The quick study's two periodic gaits pass every check, (4.26) across the cycle
    boundary included, and the saved answer passes the independent checks below."""
    out, code, m = quick_run
    gait = {k: v for k, v in m["checks"].items() if k.startswith(GAIT_CHECKS)}
    assert len(gait) >= 10 and all(gait.values()), gait
    assert m["speed_mps"] >= 9.0 - 1e-6
    assert m["iterations"] > 0 and m["solve_time_s"] > 0
    for name in ("runner_frames.png", "runner_modes.png", "runner_gait.gif"):
        assert (out / name).exists()
    _independent_checks(out, m)


def test_runner_quick_variants(quick_run):
    """All three variants reach the full change (0.2 m up, 0.2 m down, a 0.3 m gap under
    the nominal foothold), strictly feasible, starting on the gait, and rejoin it: two
    strides whose whole final state (but x) is the gait's within 1e-6 (the thesis's
    strides start and end on the nominal gait); the saved answers pass the checks of
    :func:`_variant_checks` (in ``test_runner_quick_gait``)."""
    out, code, m = quick_run
    for kind in ("up", "down", "gap"):
        assert m[f"{kind}_success"] and m[f"{kind}_fraction_reached"] == 1.0, m["checks"]
        assert m[f"{kind}_speed_mps"] >= 9.0 - 1e-6
    assert m["complementarity_residual"] <= 1e-6 and m["dynamics_residual"] <= 1e-6
    assert m["resim_max_state_error"] < 1e-4
    # ... and end on the gait's whole state, from a free end off by rad/s
    for kind in ("up", "down", "gap"):
        assert m[f"{kind}_end"] == "gait state" and m[f"{kind}_rejoins_gait"], m["checks"]
        assert m[f"{kind}_strides"] == 2 and m[f"{kind}_end_state_gap"] <= 1e-6
        assert m[f"{kind}_free_end_state_gap"] > 0.1
        rejoin = [v for k, v in m["checks"].items()
                  if k.startswith(f"variant {kind}: ends on the gait's whole state")]
        assert rejoin == [True]


def _ground_phi(ground):
    import casadi as ca

    p = ca.SX.sym("p", 3)
    phi, n, t = ground.distance(p, True)
    f = ca.Function("g", [p], [phi, n, t])
    return lambda x, z: [np.asarray(v, float).ravel() for v in f([x, 0.0, z])]


def test_solid_ground_distance_is_the_euclidean_one_and_continuous_at_the_riser():
    """Step up 0.2 m at x = 1 and a gap (1.5, 1.8): φ against hand distances; the
    PiecewiseFlat height-above-segment would jump by 0.2 at the riser."""
    g = _ground_phi(SolidGround(((-10.0, 1.0, 0.0), (1.0, 1.5, 0.2), (1.8, 10.0, 0.2))))
    cases = {(0.5, 0.3): 0.3, (0.9, 0.1): 0.1, (0.95, 0.1): 0.05,       # riser nearer
             (0.9, 0.3): np.hypot(0.1, 0.1), (1.2, 0.25): 0.05,         # corner, top
             (1.2, 0.1): -0.1, (1.65, 0.0): 0.15, (1.65, 0.5): np.hypot(0.15, 0.3)}
    for (x, z), d in cases.items():
        assert g(x, z)[0][0] == pytest.approx(d, abs=1e-12), (x, z)
    for z in (0.05, 0.15):            # across the riser from the low side into the block
        left, right = g(1.0 - 1e-9, z)[0][0], g(1.0 + 1e-9, z)[0][0]
        assert abs(left - right) < 1e-8 and abs(left) < 1e-8
    # the normal is ∇φ (finite differences), unit, and the tangent is perpendicular
    for x, z in ((0.5, 0.3), (0.95, 0.1), (0.9, 0.3), (1.6, 0.5)):
        phi, n, t = g(x, z)
        fd = [(g(x + 1e-7, z)[0][0] - g(x - 1e-7, z)[0][0]) / 2e-7, 0.0,
              (g(x, z + 1e-7)[0][0] - g(x, z - 1e-7)[0][0]) / 2e-7]
        np.testing.assert_allclose(n, fd, atol=1e-6)
        assert np.linalg.norm(n) == pytest.approx(1.0) and abs(n @ t) < 1e-12


def test_solid_ground_refuses_overlapping_blocks():
    from contactopt.errors import ModelError

    with pytest.raises(ModelError, match="overlaps"):
        SolidGround(((0.0, 2.0, 0.0), (1.0, 3.0, 0.2)))


def test_cost_of_transport_refuses_an_actuator_column_the_model_lacks():
    from contactopt.errors import ModelError
    from contactopt.trajopt.costs import cost_of_transport

    with pytest.raises(ModelError, match=r"actuator columns \[7\]"):
        cost_of_transport(SYSTEM, None, "torso_x", [7])


def test_gait_problem_pins_x0_and_caps_the_speed_of_the_cost_of_transport():
    """x_0 = 0 removes the gait's shift invariance; the cap bounds the travel d that the
    cost of transport divides by (uncapped, IPOPT diverged to 1.5e5 m/s)."""
    import casadi as ca

    from contactopt.studies.runner_gait import gait_problem

    prob, _ = gait_problem(SYSTEM, 4, 9.0, (0.1, 0.2), max_speed=9.9)
    q = prob.program.block("q")
    assert q.lower[0, 0] == q.upper[0, 0] == 0.0
    assert q.lower[1, 0] == -np.inf and q.upper[1, 0] == np.inf    # later knots free
    cap = prob.program.groups["speed_cap"]
    x = prob.program.decision_vector()[0]
    f = ca.Function("cap", [x], [cap.expr])
    # travel 2 m over Σh = 0.2 s: 10 m/s breaks the 9.9 m/s cap, 1.9 m keeps it
    vals = {n: np.zeros((b.copies, b.size)) for n, b in prob.program.blocks.items()}
    vals["h"][:] = 0.05
    for travel, ok in ((2.0, False), (1.9, True)):
        vals["q"][-1, 0] = travel
        flat = np.concatenate([vals[n].ravel() for n in prob.program.blocks])
        assert bool(float(f(flat)) <= cap.upper[0]) is ok
    assert gait_problem(SYSTEM, 4, 9.0, (0.1, 0.2))[0].program.groups.get("speed_cap") is None


def test_rolling_force_guess_moves_the_weight_from_back_to_front_toe():
    from contactopt.errors import ModelError
    from contactopt.studies.runner_gait import gait_problem, guess_from_poses, kinematic_half_step

    prob, _ = gait_problem(SYSTEM, 10, 9.0, (0.18, 0.26))
    q_nom = kinematic_half_step(SYSTEM, 10, 2.0)
    guesses = {}
    for forces in ("even", "rolling"):
        guess_from_poses(SYSTEM, prob, q_nom, 0.22, 0.45, forces)
        guesses[forces] = prob.program.block("lambda_n").guess.copy()
    even, roll = guesses["even"], guesses["rolling"]
    np.testing.assert_allclose(even.sum(axis=1), roll.sum(axis=1))   # same weight
    stance = np.flatnonzero(roll.sum(axis=1) > 0)
    assert stance.tolist() == [0, 1, 2, 3]                  # steps 1–4 of 10 (0.45 N)
    toe = [int(np.flatnonzero(roll[k])[0]) for k in stance]
    assert toe == [2, 2, 1, 0]        # back, back, middle, front: one toe at a time
    assert np.all(roll[:, 3:] == 0) and np.all(even[stance, :3] > 0)
    with pytest.raises(ModelError, match="forces must be one of"):
        guess_from_poses(SYSTEM, prob, q_nom, 0.22, 0.45, "heel")


def test_pairing_within_segments_leaves_each_segments_last_pair_free():
    """(4.20) per segment (``pair_segment``): a stride of two 10-step halves gets the
    half gait's 3 pair rows twice (h_1+h_2 = h_3+h_4, …, h_5+h_6 = h_7+h_8 in each),
    not the 8 rows of one 20-step horizon that would tie step 9–10 to 11–12."""
    import casadi as ca

    from contactopt.errors import ModelError
    from contactopt.trajopt import ContactImplicitProblem

    whole = ContactImplicitProblem(SYSTEM, 20, duration=(0.3, 0.6), time_steps="per_step")
    halves = ContactImplicitProblem(SYSTEM, 20, duration=(0.3, 0.6), time_steps="per_step",
                                    pair_segment=10)
    assert whole.program.groups["time_steps:pairwise"].expr.numel() == 8
    g = halves.program.groups["time_steps:pairwise"]
    assert g.expr.numel() == 6
    # a half gait's steps repeated: every segment row holds, its free last pair differs
    half = np.r_[[0.02, 0.03] * 4, 0.01, 0.015]
    h = ca.vertcat(*[halves.program.var("h", k) for k in range(1, 21)])
    rows = ca.Function("pairs", [h], [g.expr])(np.r_[half, half]).full().ravel()
    np.testing.assert_allclose(rows, 0.0, atol=1e-15)
    wrows = ca.Function("pairs", [ca.vertcat(*[whole.program.var("h", k)
                                                for k in range(1, 21)])],
                        [whole.program.groups["time_steps:pairwise"].expr])
    assert np.max(np.abs(wrows(np.r_[half, half]).full())) == pytest.approx(0.025)
    with pytest.raises(ModelError, match="pair_segment"):
        ContactImplicitProblem(SYSTEM, 20, time_steps="per_step", pair_segment=0)


def test_flat_stride_guess_from_the_gait_is_exactly_feasible(quick_run):
    """The variants' guess (the gait and its mirror image, clutch slacks set) on flat
    ground satisfies every group of the stride program: pairing per half and the
    (4.26) slacks s_l = |l|, s_c = |Δc| (left at 0 they violated s_l ≥ |l| by 1.6)."""
    from contactopt.studies.runner_variants import build_variant
    from contactopt.trajopt import Relaxation
    from contactopt.trajopt.solve import assemble, group_residuals

    out, _, _ = quick_run
    gait = ContactImplicitResult.load(out / "runner_min_cot", system=SYSTEM)
    prob, _, _ = build_variant("down", 10, 9.0, (0.18, 0.26), gait, fraction=0.0)
    nlp = assemble(prob.program, Relaxation())
    res = group_residuals(nlp, nlp.x0[:nlp.n_program])
    assert max(res.values()) <= 1e-9, {k: v for k, v in res.items() if v > 1e-9}


def test_two_stride_guess_appending_the_gait_is_exactly_feasible(quick_run):
    """``append_gait_stride``: a flat stride that ends on the gait (the gait and its
    mirror image) followed by the gait's stride satisfies every group of the two-stride
    program whose whole final state is the gait's (the rejoin of ``rejoin_gait``),
    clutch states and (4.26) slacks included, with the duration factor; the end penalty
    (``end_weight``) is 0 there and w·‖Δ‖² off it; a factor below 1 is refused."""
    import dataclasses

    import casadi as ca

    from contactopt.errors import ModelError
    from contactopt.studies.runner_rejoin import append_gait_stride
    from contactopt.studies.runner_variants import build_variant, gait_strides
    from contactopt.trajopt import Relaxation
    from contactopt.trajopt.solve import assemble, group_residuals

    out, _, _ = quick_run
    gait = ContactImplicitResult.load(out / "runner_min_cot", system=SYSTEM)
    blocks = gait_strides(gait, 1)
    h = blocks.pop("h").ravel()
    c = {side: gait.program.values[f"clutch_{side}_knee"].ravel() for side in ("left", "right")}
    values = {**gait.program.values, "clutch_left_knee": np.r_[c["left"], c["right"]][:, None],
              "clutch_right_knee": np.r_[c["right"], c["left"]][:, None]}
    one = dataclasses.replace(gait, t=np.r_[0.0, np.cumsum(h)], h=h, **blocks,
                              program=dataclasses.replace(gait.program, values=values))
    two = append_gait_stride(gait, one)
    assert two.N == 40
    tail = gait_strides(gait, 1, np.r_[one.q[-1, 0] - gait.q[0, 0], np.zeros(12)])
    np.testing.assert_allclose(two.q[20:], tail["q"], atol=1e-12)   # knot 20 shared
    np.testing.assert_allclose(two.v[20:], tail["v"], atol=1e-12)
    prob, _, _ = build_variant("down", 10, 9.0, (0.18, 0.26), gait, fraction=0.0, start=two,
                               strides=2, end="gait", duration_factor=1.2, end_weight=3.0)
    nlp = assemble(prob.program, Relaxation())
    res = group_residuals(nlp, nlp.x0[:nlp.n_program])
    assert max(res.values()) <= 1e-9, {k: v for k, v in res.items() if v > 1e-9}
    # the end penalty: 0 on the gait's end state, 3 (0.1² + 0.2²) with a rate and a pose off
    blocks = prob.program.blocks
    vals = {n: np.array(b.guess, float) for n, b in blocks.items()}
    x = prob.program.decision_vector()[0]
    cost = ca.Function("end", [x], [prob.program.costs["end_state"][1]])
    flat = lambda: np.concatenate([vals[n].ravel() for n in blocks])  # noqa: E731
    assert abs(float(cost(flat()))) < 1e-18
    vals["v"][-1, 4] += 0.1
    vals["q"][-1, 5] -= 0.2
    assert float(cost(flat())) == pytest.approx(3.0 * 0.05, rel=1e-9)
    with pytest.raises(ModelError, match="duration_factor"):
        build_variant("down", 10, 9.0, (0.18, 0.26), gait, duration_factor=0.9)


def test_gap_phases_and_end_subsets_pose_the_rows_they_name(quick_run):
    """The gap's two phases (``continue_gap``): the stretch on unbroken ground (two
    blocks touching at the gap's near edge), then the gap at the full stretch; and the
    final-state subsets of ``build_variant(end_rows=)``: q_N (but x) always, v_N all
    (``state``), none (``pose``) or the torso's and hips' (``actuated``)."""
    from contactopt.errors import ModelError
    from contactopt.studies.runner_variants import (GAP_STRETCH, GAP_WIDTH, build_variant,
                                                    variant_terrain)

    out, _, m = quick_run
    gait = ContactImplicitResult.load(out / "runner_min_cot", system=SYSTEM)
    (a0, near, _), (far, a1, _) = variant_terrain("gap", SYSTEM, gait, 0.5,
                                                  gap_width=0.0)[0].blocks
    assert far == near and variant_terrain("gap", SYSTEM, gait, 0.5, gap_width=0.0)[1] \
        == (0.5 * GAP_STRETCH, 0.0)
    ground, shift = variant_terrain("gap", SYSTEM, gait, 0.5, gap_stretch=1.0)
    assert ground.blocks[1][0] - ground.blocks[0][1] == pytest.approx(0.5 * GAP_WIDTH)
    assert shift == (GAP_STRETCH, 0.0)
    assert [e.split(":")[0] for e in m["gap_continuation"]][:4] == \
        ["stretch 0.25", "stretch 0.5", "stretch 0.75", "stretch 1"]
    fixed = {}
    for rows in ("state", "pose", "actuated"):
        prob, _, _ = build_variant("up", 10, 9.0, (0.18, 0.26), gait, end="gait",
                                   end_rows=rows)
        q, v = prob.program.block("q"), prob.program.block("v")
        kq, kv = q.row(prob.N), v.row(prob.N)
        q_end = gait.q[0] + np.r_[0.0, 0.2, np.zeros(SYSTEM.nq - 2)]
        np.testing.assert_allclose(q.lower[kq, 1:], q_end[1:])
        np.testing.assert_allclose(q.upper[kq, 1:], q_end[1:])
        assert q.lower[kq, 0] == -np.inf and q.upper[kq, 0] == np.inf
        pinned = np.flatnonzero(v.lower[kv] == v.upper[kv])
        np.testing.assert_allclose(v.lower[kv, pinned], gait.v[0, pinned])
        fixed[rows] = [SYSTEM.v_names[i] for i in pinned]
    assert fixed["state"] == SYSTEM.v_names and fixed["pose"] == []
    assert fixed["actuated"] == ["torso_x", "torso_z", "torso_pitch", "left_hip",
                                 "right_hip"]
    with pytest.raises(ModelError, match="end_rows must be one of"):
        build_variant("up", 10, 9.0, (0.18, 0.26), gait, end="gait", end_rows="toes")
