"""Direct collocation (3.14)–(3.17): the smooth case of DIRCON, checked independently."""
import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from contactopt.errors import ModelError
from contactopt.robots import build_model
from contactopt.trajopt.collocation import DirectCollocation, collocation_point, hermite
from contactopt.trajopt.dircon import DirconProblem, Mode


def swing_up(n_knots, *, duration=2.0):
    """Cart-pole swing-up: from hanging at rest to upright at rest, min ∫ u² dt."""
    system = build_model("cart-pole")
    prob = DirectCollocation(system, n_knots, duration=duration)
    prob.set_initial_state([0.0, 0.0], [0.0, 0.0])
    prob.set_final_state([0.0, np.pi], [0.0, 0.0])
    prob.add_running_cost("effort", lambda v: ca.sumsqr(v.u))
    guess = np.linspace([0, 0], [0, np.pi], n_knots)
    prob.program.set_guess("q", guess)
    return system, prob


@pytest.fixture(scope="module")
def cart_pole_solution():
    system, prob = swing_up(31)
    return system, prob.solve()


def test_hermite_spline_matches_knots_and_midpoint(rng):
    x0, x1, d0, d1 = rng.standard_normal((4, 3))
    h = 0.3
    x, xd = hermite([0.0, 0.5, 1.0], x0, x1, d0, d1, h)
    xc, xdc = collocation_point(x0, x1, d0, d1, h)
    assert np.allclose(x[0], x0) and np.allclose(x[2], x1)
    assert np.allclose(xd[0], d0) and np.allclose(xd[2], d1)
    assert np.allclose(x[1], xc) and np.allclose(xd[1], xdc)


def test_unconstrained_dircon_is_direct_collocation(cart_pole_solution):
    """The solution satisfies the textbook defect (3.16) with f = H⁻¹(Bu − C) evaluated
    by NumPy: no forces, no corrections, nothing else."""
    system, r = cart_pole_solution
    assert r.success
    assert r.pieces[0].lam.shape[1] == 0
    h = r.pieces[0].h

    def f(q, v, u):
        return np.linalg.solve(system.mass_matrix(q), system.B @ u - system.bias(q, v))

    worst = 0.0
    for k in range(len(r.t) - 1):
        x0, x1 = np.r_[r.q[k], r.v[k]], np.r_[r.q[k + 1], r.v[k + 1]]
        d0 = np.r_[r.v[k], f(r.q[k], r.v[k], r.u[k])]
        d1 = np.r_[r.v[k + 1], f(r.q[k + 1], r.v[k + 1], r.u[k + 1])]
        xc, xdc = collocation_point(x0, x1, d0, d1, h)
        uc = 0.5 * (r.u[k] + r.u[k + 1])
        g = xdc - np.r_[xc[2:], f(xc[:2], xc[2:], uc)]
        worst = max(worst, np.max(np.abs(g)))
    assert worst < 1e-8


def test_swing_up_reintegrates(cart_pole_solution):
    """The optimal first-order-hold inputs, re-integrated by scipy, reach the top."""
    system, r = cart_pole_solution
    chk = r.check()
    assert chk.passed and chk.integration_error < 1e-3
    t = r.t

    def u_of(s):
        return np.array([np.interp(s, t, r.u[:, 0])])

    def rhs(s, x):
        q, v = x[:2], x[2:]
        a = np.linalg.solve(system.mass_matrix(q), system.B @ u_of(s) - system.bias(q, v))
        return np.r_[v, a]

    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(4), method="DOP853", rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(sol.y[:, -1] - [0, np.pi, 0, 0])) < 0.05


def test_swing_up_cost_converges_with_knots(cart_pole_solution):
    """A finer grid confirms the optimum (third-order collocation: the cost settles)."""
    _, coarse = cart_pole_solution
    _, prob = swing_up(61)
    fine = prob.solve()
    assert abs(fine.objective - coarse.objective) / fine.objective < 1e-2


def test_free_final_time_within_bounds():
    system = build_model("cart-pole")
    prob = DirectCollocation(system, 21, duration=(1.5, 4.0))
    prob.set_initial_state([0.0, 0.0], [0.0, 0.0])
    prob.set_final_state([0.0, np.pi], [0.0, 0.0])
    prob.bound("u", -150.0, 150.0)
    prob.add_running_cost("time_and_effort", lambda v: 1.0 + 1e-3 * ca.sumsqr(v.u))
    prob.program.set_guess("q", np.linspace([0, 0], [0, np.pi], 21))
    r = prob.solve()
    assert r.success and 1.5 - 1e-9 <= r.duration <= 4.0 + 1e-9
    assert np.max(np.abs(r.u)) <= 150.0 + 1e-6
    assert r.check().passed


def test_collocation_refuses_closed_chains():
    with pytest.raises(ModelError, match="pivot"):
        DirectCollocation(build_model("pendulum-maximal"), 5)


def test_mode_naming_a_missing_constraint_is_refused():
    system = build_model("five-link-biped")
    with pytest.raises(ModelError, match="'left_toe'.*left_foot, right_foot"):
        DirconProblem(system, [Mode("stance", ("left_toe",), 5)])


def test_placeholder_costs_match_callables():
    """Costs written in placeholders (the contact-implicit API) equal callable ones."""
    costs = []
    for style in ("callable", "placeholder"):
        system, prob = swing_up(11)
        if style == "callable":
            prob.add_running_cost("extra", lambda v: ca.sumsqr(v.v))
        else:
            prob.add_running_cost("extra", ca.sumsqr(prob.symbol("v")))
        costs.append(prob.solve().objective)
    assert costs[0] == pytest.approx(costs[1], rel=1e-9)
