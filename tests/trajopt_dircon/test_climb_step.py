"""The planar humanoid of 5.4.2 (cheap model checks) and the climb-step studies.

Model: contact positions and gaps against a hand computation by trigonometry, J_N and
J_T against finite differences, passive energy conservation, the crouch on its manifold.
Studies: one ``climb-step --quick`` run (the module fixture ``quick_climb``) serves
its own test and climb-step-tracked's, which plans the same climb by ``plan_climb`` and,
given the run's checkpoints and ``--resume``, only tracks it here. The quick plan solves a
hybrid DIRCON problem of 18 knots and 22 states (2082 IPOPT iterations), refines it onto
34 knots (747) and then onto the fine mesh of 51 knots (706); the fine plan meets the
5e-2 one-step bound (0.0215; docs/dircon.md). Eleventh session, `-n 0` at load 2.0–3.8:
the fixture's climb-step run 361 s, the tracked study on its checkpoints 47 s (the two
separate runs took 400 s and 429 s). Both run in the default suite (measured with the
rest of it: see docs/architecture.md, eleventh session).
"""
import json
import shutil

import numpy as np
import pytest

from contactopt.cli import main
from contactopt.model.validation import passive_energy_drift, without_dampers
from contactopt.robots import build_model
from contactopt.robots.humanoid import HumanoidParams, contact_points

# about 510 s in CI (measured, twelfth session): run first (tests/conftest.py)
pytestmark = pytest.mark.long(510)


@pytest.fixture(scope="module")
def humanoid():
    return build_model("planar-humanoid")


def _hand_geometry(p: HumanoidParams, q):
    """Contact points by planar trigonometry: a segment of length L at world angle a
    (about +y) pointing down ends at Δ = (−L sin a, −L cos a)."""
    x, z, th, sh, el, lh, lk, la, rh, rk, ra = q

    def down(L, a):
        return np.array([-L * np.sin(a), -L * np.cos(a)])

    base = np.array([x, z])
    shoulder = base + p.shoulder_height * np.array([np.sin(th), np.cos(th)])
    hand = shoulder + down(p.upper_arm_length, th + sh) + \
        down(p.forearm_length, th + sh + el)
    out = {"hand": hand}
    for side, (h, k, a) in (("left", (lh, lk, la)), ("right", (rh, rk, ra))):
        ankle = base + down(p.thigh_length, th + h) + down(p.shin_length, th + h + k)
        f = th + h + k + a
        for label, d in (("toe", p.toe), ("heel", -p.heel)):
            out[f"{side}_{label}"] = ankle + np.array(
                [d * np.cos(f) - p.ankle_height * np.sin(f),
                 -d * np.sin(f) - p.ankle_height * np.cos(f)])
    return out


def test_contacts_match_hand_computation(humanoid):
    p = humanoid.parameters
    rng = np.random.default_rng(3)
    names = [c.name for c in humanoid.contacts][:5]
    assert names == ["left_toe", "left_heel", "right_toe", "right_heel", "hand"]
    for _ in range(5):
        q = humanoid.nominal_q + rng.uniform(-0.4, 0.4, humanoid.nq)
        hand = _hand_geometry(p, q)
        model = contact_points(humanoid, q)
        phi = humanoid.phi(q)
        for i, n in enumerate(names):
            assert model[n][[0, 2]] == pytest.approx(hand[n], abs=1e-12)
            ground = p.step_height if hand[n][0] >= p.step_x else 0.0
            assert phi[i] == pytest.approx(hand[n][1] - ground, abs=1e-12)


