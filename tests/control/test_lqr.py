"""Equivalence tests of the constrained LQR (5.13)–(5.18): known answers."""
import numpy as np
import scipy.linalg as sla

from contactopt.control import (ConstrainedDynamics, Nominal, constrained_riccati, design_lqr,
                                gains, manifold_residual, nullspace_flow, riccati_sweep)
from contactopt.robots import build_model

from .systems import (maximal_of, pendulum_maximal_actuated, pendulum_minimal,
                      pendulum_swing, tangent_map)


def rotation(t, n):
    """A smooth orthogonal matrix exp(t W) with a fixed skew W."""
    rng = np.random.default_rng(7)
    W = rng.normal(size=(n, n))
    return sla.expm(0.6 * t * (W - W.T) / np.sqrt(n))


def test_linear_constrained_lqr_equals_lqr_in_minimal_coordinates():
    """ẏ = A_m y + B_m u embedded as x = T(t) y in R⁵ with a time-varying manifold
    F(t) x = 0: the constrained LQR on x must equal the LQR on y (S_m = Tᵀ S T)."""
    n_min, n, m = 3, 5, 2
    t = np.linspace(0.0, 2.0, 801)
    rng = np.random.default_rng(3)
    A0, A1 = rng.normal(size=(n_min, n_min)), rng.normal(size=(n_min, n_min))
    Bm = rng.normal(size=(n_min, m))
    Am = np.array([A0 + np.sin(2 * tk) * A1 for tk in t])
    Ts = np.array([rotation(tk, n)[:, :n_min] for tk in t])
    Fs = np.array([rotation(tk, n)[:, n_min:].T for tk in t])
    dT = np.gradient(Ts, t, axis=0, edge_order=2)
    # x dynamics: ẋ = (Ṫ + T A_m) Tᵀ x + T B_m u (off the manifold: any extension works)
    A = np.array([(dT[k] + Ts[k] @ Am[k]) @ Ts[k].T for k in range(len(t))])
    B = np.array([Ts[k] @ Bm for k in range(len(t))])
    Qx = np.diag([3.0, 1.0, 2.0, 0.5, 4.0])
    R = np.diag([0.3, 0.7])
    Qm = np.array([T.T @ Qx @ T for T in Ts])
    S_min = riccati_sweep(t, Am, np.broadcast_to(Bm, (len(t), n_min, m)), Qm, R, Qm[-1])
    S, P, _ = constrained_riccati(t, A, B, Fs, Qx, R, Qx)
    assert manifold_residual(P, Fs) < 1e-8
    S_red = np.array([T.T @ Sk @ T for T, Sk in zip(Ts, S)])
    err = np.abs(S_red - S_min).max() / np.abs(S_min).max()
    assert err < 1e-5, err
    K = gains(B, R, S)
    K_min = gains(np.broadcast_to(Bm, (len(t), n_min, m)), R, S_min)
    K_red = np.array([Kk @ T for Kk, T in zip(K, Ts)])
    assert np.abs(K_red - K_min).max() / np.abs(K_min).max() < 1e-5


def test_no_active_constraints_is_standard_tvlqr_and_converges_to_the_are():
    system = build_model("cart-pole")
    t = np.linspace(0.0, 12.0, 1201)
    N = len(t)
    nominal = Nominal.build(t, np.tile([0.0, np.pi], (N, 1)), np.zeros((N, 2)),
                            np.zeros((N, 1)))
    Q, R = np.diag([10.0, 10.0, 1.0, 1.0]), np.array([[0.1]])
    lqr = design_lqr(system, nominal, Q, R, Q)
    S_plain = riccati_sweep(t, lqr.A, lqr.B, Q, R, Q)
    assert np.abs(lqr.S - S_plain).max() < 1e-12 * np.abs(S_plain).max()
    S_are = sla.solve_continuous_are(lqr.A[0], lqr.B[0], Q, R)
    assert np.abs(lqr.S[0] - S_are).max() < 1e-4 * np.abs(S_are).max()
    # and along a time-varying swing, the design equals a hand-made TVLQR
    swing = build_model("acrobot")
    q = np.c_[0.3 * np.sin(t[:200]), 0.2 * np.cos(t[:200])]
    nom = Nominal.build(t[:200], q, np.gradient(q, t[:200], axis=0), np.zeros((200, 1)))
    lqr = design_lqr(swing, nom, 1.0, 0.5)
    dyn = ConstrainedDynamics(swing)
    lins = [dyn.linearize(q[k], nom.v[k], nom.u[k], np.zeros(0, int)) for k in range(200)]
    S_hand = riccati_sweep(t[:200], [l.A for l in lins], [l.B for l in lins], np.eye(4),
                           [[0.5]], np.eye(4))
    assert np.abs(lqr.S - S_hand).max() < 1e-10 * np.abs(S_hand).max()


