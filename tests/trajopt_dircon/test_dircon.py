"""DIRCON (5.3)–(5.4) and hybrid DIRCON (5.10)–(5.11): known answers, rank deficiency,
friction cones, honest failure, persistence."""
import casadi as ca
import numpy as np
import pytest

from contactopt.errors import ModelError, SolveError
from contactopt.robots import PendulumParams, build_model, pendulum_state
from contactopt.studies.dircon_accuracy import fitted_order, pendulum_reference
from contactopt.trajopt.dircon import DirconProblem, Mode
from contactopt.trajopt.dircon_result import DirconResult
from contactopt.trajopt.manifold import ActiveSet
from contactopt.trajopt.result import Status

TIGHT = {"plugin_options": {"tol": 1e-12, "constr_viol_tol": 1e-12}}


def pendulum(n_intervals, projection="dircon"):
    system = build_model("pendulum-maximal")
    q0 = pendulum_state(PendulumParams(), np.pi / 3)
    prob = DirconProblem(system, [Mode("swing", (), n_intervals + 1, 1.0)],
                         projection=projection)
    prob.set_initial_state(q0, np.zeros(3))
    return system, prob


def test_pendulum_third_order_and_on_manifold():
    ref = pendulum_reference(PendulumParams(), np.pi / 3, 1.0)
    errs = []
    for n in (8, 16):
        _, prob = pendulum(n)
        r = prob.solve(TIGHT)
        chk = r.check(tol=1e-9)
        assert chk.passed and chk.manifold_violation < 1e-12
        errs.append(np.max(np.abs(np.r_[r.q[-1], r.v[-1]] - ref)))
    assert fitted_order([1 / 8, 1 / 16], errs) >= 2.8


def test_acceleration_only_drifts_and_all_constraints_overconstrain():
    _, prob = pendulum(8, "acceleration")
    drift = prob.solve(TIGHT).check().manifold_violation
    assert drift > 1e-5
    _, prob = pendulum(8, "all")
    with pytest.raises(SolveError) as info:
        prob.solve(TIGHT)
    assert not info.value.last_iterate.success


def bean_bag(vx=0.5, height=1.0):
    """A point mass thrown horizontally: flight, then an inelastic sticking touchdown."""
    system = build_model("bean-bag")
    modes = [Mode("flight", (), 6, (0.1, 1.0)), Mode("ground", ("ground",), 3, 0.1)]
    prob = DirconProblem(system, modes)
    prob.set_initial_state([0.0, height], [vx, 0.0])
    return system, prob


def test_hybrid_touchdown_known_answer():
    """Free fall is quadratic, so collocation is exact: touchdown at sqrt(2 z0/g), the
    impulse is the momentum m v⁻ (5.11), and sticking leaves the mass at rest."""
    system, prob = bean_bag()
    r = prob.solve()
    g, z0, vx = 9.81, 1.0, 0.5
    t_fall = np.sqrt(2 * z0 / g)
    k = r.pieces[0].knots[-1]
    assert r.t[k] == pytest.approx(t_fall, abs=1e-8)
    assert r.q[k] == pytest.approx([vx * t_fall, 0.0], abs=1e-8)
    rows = [row.name for row in prob.sets[1].rows]
    impulse = dict(zip(rows, r.impulses[0]))
    assert impulse["ground:n"] == pytest.approx(np.sqrt(2 * g * z0), abs=1e-7)
    assert impulse["ground:t"] == pytest.approx(-vx, abs=1e-7)
    assert np.allclose(r.v[k + 1:], 0.0, atol=1e-8)
    assert r.pieces[1].offset[0] == pytest.approx(vx * t_fall, abs=1e-8)
    chk = r.check()
    assert chk.passed and chk.integration_error < 1e-8
    assert chk.residuals["guard:touchdown"] < 1e-9


def test_impulse_outside_the_friction_cone_is_infeasible_and_honest(tmp_path):
    """A fast slide cannot stick on impact with μ = 0.5: the solve fails with a status,
    residuals by constraint group and the last iterate, which saves and loads."""
    system, prob = bean_bag(vx=8.0)
    with pytest.raises(SolveError) as info:
        prob.solve({"max_iter": 300})
    r = info.value.last_iterate
    assert isinstance(r, DirconResult) and not r.success
    assert r.status is not Status.SOLVED and r.program.message
    assert any(name.startswith("jump:") or name.startswith("friction")
               for name in r.residuals)
    r.save(tmp_path / "failed")
    back = DirconResult.load(tmp_path / "failed", system)
    assert np.array_equal(back.q, r.q) and back.status is r.status