def test_jacobians_by_finite_differences(humanoid):
    rng = np.random.default_rng(4)
    q = humanoid.nominal_q + rng.uniform(-0.2, 0.2, humanoid.nq)
    names = [c.name for c in humanoid.contacts][:5]
    eps = 1e-6
    Jn_fd, Jt_fd = np.zeros((5, humanoid.nq)), np.zeros((5, humanoid.nq))
    for i in range(humanoid.nq):
        dq = np.zeros(humanoid.nq)
        dq[i] = eps
        pp, pm = contact_points(humanoid, q + dq), contact_points(humanoid, q - dq)
        for r, n in enumerate(names):
            Jt_fd[r, i] = (pp[n][0] - pm[n][0]) / (2 * eps)
            Jn_fd[r, i] = (pp[n][2] - pm[n][2]) / (2 * eps)
    # planar base: v = q̇, so J is ∂(point)/∂q; the tangent of flat terrain is +x
    assert humanoid.J_n(q)[:5] == pytest.approx(Jn_fd, abs=1e-7)
    rows = [humanoid.contacts[r].tangent_rows[0] for r in range(5)]
    assert humanoid.J_t(q)[rows] == pytest.approx(Jt_fd, abs=1e-7)


def test_energy_conserved_and_crouch_on_the_manifold(humanoid):
    p = humanoid.parameters
    assert humanoid.nq == humanoid.nv == 11 and humanoid.nu == 8      # 22 states
    assert p.total_mass == pytest.approx(17.882 + 52 + 9 + 2 * (9.209 + 5.479 + 2.05))
    system = without_dampers(humanoid)
    v0 = np.random.default_rng(0).uniform(-1, 1, system.nv)
    drift = passive_energy_drift(system, system.nominal_q, v0, duration=1.0, h=1e-3)
    assert drift.relative_drift <= 1e-6 and drift.max_kinetic_energy > 1e-3
    q = humanoid.nominal_q
    assert np.abs(humanoid.phi(q)[:5]).max() < 1e-10     # both feet flat, hand on the step
    assert contact_points(humanoid, q)["hand"][0] > p.step_x


@pytest.fixture(scope="module")
def quick_climb(tmp_path_factory):
    """One ``climb-step --quick`` run, shared by its test and the tracked study's: (exit
    code, metrics, folder). climb-step-tracked plans the same climb by ``plan_climb``, so
    with this run's checkpoints copied into its folder ``--resume`` loads every stage
    instead of solving it again (``--dist loadfile`` keeps both tests on one worker)."""
    out = tmp_path_factory.mktemp("climb_step") / "climb"
    code = main(["run", "climb-step", "--quick", "--out", str(out)])
    return code, json.loads((out / "metrics.json").read_text()), out


def test_climb_step_quick(quick_climb):
    code, m, _ = quick_climb
    assert code == 0 and m["success"], m["checks"]
    assert m["modes"] == 5 and m["duration_s"] < 3.0
    assert m["seeds_tried"] == 0                     # the 5.5 seeds run in the full study only
    assert m["feet_on_step"] and m["feet_height_gain"] == pytest.approx(0.3, abs=1e-6)
    assert m["final_height_gain"] > 0.3
    assert m["dynamics_residual"] < 1e-6 and m["max_manifold_violation"] < 1e-6
    assert m["integration_error"] < 5e-2


def test_climb_step_tracked_quick(quick_climb, tmp_path):
    """climb-step-tracked --quick on the quick climb (its checkpoints, ``--resume``): the
    plan tracked by the constrained/jump LQR + QP controller in the time stepper (measured:
    pelvis +0.4365 m of +0.4368 m planned, max tracking error 0.038, no QP failure)."""
    _, planned, folder = quick_climb
    out = tmp_path / "climb_tracked"
    shutil.copytree(folder / "checkpoints", out / "checkpoints")
    code = main(["run", "climb-step-tracked", "--quick", "--resume", str(out)])
    m = json.loads((out / "metrics.json").read_text())
    assert m["plan_solve_wall_time_s"] == 0.0        # every stage loaded, none solved again
    assert m["plan_duration_s"] == pytest.approx(planned["duration_s"], abs=1e-12)  # same plan
    assert m["checks"]["plan_feasible"], m["checks"]
    assert m["lqr_jumps"] >= 1                       # the left touchdown's impact
    assert m["final_height_gain"] > 0.9 * m["nominal_height_gain"] > 0.27
    assert m["feet_on_step"] and m["max_tracking_error"] < 0.1
    assert m["qp_failures"] == 0 and m["qp_solve_time_median_s"] < 1e-3
    assert code == 0 and m["success"], m["checks"]   # every check of the study


