"""Monomial bases: exponent matrices, Gram pair products and Newton-polytope reduction.

A monomial basis is an integer matrix with one row per monomial and one column per
indeterminate. The Gram form p = m(x)ᵀ Q m(x) of (3.25) is linear in Q: the coefficient of
x^α is the sum of Q_ij over the pairs with m_i + m_j = α (off-diagonal pairs counted
twice). :func:`gram_pairs` computes that map once per basis.

The Newton polytope reduction keeps only the monomials m with 2m in the convex hull of
the support of p (Reznick's theorem: no other monomial can appear in an SOS
decomposition of p), followed by the diagonal-consistency pruning: a monomial m whose
square 2m is neither in the support of p nor a cross product m_i + m_j of two other
basis monomials must have a zero row in Q and is dropped.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations_with_replacement

import numpy as np
from scipy.optimize import linprog

from ..errors import DimensionError


@lru_cache(maxsize=256)
def monomials_of_degree(n: int, degree: int) -> np.ndarray:
    """All exponent rows in ``n`` variables of total degree exactly ``degree`` (cached,
    read-only)."""
    if n == 0 or degree == 0:
        out = np.zeros((1 if degree == 0 else 0, n), dtype=np.int64)
    else:
        combos = np.array(list(combinations_with_replacement(range(n), degree)),
                          dtype=np.int64).reshape(-1, degree)
        out = np.zeros((combos.shape[0], n), dtype=np.int64)
        np.add.at(out, (np.repeat(np.arange(combos.shape[0]), degree), combos.ravel()), 1)
    out.setflags(write=False)
    return out


def monomial_basis(n: int, max_degree: int, min_degree: int = 0) -> np.ndarray:
    """All monomials in ``n`` variables with ``min_degree <= degree <= max_degree``,
    ordered by degree then lexicographically descending (graded order)."""
    if max_degree < 0 or min_degree < 0:
        raise DimensionError(f"monomial degrees must be >= 0, got [{min_degree}, {max_degree}]")
    blocks = [monomials_of_degree(n, d) for d in range(min_degree, max_degree + 1)]
    if not blocks:
        return np.zeros((0, n), dtype=np.int64)
    return np.vstack(blocks)


def unique_rows(exps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique exponent rows (lexicographically sorted) and the inverse index."""
    if exps.shape[0] == 0:
        return exps, np.zeros(0, dtype=np.int64)
    if exps.shape[1] == 0:
        return exps[:1], np.zeros(exps.shape[0], dtype=np.int64)
    base = int(exps.max()) + 1
    if base ** exps.shape[1] < 2 ** 62:
        # mixed-radix keys, first column most significant: sorted keys = lexicographic rows
        weights = base ** np.arange(exps.shape[1] - 1, -1, -1, dtype=np.int64)
        keys, first, inverse = np.unique(exps @ weights, return_index=True,
                                         return_inverse=True)
        return exps[first], inverse.reshape(-1)
    uniq, inverse = np.unique(exps, axis=0, return_inverse=True)
    return uniq, inverse.reshape(-1)