def test_pendulum_in_maximal_coordinates_matches_minimal_lqr():
    """Example 5.2.1: the pinned rod in (x, z, θ) with the pin as F(t) of (5.18)."""
    t = np.linspace(0.0, 2.0, 1601)
    theta, omega, u = pendulum_swing(t)
    q = np.array([maximal_of(a, w)[0] for a, w in zip(theta, omega)])
    v = np.array([maximal_of(a, w)[1] for a, w in zip(theta, omega)])
    maximal, minimal = pendulum_maximal_actuated(), pendulum_minimal()
    Qx = np.diag([5.0, 3.0, 2.0, 1.0, 0.5, 0.2])
    R = np.array([[0.05]])
    lqr = design_lqr(maximal, Nominal.build(t, q, v, u[:, None]), Qx, R, Qx)
    assert lqr.manifold_residual < 1e-8
    Ts = np.array([tangent_map(a, w) for a, w in zip(theta, omega)])
    Qm = np.array([T.T @ Qx @ T for T in Ts])
    dyn = ConstrainedDynamics(minimal)
    lins = [dyn.linearize([a], [w], [uk], np.zeros(0, int))
            for a, w, uk in zip(theta, omega, u)]
    Bm = np.array([l.B for l in lins])
    S_min = riccati_sweep(t, [l.A for l in lins], Bm, Qm, R, Qm[-1])
    S_red = np.array([T.T @ S @ T for T, S in zip(Ts, lqr.S)])
    assert np.abs(S_red - S_min).max() < 1e-4 * np.abs(S_min).max()
    K_red = np.array([K @ T for K, T in zip(lqr.K, Ts)])
    K_min = gains(Bm, R, S_min)
    assert np.abs(K_red - K_min).max() < 1e-4 * np.abs(K_min).max()
    # the maximal-coordinate linearization keeps the pin: F Tᵀ = 0 along the swing
    assert max(np.abs(F @ T).max() for F, T in zip(lqr.F[0], Ts)) < 1e-9


def test_nullspace_flow_regularization_against_drift():
    """A basis that starts 1e-3 off (5.14)–(5.15) stays off without regularization and is
    pulled back with it; on the exact basis both flows keep the identities."""
    t = np.linspace(0.0, 3.0, 301)
    Fs = np.array([rotation(tk, 4)[:, 2:].T for tk in t])
    P0 = rotation(0.0, 4)[:, :2].T + 1e-3 * np.random.default_rng(0).normal(size=(2, 4))
    P_free, _ = nullspace_flow(t, Fs, alpha=0.0, P0=P0)
    P_reg, _ = nullspace_flow(t, Fs, alpha=10.0, P0=P0)
    assert manifold_residual(P_free[-1:], Fs[-1:]) > 5e-4
    assert manifold_residual(P_reg[-1:], Fs[-1:]) < 1e-6
    assert manifold_residual(nullspace_flow(t, Fs, alpha=10.0)[0], Fs) < 1e-6


def test_rank_deficient_contacts_get_a_full_rank_basis():
    """Spring Flamingo standing on flat feet: 8 contact rows of rank 6."""
    system = build_model("spring-flamingo")
    dyn = ConstrainedDynamics(system)
    q = system.nominal_q
    from contactopt.control import ActiveSet
    active = ActiveSet.of(["left_toe", "left_heel", "right_toe", "right_heel"])
    assert len(active.rows(system)) == 8
    rows = dyn.rows_at(q, active)
    assert len(rows) == 6
    lin = dyn.linearize(q, np.zeros(system.nv), np.zeros(system.nu), rows)
    assert np.linalg.matrix_rank(lin.F) == 12