def test_swing_constraint_knots():
    """Up to the published schedule the swing rules as written (coarse 3/4-knot swings, the
    published 4 and 6); a finer swing gets them at the published fractions: right lifted at
    1/3 and clear at 2/3, left lifted at 1/5 and clear from 3/5 to 4/5 of the mode."""
    from contactopt.studies.climb_step import swing_knots

    assert swing_knots(3, "right") == ([], [1]) and swing_knots(4, "right") == ([1], [2])
    assert swing_knots(4, "left") == ([1], [2]) and swing_knots(6, "left") == ([1], [3, 4])
    assert swing_knots(16, "right") == ([5], [10])
    assert swing_knots(16, "left") == ([3], [9, 10, 11, 12])


def test_flat_foot_heel_normal_only_keeps_full_rank(humanoid):
    """A flat sole's toe and heel tangent rows coincide (rank 3 of 4); "heel/normal" holds
    the heel's normal row only: 3 rows, full rank, the same rows of J_N and J_T."""
    from contactopt.trajopt.manifold import ActiveSet

    q = humanoid.nominal_q
    plain = ActiveSet(humanoid, ("left_toe", "left_heel")).jacobian_num(q)
    assert plain.shape[0] == 4 and np.linalg.matrix_rank(plain) == 3
    a = ActiveSet(humanoid, ("left_toe", "left_heel/normal"))
    assert [r.name for r in a.rows] == ["left_toe:n", "left_toe:t", "left_heel:n"]
    J = a.jacobian_num(q)
    assert np.linalg.matrix_rank(J) == 3
    toe, heel = humanoid.contacts[0], humanoid.contacts[1]
    expected = np.vstack([humanoid.J_n(q)[toe.index], humanoid.J_t(q)[toe.tangent_rows[0]],
                          humanoid.J_n(q)[heel.index]])
    assert J == pytest.approx(expected, abs=1e-12)
    assert a.inactive_unilateral() == [c.index for c in humanoid.contacts[2:]]
    with pytest.raises(Exception, match="no unilateral constraint 'left_sole'"):
        ActiveSet(humanoid, ("left_sole/normal",))


# a mesh graded at every mode change, for the sub-mode machinery (phase_modes, seed_from)
GRADED = (15, 17, (4, 6, 4), (3, 15, 3), (3, 7, 0))


