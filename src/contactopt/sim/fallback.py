"""Projected Gauss–Seidel on the contact impulses: the fallback when Lemke fails.

The Stewart–Trinkle LCP (3.10)–(3.13) has zero diagonal entries (the γ rows), so plain
PGS does not apply to it. This fallback works in contact coordinates instead:
``y = [λ_N, λ_T]`` with ``λ_T`` in J_T's tangent coordinates, the Delassus matrix
``W = J A`` and the free contact velocity ``b``. A sweep projects each λ_N onto ``≥ 0``
and each contact's λ_T onto its friction cone ``‖λ_T‖ ≤ μ λ_N`` (the exact cone, an
interval in the plane, a disk in 3D: the fallback does not use the polyhedral
approximation). Its fixed points satisfy Signorini's condition and Coulomb's law with
maximal dissipation in each contact. The step is accepted only when the normal
complementarity residual is below tolerance; otherwise a SolveError carries the iterate.
"""
from __future__ import annotations

import numpy as np

from ..errors import SolveError
from .contact_lcp import ContactLayout


def _reduction(layout: ContactLayout) -> np.ndarray:
    """R (m + n_t × m + n_d): contact coordinates from D coordinates, J_T v = G J_D v."""
    D = layout.D
    G = np.linalg.solve(D @ D.T, D)            # (DDᵀ)⁻¹ D: 1 × 2 planar, 2 × d in 3D
    k = D.shape[0]
    R = np.zeros((layout.m + k * layout.nf, layout.nc))
    R[:layout.m, :layout.m] = np.eye(layout.m)
    for c in range(layout.nf):
        R[layout.m + c * k: layout.m + (c + 1) * k,
          layout.m + c * layout.d: layout.m + (c + 1) * layout.d] = G
    return R


def pgs_contact(M: np.ndarray, b: np.ndarray, layout: ContactLayout, mu: np.ndarray, *,
                max_sweeps: int = 500, tol: float = 1e-7) -> np.ndarray:
    """Contact impulses in D coordinates (``z[:nc]`` of the LCP) by projected Gauss–Seidel.

    ``M`` and ``b`` are the step's LCP data (only the W block and the velocity rows are
    used); ``mu`` holds each unilateral constraint's friction coefficient.
    """
    m, nc, k = layout.m, layout.nc, layout.D.shape[0]
    R = _reduction(layout)
    # y-coordinates: velocities R (W x + b); impulses x = Rᵀ-like lift (see _lift)
    lift = _lift(layout)
    W = R @ M[:nc, :nc] @ lift
    c = R @ b[:nc]
    y = np.zeros(W.shape[0])
    blocks = [slice(m + j * k, m + (j + 1) * k) for j in range(layout.nf)]
    res = np.inf
    for _ in range(max_sweeps):
        y_old = y.copy()
        for i in range(m):
            if W[i, i] > 0:
                y[i] = max(0.0, y[i] - (W[i] @ y + c[i]) / W[i, i])
        for j, blk in enumerate(blocks):
            Wb = W[blk, blk]
            t = y[blk] - np.linalg.solve(Wb, W[blk] @ y + c[blk])
            bound = mu[layout.friction[j]] * y[layout.friction[j]]
            norm = np.linalg.norm(t)
            y[blk] = t if norm <= bound else t * (bound / norm if norm > 0 else 0.0)
        w = W @ y + c
        res = max(float(np.max(-w[:m], initial=0.0)),
                  float(np.max(np.abs(w[:m] * y[:m]), initial=0.0)))
        if np.max(np.abs(y - y_old), initial=0.0) <= tol * (1 + np.abs(y).max()) and res <= tol:
            return lift @ y
    raise SolveError(f"the projected Gauss–Seidel fallback did not converge in {max_sweeps} "
                     f"sweeps (normal complementarity residual {res:.2e})",
                     status="pgs_iteration_limit", last_iterate=lift @ y, problem=(M, b))


def _lift(layout: ContactLayout) -> np.ndarray:
    """L (m + n_d × m + n_t): D coordinates λ_D = Dᵀ(DDᵀ)⁻¹ λ_T, so D λ_D = λ_T."""
    D = layout.D
    P = D.T @ np.linalg.inv(D @ D.T)
    k = D.shape[0]
    L = np.zeros((layout.nc, layout.m + k * layout.nf))
    L[:layout.m, :layout.m] = np.eye(layout.m)
    for c in range(layout.nf):
        L[layout.m + c * layout.d: layout.m + (c + 1) * layout.d,
          layout.m + c * k: layout.m + (c + 1) * k] = P
    return L