def _pendulum_nominal(t):
    theta, omega, u = pendulum_swing(t)
    q = np.array([maximal_of(a, w)[0] for a, w in zip(theta, omega)])
    v = np.array([maximal_of(a, w)[1] for a, w in zip(theta, omega)])
    return Nominal.build(t, q, v, u[:, None])


def test_end_layer_holds_the_left_limit_of_the_constrained_solution():
    """``end_layer = δ``: S on the last δ of a mode is S(t_N − δ) of the exact sweep. The
    reference is the same design on a grid that has a sample at t_N − δ; a heavy terminal
    weight and a cheap input make the boundary layer (S falls fast near t_N) real."""
    maximal = pendulum_maximal_actuated()
    Qx, R = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 1.0]), np.array([[1e-3]])
    Qf = np.diag([1.0, 1.0, 50.0, 1.0, 1.0, 400.0])
    t = np.linspace(0.0, 0.1, 21)                       # samples 5 ms apart
    delta = 5e-4
    exact = design_lqr(maximal, _pendulum_nominal(t), Qx, R, Qf)
    held = design_lqr(maximal, _pendulum_nominal(t), Qx, R, Qf, end_layer=delta)
    t_ref = np.linspace(0.0, 0.1, 201)                   # has t_N − δ = 0.0995
    ref = design_lqr(maximal, _pendulum_nominal(t_ref), Qx, R, Qf)
    k_ref = int(np.flatnonzero(np.isclose(t_ref, t[-1] - delta))[0])
    # the layer is there: the exact terminal value is far from its left limit
    assert np.abs(exact.S[-1] - ref.S[k_ref]).max() > 0.5 * np.abs(ref.S[k_ref]).max()
    assert np.abs(held.S[-1] - ref.S[k_ref]).max() < 1e-4 * np.abs(ref.S[k_ref]).max()
    np.testing.assert_array_equal(held.S[:-1], exact.S[:-1])      # only the layer changes
    np.testing.assert_allclose(held.K[-1], gains(held.B[-1:], R, held.S[-1:])[0])


def test_stiff_sweep_matches_the_closed_form():
    """Q = 100, R = 0.01 (5.4.1's weights) on a 20 ms grid, the stiff case the sweep's
    adaptive steps are for, against the LTI closed form: with S∞ the algebraic Riccati
    solution, A_c = A − GS∞ (G = BR⁻¹Bᵀ) and A_c X + XA_cᵀ = G, the difference
    Δ = S − S∞ at τ = T − t is Δ = Eᵀ[(Δ_T⁻¹ − X) + E X Eᵀ]⁻¹E with E = exp(A_c τ) (P = Δ⁻¹
    solves the linear dP/dτ = G − A_c P − P A_cᵀ; only decaying exponentials)."""
    rng = np.random.default_rng(3)
    n, m = 6, 2
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    Q, R = 100.0 * np.eye(n), 0.01 * np.eye(m)
    S_T = np.eye(n)
    t = np.arange(0.0, 1.0 + 1e-9, 0.02)
    S = riccati_sweep(t, np.broadcast_to(A, (len(t), n, n)),
                      np.broadcast_to(B, (len(t), n, m)), Q, R, S_T)
    S_inf = sla.solve_continuous_are(A, B, Q, R)
    G = B @ np.linalg.solve(R, B.T)
    A_c = A - G @ S_inf
    X = sla.solve_continuous_lyapunov(A_c, G)
    D_T_inv = np.linalg.inv(S_T - S_inf)
    worst = 0.0
    for k in range(len(t) - 1):
        E = sla.expm(A_c * (t[-1] - t[k]))
        exact = S_inf + E.T @ np.linalg.solve(D_T_inv - X + E @ X @ E.T, E)
        worst = max(worst, np.abs(S[k] - exact).max() / np.abs(exact).max())
    assert worst < 1e-6