def test_graded_mesh_modes_and_seed_spans():
    """A graded mesh: start / end sub-modes hold their contact mode's active set with steps
    in END_STEP; the five contact modes are counted once each; edge bounds sit once per
    contact mode; a five-mode climb seeds the graded mesh with the end sub-modes cut at
    the middle of their duration bounds and the rest of each contact mode in its main mode."""
    from types import SimpleNamespace

    from contactopt.studies import climb_step as cs

    pairs = cs.phase_modes(GRADED)
    names = [m.name for _, m in pairs]
    assert names == ["crouch", "right_swing", "right_up_start", "right_up", "right_up_end",
                     "left_swing_start", "left_swing", "left_swing_end", "stand_start", "stand"]
    plain = dict(zip(cs.PHASES, cs.modes(cs.KNOTS)))
    for c, m in pairs:
        assert m.active == plain[cs.PHASES[c]].active
        if m.name not in cs.PHASES:
            lo, hi = m.bounds()
            assert (lo, hi) == pytest.approx(((m.knots - 1) * cs.END_STEP[0],
                                              (m.knots - 1) * cs.END_STEP[1]))
    fake = SimpleNamespace(pieces=[SimpleNamespace(active=m.active) for _, m in pairs])
    assert cs.contact_modes(fake) == 5
    with pytest.raises(Exception, match="one entry per contact mode"):
        cs.phase_modes((15, 17, 5, 15))
    system = cs.planning_model()
    prob = cs.build_climb(system, GRADED)
    edges = [g for g in prob.program.groups if g.startswith("beyond_edge:")]
    assert edges == ["beyond_edge:crouch", "beyond_edge:right_swing",
                     "beyond_edge:right_up_start", "beyond_edge:left_swing_start",
                     "beyond_edge:stand_start"]
    # ELBOW_MIN ≤ q_elbow ≤ ELBOW_MAX at every hand-contact knot but the fixed first (off
    # both singular configurations of the hand chain, straight 0 and folded −π), nowhere
    # in the stand (the hand released); the crouch's elbow stays fixed inside the range
    q = prob.program.block("q")
    elbow = system.q_names.index("elbow")
    hand = sorted({k for j, m in enumerate(prob.modes) if cs.HAND in m.active
                   for k in prob.knots(j)})
    stand = [k for j, m in enumerate(prob.modes) if cs.HAND not in m.active
             for k in prob.knots(j) if k not in hand]
    assert len(hand) > 50 and len(stand) > 5
    assert np.all(q.upper[hand[1:], elbow] == cs.ELBOW_MAX)
    assert np.all(q.lower[hand[1:], elbow] == cs.ELBOW_MIN)
    assert -np.pi < cs.ELBOW_MIN < cs.ELBOW_MAX < 0
    assert np.all(np.isinf(q.upper[stand, elbow])) and np.all(np.isinf(q.lower[stand, elbow]))
    assert q.lower[0, elbow] == q.upper[0, elbow] == system.nominal_q[elbow]
    assert cs.ELBOW_MIN < system.nominal_q[elbow] < cs.ELBOW_MAX
    # seed spans: a fake five-mode climb with known durations, h read back per mode
    durations = [0.7, 0.5, 0.3, 0.6, 0.2]
    calls = {}
    real = cs.seed_from_result
    cs.seed_from_result = lambda prob, coarse, spans=None: calls.setdefault("spans", spans)
    try:
        coarse = SimpleNamespace(pieces=[SimpleNamespace(h=T / 4, knots=range(5))
                                         for T in durations])
        cs.seed_from(prob, coarse)
    finally:
        cs.seed_from_result = real
    spans = calls["spans"]
    assert [c for c, _, _ in spans] == [0, 1, 2, 2, 2, 3, 3, 3, 4, 4]
    assert spans[2] == (2, 0.0, pytest.approx(0.03 / 0.3))       # 4 knots: bounds 0.015–0.045
    assert spans[4] == (2, pytest.approx(0.9), 1.0)
    assert spans[5] == (3, 0.0, pytest.approx(0.02 / 0.6))       # 3 knots: 0.01–0.03
    assert spans[9] == (4, pytest.approx(0.1), 1.0)


def test_refinement_transcription_drops_the_liftoff_impulses():
    """The refinement stages use TRANSCRIPTION: the two lift-offs (crouch → right swing,
    right_up → left swing) and every sub-mode boundary carry no impulse (Λ fixed at 0,
    v⁺ = v⁻), the touchdowns (right_up, and the stand, which also releases the hand) keep
    theirs; the coarse stage is the plain transcription."""
    from contactopt.studies import climb_step as cs

    plan = cs.stages(quick=True)
    assert [s.name for s in plan] == ["coarse", "refined", "fine"]
    assert plan[0].transcription == {} and plan[0].step_max is None
    assert plan[1].knots == cs.REFINED_KNOTS and plan[1].transcription == cs.TRANSCRIPTION
    assert [s.name for s in cs.stages(quick=False)] == ["coarse", "refined", "fine", "full"]
    for s in cs.stages(quick=False)[2:]:
        assert s.transcription == cs.TRANSCRIPTION and s.ipopt == cs.FINE_IPOPT
    system = cs.planning_model()
    for knots, expected in ((cs.REFINED_KNOTS, [True, False, True, True, False]),
                            (GRADED, [True, False, True, True, True, True, True,
                                               False, True])):
        prob = cs.build_climb(system, knots, transcription=cs.TRANSCRIPTION)
        assert [prob.continuous(j) for j in range(len(prob.modes) - 1)] == expected
        for j, fixed in enumerate(expected):
            b = prob.program.block(f"impulse:{j}")
            assert bool(np.all(b.lower == b.upper)) == fixed
    plain = cs.build_climb(system, cs.REFINED_KNOTS)
    assert not any(plain.continuous(j) for j in range(len(plain.modes) - 1))