DOUBLE = ("left_toe", "left_heel", "right_toe", "right_heel")


def flamingo_double_support():
    """Spring Flamingo on both flat feet: straight legs at ±0.2 rad, ankles flat."""
    system = build_model("spring-flamingo")
    q = np.zeros(system.nq)
    n = system.q_names
    for side, hip in (("left", -0.2), ("right", 0.2)):
        q[n.index(f"{side}_hip")], q[n.index(f"{side}_ankle")] = hip, -hip
    q[1] -= float(np.min(system.phi(q)[:4]))
    assert np.allclose(system.phi(q)[:4], 0.0, atol=1e-12)
    return system, q


def test_off_manifold_fixed_state_is_refused():
    system = build_model("spring-flamingo")
    prob = DirconProblem(system, [Mode("double_support", DOUBLE, 4, 0.3)])
    prob.set_initial_state(system.nominal_q, np.zeros(system.nv))
    with pytest.raises(ModelError, match="knot 0 is off the manifold.*right_toe:n"):
        prob.solve()


def crouch(system, q0, knots):
    prob = DirconProblem(system, [Mode("double_support", DOUBLE, knots, 0.3)],
                         friction="polyhedral")
    prob.set_initial_state(q0, np.zeros(system.nv))
    target = q0[1] - 0.02
    prob.program.add_constraint("crouch", lambda v: v.q[1] - target, knots=-1)
    prob.add_running_cost("effort", lambda v: 1e-3 * ca.sumsqr(v.u) + ca.sumsqr(v.v))
    prob.seed(q=q0)
    prob.program.set_guess("lambda:0", [9.81 * 14.2 / 4, 0.0] * 4)
    return prob.solve()


def test_rank_deficient_double_support_solves():
    """Standing on both flat feet: 8 active rows of rank 6 (5.1.1); a 2 cm crouch. The
    forces are not unique; the motion is, and it converges under refinement."""
    system, q0 = flamingo_double_support()
    J = ActiveSet(system, DOUBLE).jacobian_num(q0)
    assert J.shape[0] == 8 and np.linalg.matrix_rank(J) == 6
    errors = []
    for knots in (5, 9):
        chk = crouch(system, q0, knots).check()
        assert chk.passed and chk.manifold_violation < 1e-8
        assert chk.integrated_drift < 1e-8
        errors.append(chk.integration_error)
    assert errors[1] < errors[0] / 3


def test_interpolation_passes_through_knots():
    _, prob = pendulum(6)
    r = prob.solve()
    Q, V, _ = r.interpolate(r.t)
    assert np.allclose(Q, r.q, atol=1e-12) and np.allclose(V, r.v, atol=1e-12)
    Qm, _, _ = r.interpolate(0.5 * (r.t[:-1] + r.t[1:]))
    assert np.max(np.abs(Qm - 0.5 * (r.q[:-1] + r.q[1:]))) > 1e-4  # cubic, not linear


def test_save_load_roundtrip(tmp_path):
    system, prob = bean_bag()
    r = prob.solve()
    r.save(tmp_path / "drop")
    back = DirconResult.load(tmp_path / "drop", system)
    assert np.array_equal(back.t, r.t) and np.array_equal(back.impulses[0], r.impulses[0])
    assert back.check().passed
    with pytest.raises(ModelError, match="bean-bag"):
        DirconResult.load(tmp_path / "drop", build_model("cart-pole"))


def test_bad_options_are_refused():
    system = build_model("bean-bag")
    with pytest.raises(ModelError, match="projection"):
        DirconProblem(system, [Mode("m", (), 3)], projection="exact")
    with pytest.raises(ModelError, match="duration"):
        DirconProblem(system, [Mode("m", (), 3, (2.0, 1.0))])
    with pytest.raises(ModelError, match="no active row 'ground:z'"):
        DirconProblem(system, [Mode("m", ("ground",), 3, relative=("ground:z",))])


def test_check_fails_on_a_tampered_trajectory():
    """The independent check can fail: nudge one knot and the recomputed residuals and
    the one-step re-integration both notice."""
    import dataclasses

    _, prob = bean_bag()
    r = prob.solve()
    q = r.q.copy()
    q[2, 1] += 1e-3
    bad = dataclasses.replace(r, q=q).check()
    assert not bad.passed
    assert bad.residuals["collocation:q"] > 1e-4 and bad.integration_error > 1e-4