def row_lookup(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Index of each of ``rows`` in the sorted unique ``table`` (-1 when absent)."""
    if rows.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    if table.shape[0] == 0:
        return -np.ones(rows.shape[0], dtype=np.int64)
    both, inverse = unique_rows(np.vstack([table, rows]))
    pos = -np.ones(both.shape[0], dtype=np.int64)
    pos[inverse[: table.shape[0]]] = np.arange(table.shape[0])
    return pos[inverse[table.shape[0]:]]


@dataclass(frozen=True)
class GramMap:
    """The linear map Q ↦ coefficients of m(x)ᵀ Q m(x) (3.25) for one basis.

    ``monomials`` are the distinct products m_i + m_j; pair ``k`` (entry ``(rows[k],
    cols[k])`` with rows ≤ cols, in column-major upper-triangle order) contributes
    ``weights[k]`` (1 on the diagonal, 2 off it) to monomial ``target[k]``.
    """

    basis: np.ndarray
    monomials: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    target: np.ndarray
    weights: np.ndarray

    @property
    def size(self) -> int:
        """Number of monomials in the Gram basis."""
        return self.basis.shape[0]


def triu_indices_colmajor(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each upper-triangle entry, column by column: (0,0),(0,1),(1,1),..."""
    cols = np.repeat(np.arange(n), np.arange(1, n + 1))
    rows = np.concatenate([np.arange(j + 1) for j in range(n)]) if n else np.zeros(0, int)
    return rows.astype(np.int64), cols.astype(np.int64)


def gram_pairs(basis: np.ndarray) -> GramMap:
    """Build the :class:`GramMap` of ``basis`` (vectorized over all pairs i ≤ j)."""
    n = basis.shape[0]
    rows, cols = triu_indices_colmajor(n)
    sums = basis[rows] + basis[cols]
    monos, target = unique_rows(sums)
    weights = np.where(rows == cols, 1.0, 2.0)
    return GramMap(basis, monos, rows, cols, target, weights)


def _in_hull(points: np.ndarray, query: np.ndarray) -> bool:
    """Whether ``query`` is a convex combination of ``points`` (a small LP)."""
    k = points.shape[0]
    a_eq = np.vstack([points.T.astype(float), np.ones((1, k))])
    b_eq = np.concatenate([query.astype(float), [1.0]])
    res = linprog(np.zeros(k), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    return res.status == 0


def newton_basis(support: np.ndarray) -> np.ndarray:
    """Gram basis for a polynomial with exponent rows ``support`` (Newton polytope).

    Candidates are the monomials of degree between ⌈min deg/2⌉ and ⌊max deg/2⌋ whose
    exponents lie within half the coordinate ranges of the support; each is then kept
    only if twice it lies in the convex hull of the support, and finally the
    diagonal-consistency pruning removes monomials that cannot carry a nonzero square.
    """
    n = support.shape[1]
    if support.shape[0] == 0:
        return np.zeros((0, n), dtype=np.int64)
    degs = support.sum(axis=1)
    lo_deg, hi_deg = int(np.ceil(degs.min() / 2)), int(degs.max() // 2)
    cand = monomial_basis(n, hi_deg, lo_deg)
    lo = np.ceil(support.min(axis=0) / 2)
    hi = np.floor(support.max(axis=0) / 2)
    cand = cand[np.all((cand >= lo) & (cand <= hi), axis=1)]
    cand = cand[_hull_filter(support, cand)]
    return _diagonal_prune(support, cand)


def _hull_filter(support: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """Mask of candidates m with 2m in conv(support); LPs only where cheap tests fail."""
    keep = np.zeros(cand.shape[0], dtype=bool)
    doubled = 2 * cand
    in_support = row_lookup(unique_rows(support)[0], doubled) >= 0
    keep |= in_support
    n = support.shape[1]
    degs = support.sum(axis=1)
    dmax = int(degs.max())
    # when the support holds 0 and every dmax·e_i, its hull is the whole simplex
    corners = np.vstack([np.zeros((1, n), dtype=np.int64), dmax * np.eye(n, dtype=np.int64)])
    if np.all(row_lookup(unique_rows(support)[0], corners) >= 0):
        keep |= doubled.sum(axis=1) <= dmax
    for i in np.flatnonzero(~keep):
        keep[i] = _in_hull(support, doubled[i])
    return keep


def _diagonal_prune(support: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Drop monomials whose square is neither in the support nor a cross term."""
    supp = unique_rows(support)[0]
    while basis.shape[0] > 0:
        squares = 2 * basis
        ok = row_lookup(supp, squares) >= 0
        if np.all(ok):
            return basis
        n = basis.shape[0]
        i, j = np.triu_indices(n, 1)
        cross = unique_rows(basis[i] + basis[j])[0]
        ok |= row_lookup(cross, squares) >= 0
        if np.all(ok):
            return basis
        basis = basis[ok]
    return basis


def sign_symmetry_classes(support: np.ndarray, basis: np.ndarray) -> list[np.ndarray]:
    """Split a Gram basis into blocks by sign symmetry (exact, no conservatism).

    Let H be the GF(2) span of the support's exponent parities. p is invariant under every
    sign change x → s∘x with s^α = 1 on its support; averaging any Gram matrix of p over
    that group keeps it PSD and zeroes Q_ij unless parity(m_i) + parity(m_j) ∈ H. So Q can
    be taken block diagonal, one block per coset of H (monomials with equal parity
    remainder modulo H). Returns the index arrays of the blocks, largest first."""
    if basis.shape[0] == 0:
        return []
    rows = _gf2_row_basis(support % 2)
    keys = basis % 2
    for row in rows:
        pivot = int(np.flatnonzero(row)[0])
        flip = keys[:, pivot] == 1
        keys[flip] ^= row
    _, inverse = unique_rows(keys)
    blocks = [np.flatnonzero(inverse == k) for k in range(int(inverse.max()) + 1)]
    return sorted(blocks, key=lambda b: (-b.size, int(b[0])))


def _gf2_row_basis(vectors: np.ndarray) -> list[np.ndarray]:
    """A row-echelon basis of the GF(2) span of ``vectors`` (pivots distinct)."""
    basis: list[np.ndarray] = []
    for v in unique_rows(vectors.astype(np.int64))[0]:
        v = v.copy()
        for row in basis:
            pivot = int(np.flatnonzero(row)[0])
            if v[pivot]:
                v ^= row
        if np.any(v):
            pivot = int(np.flatnonzero(v)[0])
            for k, row in enumerate(basis):     # keep the basis reduced at the new pivot
                if row[pivot]:
                    basis[k] = row ^ v
            basis.append(v)
    return basis