def test_hand_chain_singular_straight_and_folded(humanoid):
    """Why ELBOW_MIN and ELBOW_MAX: the hand's planar position as a function of (shoulder,
    elbow) has the Jacobian determinant l_u l_f sin(q_elbow) (two-link arm), zero at the
    straight (0) and folded (−π) elbow, where a held hand's chain has a fast mode."""
    from contactopt.studies import climb_step as cs

    p = humanoid.parameters
    n = list(humanoid.q_names)
    cols = [n.index("shoulder"), n.index("elbow")]
    rng = np.random.default_rng(5)
    for el in (-0.2, cs.ELBOW_MAX, -1.5, cs.ELBOW_MIN, -3.0):
        q = humanoid.nominal_q + rng.uniform(-0.3, 0.3, humanoid.nq)
        q[cols[1]] = el
        J = np.empty((2, 2))
        for i, c in enumerate(cols):
            dq = np.zeros(humanoid.nq)
            dq[c] = 1e-6
            d = contact_points(humanoid, q + dq)["hand"] - contact_points(humanoid, q - dq)["hand"]
            J[:, i] = d[[0, 2]] / 2e-6
        assert abs(np.linalg.det(J)) == pytest.approx(
            p.upper_arm_length * p.forearm_length * abs(np.sin(el)), rel=1e-6)



def test_liftoffs_unloaded_on_the_refinement_stages():
    """UNLOAD bounds exactly the normal rows of the contacts each lift-off releases, at the
    last knot before it (crouch → right swing: the right toe and heel; right_up → left
    swing: the left ones, here from its end sub-mode; left swing → stand: the hand), and
    nothing at a touchdown or inside a graded contact mode; the coarse stage has none."""
    from contactopt.errors import ModelError
    from contactopt.studies import climb_step as cs

    system = cs.planning_model()
    expected = {"crouch": ["right_heel", "right_toe"], "right_up_end": ["left_heel", "left_toe"],
                "left_swing_end": ["hand"]}
    prob = cs.build_climb(system, GRADED, transcription=cs.TRANSCRIPTION,
                          unload=cs.UNLOAD)
    found = {}
    for j, mode in enumerate(prob.modes):
        b = prob.program.block(f"lambda:{j}")
        rows = prob.sets[j].rows
        for k in prob.knots(j):
            up = b.upper[b.row(k)]
            bounded = sorted(rows[i].source for i in np.flatnonzero(np.isfinite(up)))
            if bounded:
                assert k == prob.knots(j)[-1]
                assert all(rows[i].kind == "normal" and up[i] == cs.UNLOAD
                           for i in np.flatnonzero(np.isfinite(up)))
                found[mode.name] = bounded
    assert found == {m: sorted(set(c)) for m, c in expected.items()}
    coarse = cs.build_climb(system, cs.COARSE_KNOTS)
    assert all(np.isinf(coarse.program.block(f"lambda:{j}").upper).all()
               for j in range(len(coarse.modes)))
    with pytest.raises(ModelError, match="unloading bound"):
        cs.build_climb(system, cs.COARSE_KNOTS, unload=-1.0)


def test_refinement_acceleration_bound():
    """ACCEL_MAX bounds |v̇| at every knot but the last, where the base and the arm are
    at rest (v̇ = 0) and the legs follow the feet; the coarse stage is unbounded."""
    from contactopt.studies import climb_step as cs

    system = cs.planning_model()
    prob = cs.build_climb(system, cs.REFINED_KNOTS, accel=cs.ACCEL_MAX)
    b = prob.program.block("vdot")
    assert np.all(b.upper[:-1] == cs.ACCEL_MAX) and np.all(b.lower[:-1] == -cs.ACCEL_MAX)
    rest = [system.q_names.index(c)
            for c in ("pelvis_x", "pelvis_z", "pelvis_pitch", "shoulder", "elbow")]
    assert np.all(b.upper[-1, rest] == 0) and np.isinf(np.delete(b.upper[-1], rest)).all()
    assert np.isinf(cs.build_climb(system, cs.COARSE_KNOTS).program.block("vdot").upper[:-1]).all()


