"""Riccati sweeps: time-varying LQR (5.12) and the equality-constrained LQR (5.13)–(5.17).

Everything here is linear algebra on sampled matrices; :mod:`contactopt.control.design`
produces the samples from a ContactSystem and a nominal trajectory.

- :func:`riccati_sweep` integrates the Riccati differential equation of (5.12),
  ``−Ṡ = Q + AᵀS + SA − S B R⁻¹ Bᵀ S``, backward with classical RK4 on the sample grid
  (A, B, Q linearly interpolated between samples; sub-steps chosen from the
  stiffness ‖A − B R⁻¹BᵀS‖ of each interval).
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

from ..errors import DimensionError, SolveError


def _stack(value, n_samples: int, shape, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == tuple(shape):
        return np.broadcast_to(arr, (n_samples, *shape))
    if arr.shape == (n_samples, *shape):
        return arr
    raise DimensionError(f"{name} must have shape {tuple(shape)} or "
                         f"{(n_samples, *shape)}, got {arr.shape}")


def riccati_sweep(t, A, B, Q, R, S_final, *, substeps: int = 1) -> np.ndarray:
    """S at every sample of the finite-horizon LQR (5.12), integrated backward (RK4).

    ``A`` (N × n × n), ``B`` (N × n × m) and optionally ``Q`` (n × n or N × n × n) are
    samples at times ``t``; between samples they are linearly interpolated."""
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
    if n == 0:
        return S

    def rhs(Sk, a, b, q):
        SB = Sk @ b
        return q + a.T @ Sk + Sk @ a - SB @ Rinv @ SB.T

    for k in range(N - 2, -1, -1):
        h_total = t[k + 1] - t[k]
        if h_total < 0:
            raise DimensionError(f"sample times must be nondecreasing (t[{k}] > t[{k + 1}])")
        Sk = S[k + 1]
        # sub-steps: at least ``substeps``, and enough that h·‖A − B R⁻¹BᵀS‖ ≤ 1 (RK4 is
        # stable to about 2.8): the Riccati equation of stiff weights is stiff
        a_cl = A[k + 1] - B[k + 1] @ Rinv @ (B[k + 1].T @ Sk) if B.shape[-1] else A[k + 1]
        stiff = max(np.abs(a_cl).sum(axis=1).max(), np.abs(A[k]).sum(axis=1).max())
        n_sub = max(substeps, int(np.ceil(h_total * stiff)))
        h = h_total / n_sub
        for j in range(n_sub):
            s1 = 1.0 - j / n_sub              # interpolation weight on sample k + 1
            s2 = 1.0 - (j + 0.5) / n_sub
            s3 = 1.0 - (j + 1.0) / n_sub
            mats = [(w * A[k + 1] + (1 - w) * A[k], w * B[k + 1] + (1 - w) * B[k],
                     w * Q[k + 1] + (1 - w) * Q[k]) for w in (s1, s2, s3)]
            k1 = rhs(Sk, *mats[0])
            k2 = rhs(Sk + 0.5 * h * k1, *mats[1])
            k3 = rhs(Sk + 0.5 * h * k2, *mats[1])
            k4 = rhs(Sk + h * k3, *mats[2])
            Sk = Sk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            Sk = 0.5 * (Sk + Sk.T)
        if not np.all(np.isfinite(Sk)):
            raise SolveError(f"the Riccati sweep diverged between t = {t[k]:.6g} and "
                             f"{t[k + 1]:.6g} s; raise substeps or refine the samples",
                             status="diverged", last_iterate=S[k + 1:].copy())
        S[k] = Sk
    return S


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
