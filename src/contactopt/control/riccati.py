"""Riccati sweeps: time-varying LQR (5.12) and the equality-constrained LQR (5.13)–(5.17).

Everything here is linear algebra on sampled matrices; :mod:`contactopt.control.design`
produces the samples from a ContactSystem and a nominal trajectory.

- :func:`riccati_sweep` integrates the Riccati differential equation of (5.12),
  ``−Ṡ = Q + AᵀS + SA − S B R⁻¹ Bᵀ S``, backward between samples with SciPy's adaptive
  Dormand–Prince RK45 (A, B, Q linearly interpolated between samples; the step
  controlled by the local error, rtol 1e-8).
- :func:`nullspace_flow` integrates the ODE (5.16) for the orthonormal null-space basis
  P(t) of F(t): the solution with ṖPᵀ = 0 (no rotation inside the null space) is
  ``Ṗ = −P Ḟᵀ (F Fᵀ)⁻¹ F``; the regularization
  ``− α [P Fᵀ(F Fᵀ)⁻¹F + ½ (P Pᵀ − I) P]`` pulls P back onto (5.14)–(5.15) against drift.
- :func:`constrained_riccati` changes coordinates to y = P x (5.17), with
  ``Ā = Ṗ Pᵀ + P A Pᵀ``, ``B̄ = P B``, ``Q̄ = P Q Pᵀ``, sweeps, and maps back:
  ``S = Pᵀ S̄ P``, ``K = R⁻¹ Bᵀ S``.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from ..errors import DimensionError, SolveError


def _stack(value, n_samples: int, shape, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == tuple(shape):
        return np.broadcast_to(arr, (n_samples, *shape))
    if arr.shape == (n_samples, *shape):
        return arr
    raise DimensionError(f"{name} must have shape {tuple(shape)} or "
                         f"{(n_samples, *shape)}, got {arr.shape}")


def riccati_sweep(t, A, B, Q, R, S_final, *, substeps: int = 1,
                  rtol: float = 1e-8) -> np.ndarray:
    """S at every sample of the finite-horizon LQR (5.12), integrated backward.

    ``A`` (N × n × n), ``B`` (N × n × m) and optionally ``Q`` (n × n or N × n × n) are
    samples at times ``t``; between samples they are linearly interpolated. Each interval
    is integrated by adaptive RK45 (``scipy.integrate.solve_ivp``) to relative tolerance
    ``rtol`` (absolute: ``rtol`` × √(S_ii S_jj) for entry (i, j), from S at the
    interval's end), with steps of at most 1/``substeps`` of the interval.

    Why adaptive: the equation is stiff for stiff weights, and the fixed RK4 this
    replaced sized its sub-steps by h·‖A − B R⁻¹BᵀS‖∞ ≤ 1, a bound far above the step
    stability needs (measured on biped3d-tracked's six sweeps: 178,202 sub-steps, 44 s;
    adaptive RK45 1.2 s, S within 1.1e-6 of the old result relative to max |S| and the
    gains within 2.7e-5; bench/riccati.py)."""
    t = np.asarray(t, float)
    N = len(t)
    A = np.asarray(A, float)
    n = A.shape[-1]
    if n == 0:                       # every state direction is constrained: nothing to do
        return np.zeros((N, 0, 0))
    B = np.asarray(B, float).reshape(N, n, -1)
    Q = _stack(Q, N, (n, n), "Q")
    R = np.atleast_2d(np.asarray(R, float))
    Rinv = np.linalg.inv(R) if R.size else R
    S = np.zeros((N, n, n))
    S[-1] = 0.5 * (S_final + np.transpose(S_final))
    for k in range(N - 2, -1, -1):
        h = t[k + 1] - t[k]
        if h < 0:
            raise DimensionError(f"sample times must be nondecreasing (t[{k}] > t[{k + 1}])")
        S[k] = S[k + 1] if h == 0 else _sweep_interval(
            t[k], h, (A[k], A[k + 1]), (B[k], B[k + 1]), (Q[k], Q[k + 1]), Rinv, S[k + 1],
            max_step=h / max(substeps, 1), rtol=rtol)
        if not np.all(np.isfinite(S[k])):
            raise SolveError(f"the Riccati sweep diverged between t = {t[k]:.6g} and "
                             f"{t[k + 1]:.6g} s; refine the samples or lower rtol",
                             status="diverged", last_iterate=S[k + 1:].copy())
    return S


def _sweep_interval(t0, h, A, B, Q, Rinv, S_end, *, max_step, rtol):
    """S at t0 from S_end at t0 + h; A, B, Q: (value at t0, value at t0 + h)."""
    n = S_end.shape[0]
    dA, dB, dQ = A[1] - A[0], B[1] - B[0], Q[1] - Q[0]
    controlled = B[0].shape[-1] > 0

    def minus_sdot(tau, y):
        w = (tau - t0) / h
        a, q, Sk = A[0] + w * dA, Q[0] + w * dQ, y.reshape(n, n)
        out = q + a.T @ Sk + Sk @ a
        if controlled:
            SB = Sk @ (B[0] + w * dB)
            out -= SB @ Rinv @ SB.T
        return -out.ravel()

    # entry (i, j) measured against √(S_ii S_jj), its natural scale in a positive
    # semidefinite S: with one absolute tolerance for all, the small entries of badly
    # scaled states (mixed units) lost every digit, S turned indefinite and the Riccati
    # equation escaped in finite time (measured: bench/riccati.py's rescaled case)
    d = np.abs(np.diag(S_end))
    d = np.maximum(d, 1e-6 * (1.0 + d.max()))
    atol = rtol * np.sqrt(np.outer(d, d)).ravel()
    sol = solve_ivp(minus_sdot, (t0 + h, t0), S_end.ravel(), method="RK45", rtol=rtol,
                    atol=atol, max_step=max_step)
    if sol.status != 0:
        return np.full((n, n), np.nan)
    Sk = sol.y[:, -1].reshape(n, n)
    return 0.5 * (Sk + Sk.T)


def gains(B, R, S) -> np.ndarray:
    """K = R⁻¹ Bᵀ S at every sample (u = u₀ − K x̃)."""
    R = np.atleast_2d(np.asarray(R, float))
    if R.size == 0:
        return np.zeros((len(S), 0, S.shape[-1]))
    return np.linalg.solve(R, np.transpose(B, (0, 2, 1)) @ S)


def nullspace_basis(F: np.ndarray, n: int) -> np.ndarray:
    """An orthonormal basis P of the null space of F (rows of P), (5.14)–(5.15)."""
    if F.shape[0] == 0:
        return np.eye(n)
    return sla.null_space(F).T


def _flow_rhs(P, F, Fdot, alpha):
    if F.shape[0] == 0:
        return np.zeros_like(P)
    G = np.linalg.solve(F @ F.T, F)          # (F Fᵀ)⁻¹ F
    return -P @ Fdot.T @ G - alpha * (P @ F.T @ G + 0.5 * (P @ P.T - np.eye(len(P))) @ P)


def nullspace_flow(t, F, *, alpha: float = 10.0, P0=None) -> tuple[np.ndarray, np.ndarray]:
    """P(t) and Ṗ(t) at the samples by RK4 on the ODE (5.16), F linear between samples.

    ``F`` is N × k × n with k constant (full row rank). ``P0`` defaults to an orthonormal
    basis of null(F(t₀)). Ṗ at a sample uses the central difference of F there."""
    t = np.asarray(t, float)
    F = np.asarray(F, float)
    N, k, n = F.shape
    P = np.zeros((N, n - k, n))
    P[0] = nullspace_basis(F[0], n) if P0 is None else P0
    for i in range(N - 1):
        h = t[i + 1] - t[i]
        Fd = (F[i + 1] - F[i]) / h if h > 0 else np.zeros_like(F[i])
        Fm = 0.5 * (F[i] + F[i + 1])
        Pi = P[i]
        k1 = _flow_rhs(Pi, F[i], Fd, alpha)
        k2 = _flow_rhs(Pi + 0.5 * h * k1, Fm, Fd, alpha)
        k3 = _flow_rhs(Pi + 0.5 * h * k2, Fm, Fd, alpha)
        k4 = _flow_rhs(Pi + h * k3, F[i + 1], Fd, alpha)
        P[i + 1] = Pi + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    Pdot = np.zeros_like(P)
    for i in range(N):
        lo, hi = max(i - 1, 0), min(i + 1, N - 1)
        dt = t[hi] - t[lo]
        Fd = (F[hi] - F[lo]) / dt if dt > 0 else np.zeros_like(F[i])
        Pdot[i] = _flow_rhs(P[i], F[i], Fd, alpha)
    return P, Pdot


def manifold_residual(P, F) -> float:
    """max over samples of ‖P Pᵀ − I‖ and ‖P Fᵀ‖: the drift from (5.14)–(5.15)."""
    worst = 0.0
    for Pk, Fk in zip(P, F):
        worst = max(worst, np.abs(Pk @ Pk.T - np.eye(len(Pk))).max(initial=0.0))
        if Fk.size and Pk.size:
            worst = max(worst, np.abs(Pk @ Fk.T).max())
    return float(worst)


def constrained_riccati(t, A, B, F, Q, R, S_final, *, alpha: float = 10.0,
                        substeps: int = 1, P0=None):
    """The equality-constrained LQR (5.13)–(5.17) on one mode: returns (S, P, Pdot).

    ``S`` (N × n × n) is the cost-to-go in the original coordinates, ``Pᵀ S̄ P``; the
    terminal value ``S_final`` is in the original coordinates and restricted to the
    manifold at t_N. With no constraints (k = 0) this is :func:`riccati_sweep`."""
    t = np.asarray(t, float)
    A = np.asarray(A, float)
    N, n, _ = A.shape
    B = np.asarray(B, float).reshape(N, n, -1)
    Q = _stack(Q, N, (n, n), "Q")
    F = np.asarray(F, float).reshape(N, -1, n)
    if F.shape[1] == 0:
        P = np.broadcast_to(np.eye(n), (N, n, n)).copy()
        return riccati_sweep(t, A, B, Q, R, S_final, substeps=substeps), P, np.zeros_like(P)
    P, Pdot = nullspace_flow(t, F, alpha=alpha, P0=P0)
    PT = np.transpose(P, (0, 2, 1))
    A_bar = Pdot @ PT + P @ A @ PT
    B_bar = P @ B
    Q_bar = P @ Q @ PT
    S_bar_final = P[-1] @ S_final @ P[-1].T
    S_bar = riccati_sweep(t, A_bar, B_bar, Q_bar, R, S_bar_final, substeps=substeps)
    return PT @ S_bar @ P, P, Pdot