def test_refinement_knee_margin_keeps_the_elbow_bounds():
    """KNEE_MAX bounds both knees below the model's stop at every knot after the first and
    leaves the hand knots' elbow bounds (ELBOW_MIN, ELBOW_MAX) in place."""
    from contactopt.studies import climb_step as cs

    system = cs.planning_model()
    n = list(system.q_names)
    knees, elbow = [n.index("left_knee"), n.index("right_knee")], n.index("elbow")
    plain = cs.build_climb(system, cs.REFINED_KNOTS).program.block("q")
    b = cs.build_climb(system, cs.REFINED_KNOTS, knee_max=cs.KNEE_MAX).program.block("q")
    assert cs.KNEE_MAX < system.parameters.knee_upper
    assert np.all(b.upper[1:, knees] == cs.KNEE_MAX)
    assert np.array_equal(b.upper[0], plain.upper[0])
    others = [i for i in range(system.nq) if i not in knees]
    assert np.array_equal(b.upper[:, others], plain.upper[:, others])
    assert np.array_equal(b.lower, plain.lower)
    assert np.any(b.upper[1:, elbow] == cs.ELBOW_MAX)


def test_fine_meshes_bound_the_steps():
    """The fine stages bound every main mode's step h by their step_max (each duration
    bound lowered to step_max·(knots − 1), never raised), leave the sub-modes' END_STEP
    bounds, keep the refined mesh's DIRCON modes (so each seeds the next mode by mode),
    and refuse a mesh whose steps cannot reach a mode's minimum duration."""
    from contactopt.errors import ModelError
    from contactopt.studies import climb_step as cs

    system = cs.planning_model()
    free = {m.name: m.bounds() for m in cs.modes(cs.FINE_KNOTS)}
    for stage in cs.stages(quick=False)[2:]:
        prob = cs.build_climb(system, stage.knots, transcription=stage.transcription,
                              step_max=stage.step_max)
        assert [m.name for m in prob.modes] == [m.name for m in cs.modes(cs.REFINED_KNOTS)]
        for j, m in enumerate(prob.modes):
            h = prob.program.block(f"h:{j}")
            lo, hi = free[m.name]
            if m.name in cs.PHASES:
                expected = min(hi, stage.step_max * (m.knots - 1)) / (m.knots - 1)
                assert np.all(h.upper == pytest.approx(expected))
                assert stage.step_max * (m.knots - 1) >= lo
            else:
                assert np.all(h.upper == pytest.approx(cs.END_STEP[1]))
    assert cs.FULL_STEP < cs.FINE_STEP
    with pytest.raises(ModelError, match="crouch needs at least 0.2 s"):
        cs.modes((3, 12, 5, (0, 20, 3), 5), step_max=0.05)


