"""The 5.4.1 toe/heel biped (model ``toe-heel-biped``) and the biped-walk study.

Cheap model tests (default suite): passive ankle spring and damper torques against k, b;
energy conserved with the dampers off and, with them on, dissipated exactly by ∫ b θ̇²;
contact Jacobians and J̇v against finite differences; the left/right map a symmetry of the
dynamics. The quick study (hybrid DIRCON from white-noise seeds, about 61 s) runs in
the default suite; the full-mesh integration check is slow.
"""
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from contactopt.studies import biped_walk as bw
from contactopt.studies.contract import StudyRun
from contactopt.errors import ModelError
from contactopt.pipeline.gait import gait_spec
from contactopt.robots import ToeHeelBipedParams, build_model, toe_heel_biped
from contactopt.trajopt.manifold import ActiveSet

FEET = ("left_toe", "left_heel", "right_toe", "right_heel")


def random_state(system, rng):
    q = system.nominal_q + rng.uniform(-0.3, 0.3, system.nq)
    return q, rng.uniform(-1.0, 1.0, system.nv)


def test_structure_20_states_5_inputs_passive_ankles():
    s = build_model("toe-heel-biped")
    assert s.nq == s.nv == 10 and s.nu == 5                      # 20 states (5.4.1)
    assert set(s.actuator_names) == {"back", "left_hip", "left_knee", "right_hip",
                                     "right_knee"}
    B = np.asarray(s.B)
    for side in ("left", "right"):
        assert not B[s.q_names.index(f"{side}_ankle")].any()     # no ankle actuator
    assert np.allclose(s.phi(s.nominal_q)[:4], 0.0, atol=1e-12)  # both feet flat
    assert sum(b.mass for b in s.tree.bodies) == pytest.approx(103.358)
    with pytest.raises(ModelError, match="ankle"):
        ToeHeelBipedParams(ankle_stiffness=-1.0)


def test_ankle_spring_and_damper_torques():
    """Zero gravity, only the ankle moving: the ankle row of C is k θ + b θ̇ exactly (its
    own inertia about the axis is constant, so no velocity-squared term)."""
    p = ToeHeelBipedParams(gravity=0.0)
    s = toe_heel_biped(p)
    a = s.q_names.index("left_ankle")
    q = s.nominal_q.copy()
    for theta, rate in ((0.1, 0.0), (-0.25, 0.0), (0.1, 0.5), (0.0, -0.8)):
        q[a] = theta
        v = np.zeros(s.nv)
        v[a] = rate
        c = s.bias(q, v)
        assert c[a] == pytest.approx(p.ankle_stiffness * theta + p.ankle_damping * rate,
                                     abs=1e-12)
    # the sign: a spring pulls back, so the free ankle accelerates toward 0
    q[a] = 0.2
    assert s.forward_dynamics(q, np.zeros(s.nv), np.zeros(s.nu))[a] < 0


def _passive_flight(s, q0, v0, T):
    nq = s.nq

    def f(t, x):
        return np.r_[s.qdot(x[:nq], x[nq:]),
                     s.forward_dynamics(x[:nq], x[nq:], np.zeros(s.nu))]

    return solve_ivp(f, (0, T), np.r_[q0, v0], method="DOP853", rtol=1e-11, atol=1e-11,
                     dense_output=True)


def test_energy_conserved_without_dampers_and_dissipated_by_them():
    rng = np.random.default_rng(3)
    q0, v0 = random_state(build_model("toe-heel-biped"), rng)
    s0 = toe_heel_biped(ToeHeelBipedParams(ankle_damping=0.0))
    sol = _passive_flight(s0, q0, v0, 0.5)
    E = [s0.energy(x[:10], x[10:]) for x in sol.y.T]
    assert max(abs(e - E[0]) for e in E) < 1e-7 * abs(E[0])
    b = 2.0
    s1 = toe_heel_biped(ToeHeelBipedParams(ankle_damping=b))
    sol = _passive_flight(s1, q0, v0, 0.5)
    ankles = [s1.q_names.index(f"{side}_ankle") for side in ("left", "right")]
    ts = np.linspace(0, 0.5, 2001)
    X = sol.sol(ts)
    power = b * np.sum(X[10 + np.array(ankles)] ** 2, axis=0)
    dissipated = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(ts))
    lost = s1.energy(q0, v0) - s1.energy(X[:10, -1], X[10:, -1])
    assert dissipated > 1e-3
    assert lost == pytest.approx(dissipated, rel=1e-5)


def test_contact_jacobians_match_finite_differences():
    s = build_model("toe-heel-biped")
    a = ActiveSet(s, FEET)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v = random_state(s, rng)
        J = a.jacobian_num(q)
        eps = 1e-6
        # q̇ = v for the planar base (no quaternion): φ(q + ε e_i) differences
        Jfd = np.column_stack([(a.position_num(q + eps * e) - a.position_num(q - eps * e))
                               / (2 * eps) for e in np.eye(s.nq)])
        assert np.max(np.abs(J - Jfd)) < 1e-7
        Jdv = (a.jacobian_num(q + eps * v) - a.jacobian_num(q - eps * v)) / (2 * eps) @ v
        assert np.max(np.abs(a.jdot_v_num(q, v) - Jdv)) < 1e-6
        # the normal rows are the model's gaps and J_N
        n = [i for i, r in enumerate(a.rows) if r.kind == "normal"]
        assert np.allclose(J[n], s.J_n(q)[:4], atol=1e-12)
    # flat on one foot: toe and heel give four rows of rank three (5.1.1)
    assert np.linalg.matrix_rank(ActiveSet(s, FEET[:2]).jacobian_num(s.nominal_q)) == 3


