"""Small polynomial algebra for the polynomial form (6.2.5): reduction modulo
s² + c² = 1, truncation to a total degree, determinant and adjugate of a polynomial
matrix (H⁻¹ = adj H / det H, with det H > 0 because H is positive definite)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ...sos import Poly
from ...sos.polynomial import variable


def reduce_trig(p: Poly, pairs: Sequence[tuple[str, str]]) -> Poly:
    """The representative of ``p`` modulo s² + c² − 1 with degree at most 1 in each s:
    s^(2k+r) → s^r (1 − c²)^k. Equal polynomials on the circle get equal forms."""
    for s, c in pairs:
        if s not in p.vars or p.degree_in(s) < 2:
            continue
        j = p.vars.index(s)
        e = p.exps[:, j]
        half, rest = e // 2, e % 2
        exps = p.exps.copy()
        exps[:, j] = rest
        one_minus = 1.0 - variable(c, p.vars) ** 2
        total = Poly.constant(0.0, p.vars)
        for k in np.unique(half):
            rows = np.flatnonzero(half == k)
            part = Poly(p.vars, exps[rows], p.const[rows],
                        None if p.lin is None else p.lin[rows])
            total = total + part * (one_minus ** int(k))
        p = total.with_vars(p.vars)
    return p


def truncate(p: Poly, degree: int) -> Poly:
    """The terms of ``p`` of total degree at most ``degree``."""
    if p.nterms == 0:
        return p
    rows = np.flatnonzero(p.exps.sum(axis=1) <= degree)
    return Poly(p.vars, p.exps[rows], p.const[rows], None if p.lin is None else p.lin[rows])


def determinant(M: np.ndarray, pairs) -> Poly:
    """det of a square object array of polynomials (Laplace expansion; n ≤ 4 in practice)."""
    n = M.shape[0]
    if n == 1:
        return M[0, 0]
    total = Poly.constant(0.0)
    for j in range(n):
        minor = np.delete(np.delete(M, 0, axis=0), j, axis=1)
        term = M[0, j] * determinant(minor, pairs)
        total = total + (term if j % 2 == 0 else -term)
    return reduce_trig(total, pairs)


def adjugate(M: np.ndarray, pairs) -> tuple[Poly, np.ndarray]:
    """(det M, adj M) with M⁻¹ = adj M / det M."""
    n = M.shape[0]
    det = determinant(M, pairs)
    adj = np.empty((n, n), dtype=object)
    for i in range(n):
        for j in range(n):
            if n == 1:
                cof = Poly.constant(1.0)
            else:
                minor = np.delete(np.delete(M, j, axis=0), i, axis=1)
                cof = determinant(minor, pairs)
            adj[i, j] = cof if (i + j) % 2 == 0 else -cof
    return det, adj


def clean(p: Poly, tol: float = 1e-11) -> Poly:
    """Drop coefficients below ``tol`` times the largest (round-off of the form, which
    would otherwise leave e.g. a 1e-16 linear term that no certificate can dominate).
    Decision-variable coefficients are cleaned entry by entry the same way."""
    if p.nterms == 0:
        return p
    const = np.where(np.abs(p.const) > tol * max(float(np.abs(p.const).max()), 1.0),
                     p.const, 0.0)
    lin = p.lin
    if lin is not None:
        lin = lin.tocsr(copy=True)
        if lin.nnz:
            lin.data[np.abs(lin.data) <= tol * float(np.abs(lin.data).max())] = 0.0
            lin.eliminate_zeros()
    return Poly(p.vars, p.exps, const, lin)