def test_swing_points_keep_one_side_of_the_edge():
    """clear_the_edge: at every knot of a swing each free toe and heel is held EDGE_GAP
    behind the edge until the seed first has it at or above the step's top, on or above
    the top from there, and where it crosses the corner must lie EDGE_GAP below the
    chord from its last knot behind; held feet and touchdown knots get no row. The seed
    is one pose for all knots, on the ground (all behind), lifted above the top (all
    above, no chord: no knot behind before) or lifted from a knot of the left swing on
    (a crossing there for the left toe and heel)."""
    from contactopt.studies import climb_step as cs

    system = cs.planning_model()
    par = system.parameters
    n = system.q_names
    probe = cs.build_climb(system, cs.FINE_KNOTS, step_max=cs.FINE_STEP)
    K = probe.knots(probe.mode_index("left_swing"))[8]
    for lift, kind, start in ((0.0, "behind", None), (0.5, "above", None),
                              (0.5, "behind", K)):
        prob = cs.build_climb(system, cs.FINE_KNOTS, step_max=cs.FINE_STEP)
        ground, lifted = system.nominal_q.copy(), system.nominal_q.copy()
        lifted[n.index("pelvis_z")] += lift
        guess = np.tile(lifted if start is None else ground, (prob.n_knots, 1))
        if start is not None:
            guess[start:] = lifted
        prob.program.set_guess("q", guess)
        added = cs.clear_the_edge(prob)
        rows = sorted(g for g in prob.program.groups if g.startswith("edge_"))
        expected = []
        for j, m in enumerate(prob.modes):
            nxt = prob.modes[j + 1].active if j + 1 < len(prob.modes) else ()
            for point in cs.LEFT + cs.RIGHT:
                if any(a.split("/")[0] == point for a in m.active):
                    continue
                landing = any(a.split("/")[0] == point for a in nxt)
                for k in prob.knots(j):
                    if landing and k == prob.knots(j)[-1]:
                        continue
                    side = "above" if (start is None and kind == "above") or \
                        (start is not None and k >= start) else "behind"
                    expected.append(f"edge_{side}:{point}:{k}")
                    if start is not None and k == start:
                        expected.append(f"edge_cross:{point}:{k}")
        assert added == len(rows) == len(expected) > 60
        assert rows == sorted(expected)
        crossings = [r for r in rows if r.startswith("edge_cross")]
        assert crossings == ([] if start is None else
                             [f"edge_cross:left_heel:{K}", f"edge_cross:left_toe:{K}"])
        for name in rows:
            g = prob.program.groups[name]
            lo, up = {"above": (par.step_height, np.inf),
                      "behind": (-np.inf, par.step_x - cs.EDGE_GAP),
                      "cross": (0.0, np.inf)}[name.split(":")[0][5:]]
            assert g.lower == pytest.approx([lo]) and g.upper == pytest.approx([up])


def test_sharp_step_check_sees_a_spline_cutting_the_corner(humanoid):
    """sharp_step_gaps samples the splines between the knots: a swing foot whose two knots
    are valid on the sharp step (2 cm behind the edge and below its top, then past it and
    above) but whose path between them cuts the corner is caught. The body only
    translates and rests at both knots, so the left toe moves on the straight segment
    between its knot positions: just past the edge it is ≈ 2.4 cm inside the step."""
    from types import SimpleNamespace

    from contactopt.studies import climb_step as cs

    par = humanoid.parameters
    n = humanoid.q_names
    base = humanoid.nominal_q
    toe0 = contact_points(humanoid, base)["left_toe"][[0, 2]]

    def toe_at(x, z):
        q = base.copy()
        q[n.index("pelvis_x")] += x - toe0[0]
        q[n.index("pelvis_z")] += z - toe0[1]
        return q

    a, b = np.array([par.step_x - 0.03, 0.25]), np.array([par.step_x + 0.05, 0.32])
    zeros = np.zeros((2, humanoid.nv))
    result = SimpleNamespace(
        t=np.array([0.0, 0.1]), q=np.array([toe_at(*a), toe_at(*b)]), v=zeros, vdot=zeros,
        u=np.zeros((2, humanoid.nu)), system=humanoid,
        pieces=[SimpleNamespace(knots=[0, 1], h=0.1, lam=np.zeros((2, 5)),
                                active=cs.foot(cs.RIGHT) + (cs.HAND,))])
    _, at_knots, along = cs.sharp_step_gaps(humanoid, result, samples=200)
    assert at_knots > 0.0                      # both knots clear the sharp step
    # the segment crosses x = step_x at z = 0.25 + 0.07 · 3/8
    depth = par.step_height - (a[1] + (b[1] - a[1]) * 0.03 / 0.08)
    assert along == pytest.approx(-depth, abs=1e-3) and along < -cs.SPLINE_DIP
    _, _, coarse = cs.sharp_step_gaps(humanoid, result, samples=1)   # knots only
    assert coarse > 0.0
