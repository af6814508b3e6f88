"""Contact-implicit trajectory optimization (chapter 4) against answers known without it."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from contactopt.errors import DimensionError, ModelError, SolveError
from contactopt.trajopt import (ContactImplicitProblem, ContactImplicitResult, ExactPenalty,
                                FischerBurmeister, Relaxation)
from .trajopt_oracles import dropped_ball, pushed_block_optimum
from .trajopt_systems import point_mass, rotor, rotor_into_limit


def pushed_block(N=40, mu=0.5, planar=True):
    system = point_mass(mu=mu, planar=planar)
    prob = ContactImplicitProblem(system, N, duration=1.0)
    zero = np.zeros(system.nq)
    goal = zero.copy()
    goal[0] = 1.0
    prob.set_initial_state(zero, zero)
    prob.set_final_state(goal, zero)
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    guess = np.zeros((N + 1, system.nq))
    guess[:, 0] = np.linspace(0, 1, N + 1)
    prob.set_initial_guess(q=guess)
    return system, prob


@pytest.mark.parametrize("strategy", [Relaxation(), FischerBurmeister()])
def test_pushed_block_reaches_the_exact_optimum(strategy):
    system, prob = pushed_block()
    res = prob.solve({"strategy": strategy})
    J, u = pushed_block_optimum(1.0, 0.5, 9.81, 1.0, 1.0, 40)
    assert res.success
    assert res.objective == pytest.approx(J, rel=1e-6)
    np.testing.assert_allclose(res.u.ravel(), u, atol=1e-3)
    report = res.check()
    assert report.passed and report.complementarity_residual < 1e-6
    assert report.dynamics_residual < 1e-6
    assert report.resim_max_state_error < 1e-6
    assert report.resim_rollout_error < 1e-6         # linear in q: the open loop agrees too
    modes = res.modes()
    assert all(m == ("slide",) for m in modes[:-1]) and modes[-1] == ("stick",)


def test_exact_penalty_reaches_a_feasible_nearby_point():
    _, prob = pushed_block()
    res = prob.solve({"strategy": ExactPenalty()})
    J, _ = pushed_block_optimum(1.0, 0.5, 9.81, 1.0, 1.0, 40)
    assert res.success and res.check().passed
    assert J - 1e-6 <= res.objective < 1.1 * J      # often a nearby local minimum (DESIGN.md)


def test_pushed_block_in_3d_uses_the_polyhedral_cone():
    # pushing along x with d = 4 directions (±x, ±y): the cone is exact along x (4.18)–(4.19)
    system, prob = pushed_block(N=20, planar=False)
    res = prob.solve()
    J, _ = pushed_block_optimum(1.0, 0.5, 9.81, 1.0, 1.0, 20)
    assert res.lambda_d.shape == (20, 4) and res.gamma.shape == (20, 1)
    assert res.objective == pytest.approx(J, rel=1e-6)
    assert res.check().passed


def test_thrown_ball_lands_at_the_point():
    # thrown horizontally from 1 m; the throwing speed is the unknown; it must come to
    # x_N = d. The answer is the time-stepping simulation through the landing impact.
    N, h, mu, vx_true = 30, 0.03, 0.1, 2.0
    x_ref, z_ref, lam_ref = dropped_ball(1.0, vx_true, h, N, 9.81, mu)
    system = point_mass(mu=mu, actuated=())
    prob = ContactImplicitProblem(system, N, duration=N * h)
    prob.set_initial_state(q=[0.0, 1.0])
    prob.bound("v", [-10, 0], [10, 0], knots=0)          # horizontal throw, speed free
    prob.program.fix("q", [x_ref[-1], 0.0], -1)          # land (and stay) at the point
    prob.add_final_cost("none", 0 * prob.symbol("q")[0])
    res = prob.solve()
    assert res.success
    assert res.v[0, 0] == pytest.approx(vx_true, abs=1e-6)
    np.testing.assert_allclose(res.q[:, 1], z_ref, atol=1e-6)
    np.testing.assert_allclose(res.lambda_n[:, 0], lam_ref, atol=1e-5)
    landing = int(np.argmax(lam_ref > 0))
    modes = res.modes()
    assert all(m == ("free",) for m in modes[:landing])
    assert modes[landing] == ("slide",)
    assert res.check().resim_rollout_error < 1e-6


def test_joint_driven_into_its_limit():
    N, h, tau, I, upper = 20, 0.05, 1.0, 0.1, 0.5
    system = rotor(upper=upper, inertia=I)
    prob = ContactImplicitProblem(system, N, duration=N * h)
    prob.set_initial_state([0.0], [0.0])
    prob.program.fix("q", [upper], -1)
    prob.bound("u", lower=[tau])
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    res = prob.solve()
    q_ref, lam_ref = rotor_into_limit(tau, I, upper, h, N)
    assert res.success
    np.testing.assert_allclose(res.u.ravel(), tau, atol=1e-6)
    np.testing.assert_allclose(res.q.ravel(), q_ref, atol=1e-6)
    np.testing.assert_allclose(res.lambda_n.ravel(), lam_ref, atol=1e-5)
    assert res.lambda_n[-1, 0] == pytest.approx(tau, abs=1e-6)   # the stop holds the torque
    assert res.q.max() <= upper + 1e-9
    assert res.modes()[-1] == ("active",) and res.modes()[0] == ("free",)
    assert res.check().passed


def test_per_step_time_steps_keep_pairs_equal():
    system, _ = pushed_block()
    prob = ContactImplicitProblem(system, 10, duration=1.0, time_steps="per_step")
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state([1, 0], [0, 0])
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    res = prob.solve()
    h = res.h
    assert res.success and np.sum(h) == pytest.approx(1.0, abs=1e-8)
    for j in range(1, (10 - 3) // 2 + 1):          # (4.20), 1-based h_k = h[k − 1]
        assert h[2 * j - 2] + h[2 * j - 1] == pytest.approx(h[2 * j] + h[2 * j + 1], abs=1e-8)
    assert prob.program.groups["time_steps:pairwise"].handle.rows_per_knot == 3
    assert res.check().passed


def test_save_load_and_warm_start(tmp_path):
    system, prob = pushed_block(N=20)
    res = prob.solve()
    res.save(tmp_path / "block")
    back = ContactImplicitResult.load(tmp_path / "block.json", system=system)
    np.testing.assert_array_equal(back.q, res.q)
    assert back.program.stages == res.program.stages and back.check().passed
    _, again = pushed_block(N=40)
    again.set_initial_guess(back)                      # resampled from 20 to 40 steps
    res40 = again.solve()
    assert res40.success
    with pytest.raises(ModelError, match="needs the ContactSystem"):
        ContactImplicitResult.load(tmp_path / "block").check()


def test_bad_input_is_refused_before_solving():
    system, prob = pushed_block(N=10)
    with pytest.raises(DimensionError, match="initial guess for 'q' must have shape"):
        prob.set_initial_guess(q=np.zeros((10, 2)))
    with pytest.raises(ModelError, match="has no contact 'toe'; its unilateral"):
        prob.require_contact("toe", knots=3)
    with pytest.raises(DimensionError, match="q at knot 0 must have 2 entries"):
        prob.set_initial_state(q=[0, 0, 0])
    with pytest.raises(ModelError, match="no coordinate 'y'"):
        prob.add_min_travel("y", 1.0)
    with pytest.raises(DimensionError, match="contact forces live on knots 1…10, not 0"):
        prob.bound_normal_force("ground", 0.0, knots=0)
    with pytest.raises(ModelError, match="has no contact 'heel'"):
        prob.bound_normal_force("heel", 0.0)
    with pytest.raises(ModelError, match="time_steps must be one of"):
        ContactImplicitProblem(system, 10, time_steps="adaptive")


def test_infeasible_task_reports_failure_with_residuals():
    # an unactuated ball cannot move sideways on its own
    system = point_mass(actuated=())
    prob = ContactImplicitProblem(system, 5, duration=0.5)
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state([1, 0], [0, 0])
    with pytest.raises(SolveError) as err:
        prob.solve({"max_iter": 200})
    last = err.value.last_iterate
    assert isinstance(last, ContactImplicitResult) and not last.success
    assert last.program.max_residual > 1e-3


def test_check_catches_a_tampered_trajectory():
    system, prob = pushed_block(N=10)
    res = prob.solve()
    assert res.check().passed
    bad = dataclasses.replace(res, q=res.q + np.r_[0.0, 0.01][None, :],
                              lambda_n=res.lambda_n * 0.5)
    report = bad.check()
    assert not report.passed
    assert report.dynamics_residual > 1e-3 and report.complementarity_residual > 1e-3
    assert report.resim_max_state_error is None or report.resim_max_state_error > 1e-3


@pytest.mark.parametrize("d, mu_effective, strategy", [
    (4, 0.5 / np.sqrt(2), Relaxation()),
    (8, 0.5, FischerBurmeister()),   # ε-relaxation stops at a local minimum here (J 39.40)
])
def test_diagonal_push_feels_the_polyhedral_cone(d, mu_effective, strategy):
    # pushed 1 m along 45°: with d = 4 directions (±x, ±y) the cone's face there is at
    # μ/√2 (4.18); with d = 8 the diagonal is a vertex, so the full μ acts.
    system = point_mass(mu=0.5, planar=False, actuated=("x", "y"))
    N = 20
    prob = ContactImplicitProblem(system, N, duration=1.0, friction_directions=d)
    goal = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    prob.set_initial_state(np.zeros(3), np.zeros(3))
    prob.set_final_state(goal, np.zeros(3))
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    prob.set_initial_guess(q=np.outer(np.linspace(0, 1, N + 1), goal))
    res = prob.solve({"strategy": strategy})
    J, _ = pushed_block_optimum(1.0, mu_effective, 9.81, 1.0, 1.0, N)
    assert res.objective == pytest.approx(J, rel=1e-5)
    assert res.check().passed


def test_warm_start_across_time_step_layouts():
    system, prob = pushed_block(N=10)
    fixed = prob.solve()
    free = ContactImplicitProblem(system, 10, duration=(0.5, 2.0), time_steps="per_step")
    free.set_initial_state([0, 0], [0, 0])
    free.set_final_state([1, 0], [0, 0])
    free.add_running_cost("effort", ca.sumsqr(free.symbol("u")))
    free.add_final_cost("time", 10.0 * ca.sum1(ca.vertcat(*[free.program.var("h", k)
                                                             for k in range(1, 11)])))
    free.set_initial_guess(fixed)              # one global h → h_k per step
    res = free.solve()
    assert res.success and 0.5 - 1e-9 <= np.sum(res.h) <= 2.0 + 1e-9
    assert res.check().passed


def test_tightened_solve_on_the_guess_branch_keeps_the_guess_modes():
    """``Relaxation(schedule=(0,), tighten_guess=True)``: one stage, the tightened NLP on
    the initial guess's branch. From the pushed block's optimum (slide, then stick) it
    lands on the exact optimum again; from the rotor's cold guess (limit open, λ = 0)
    the branch forbids the stop's force, so driving the hinge onto the stop with u ≥ τ is
    infeasible there: failure, no plain ε = 0 fallback that could switch the mode."""
    keep = {"strategy": Relaxation(schedule=(0.0,), tighten_guess=True)}
    system, prob = pushed_block()
    first = prob.solve()
    _, again = pushed_block()
    again.set_initial_guess(first)
    res = again.solve(keep)
    J, _ = pushed_block_optimum(1.0, 0.5, 9.81, 1.0, 1.0, 40)
    assert res.success and len(res.program.stages) == 1
    assert res.objective == pytest.approx(J, rel=1e-6)
    assert res.modes() == first.modes() and res.check().passed
    N, h, tau, upper = 20, 0.05, 1.0, 0.5
    rot = ContactImplicitProblem(rotor(upper=upper, inertia=0.1), N, duration=N * h)
    rot.set_initial_state([0.0], [0.0])
    rot.program.fix("q", [upper], -1)
    rot.bound("u", lower=[tau])
    rot.add_running_cost("effort", ca.sumsqr(rot.symbol("u")))
    stuck = rot.solve({**keep, "raise_on_failure": False})
    assert not stuck.success and len(stuck.program.stages) == 1