def test_left_right_map_is_a_symmetry_of_the_dynamics():
    s = build_model("toe-heel-biped")
    spec = gait_spec(s)
    M, Mu = spec.mirror_matrix(), spec.input_mirror_matrix()
    rng = np.random.default_rng(1)
    q, v = random_state(s, rng)
    u = rng.standard_normal(s.nu)
    assert np.allclose(s.forward_dynamics(M @ q, M @ v, Mu @ u),
                       M @ s.forward_dynamics(q, v, u), atol=1e-9)


def test_graded_single_support_modes():
    """Four knot counts: lift-off, swing and pre-strike hold the same flat-foot set, then
    double support; two: the coarse mesh; anything else is refused by name."""
    ms = bw.modes((4, 12, 4, 5))
    assert [m.name for m in ms] == ["liftoff", "left_flat", "prestrike", "double"]
    assert ms[0].active == ms[1].active == ms[2].active == ("left_toe", "left_heel/normal")
    assert [m.knots for m in ms] == [4, 12, 4, 5]
    assert [m.name for m in bw.modes(bw.COARSE_KNOTS)] == ["left_flat", "double"]
    with pytest.raises(ModelError, match="knots must give 2 or 4"):
        bw.modes((4, 12, 5))


def test_biped_walk_quick(tmp_path):
    """Hybrid DIRCON toe/heel gait: the coarse two-mode gait from the stride guess, the
    graded four-mode mesh seeded from it, one white-noise seed (measured 73 s at load 7)."""
    run = StudyRun(study=bw.STUDY.name, out=tmp_path / "walk", quick=True)
    bw.STUDY.run(run)
    m = json.loads(run.write().read_text())
    for name in ("gait_converged", "residuals_recomputed", "toe_strike_recomputed",
                 "on_manifold", "step_length", "integration_error"):
        assert m["checks"][name], name
    assert m["max_manifold_violation"] < 1e-6 and m["dynamics_residual"] < 1e-6
    assert max(m["toe_strike_residuals"].values()) < 1e-6
    assert m["step_length"] == pytest.approx(0.4, abs=1e-6)
    assert bw.T_MIN - 1e-9 <= m["half_period_s"] <= bw.T_MAX + 1e-9
    assert m["integration_error"] < 5e-2                 # measured 0.046 (was 0.54)
    assert 0.05 < m["cost_of_transport"] < 0.5          # measured 0.32; thesis 0.139
    assert m["seeds_tried"] == 1 and m["seeds_converged"] in (0, 1)
    assert m["success"] == all(m["checks"].values())


@pytest.mark.slow
def test_biped_walk_full_mesh_integration():
    """The full graded mesh (KNOTS = 6, 28, 6, 6, pre-strike steps ≤ 10 ms) seeded from the
    coarse gait: every interval re-integrated by DOP853 from its knot lands within 1e-2 of
    the next knot (measured 0.0062, 874 iterations, ~5 min at load 4; on 6, 20, 6, 6 it was
    0.0103), with the recomputed residuals and the closure."""
    s = build_model("toe-heel-biped")
    r, _ = bw.solve_gait(s, np.random.default_rng(0), knots=bw.KNOTS, guided=True)
    assert r.success, r.status
    pre = r.pieces[[p.name for p in r.pieces].index("prestrike")]
    assert pre.h <= 0.05 / (bw.KNOTS[2] - 1) + 1e-9
    chk = r.check()
    assert chk.passed and chk.manifold_violation < 1e-6
    assert chk.integration_error < 1e-2
    assert max(bw.toe_strike_residuals(s, r).values()) < 1e-6
    assert bw.step_length(s, r) == pytest.approx(0.4, abs=1e-6)
    assert 0.05 < bw.nominal_cost_of_transport(s, r) < 0.5     # measured 0.333


def test_seed_from_result_cuts_a_mode_exactly():
    """Mesh refinement onto more modes (studies._dircon.seed_from_result): a bean bag's
    flight (quadratic, so its cubic spline is exact) cut into two modes of the same
    (empty) active set is seeded with the closed-form free fall at the new knots, and the
    cut problem solves to the same touchdown with a zero impulse at the cut."""
    from contactopt.studies._dircon import seed_from_result
    from contactopt.trajopt.dircon import DirconProblem, Mode

    system = build_model("bean-bag")
    g, z0, vx = 9.81, 1.0, 0.5

    def problem(modes):
        prob = DirconProblem(system, modes)
        prob.set_initial_state([0.0, z0], [vx, 0.0])
        return prob

    coarse = problem([Mode("flight", (), 6, (0.1, 1.0)),
                      Mode("ground", ("ground",), 3, 0.1)]).solve()
    fine = problem([Mode("flight", (), 4, (0.05, 1.0)), Mode("flight_2", (), 5, (0.05, 1.0)),
                    Mode("ground", ("ground",), 3, 0.1)])
    seed_from_result(fine, coarse, [(0, 0.0, 0.4), (0, 0.4, 1.0), (1, 0.0, 1.0)])
    t_fall = np.sqrt(2 * z0 / g)
    ts = np.r_[np.linspace(0, 0.4, 4), np.linspace(0.4, 1.0, 5)] * t_fall
    q = np.asarray(fine.program.block("q").guess).reshape(fine.n_knots, -1)
    assert np.allclose(q[:9], np.c_[vx * ts, z0 - 0.5 * g * ts ** 2], atol=1e-7)
    with pytest.raises(ModelError, match="holds"):
        seed_from_result(fine, coarse, [(0, 0, 0.4), (1, 0, 1), (1, 0, 1)])
    r = fine.solve()
    k = r.pieces[1].knots[-1]
    assert r.t[k] == pytest.approx(t_fall, abs=1e-8)
    assert np.allclose(r.impulses[0], 0.0) and r.check().passed
