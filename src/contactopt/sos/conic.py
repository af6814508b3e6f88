"""Transcription of an :class:`SosProgram` to sparse conic form (SOS → SDP).

The conic problem is  minimize qᵀz  subject to  A z + s = b,  s ∈ K,  with K the product
of a zero cone (coefficient identities p = m(x)ᵀ Q m(x) of (3.25), equalities, SDSOS
balance rows), a nonnegative orthant (scalar inequalities, DSOS rows) and PSD cones
(3.26) in scaled upper-triangle form (column by column, off-diagonals times √2: the
convention of Clarabel's PSDTriangleConeT). Rows are assembled as whole sparse blocks
per constraint; no scalar-by-scalar modelling layer is involved (DESIGN.md).

DSOS: Q_ii ≥ Σ_j t_ij, −t_ij ≤ Q_ij ≤ t_ij. SDSOS: Q = Σ_{i<j} M^{ij} with each 2 × 2
block M^{ij} PSD. Both add auxiliary variables after the program's own.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .handles import GramHandle, SosKind
from .monomials import triu_indices_colmajor, unique_rows
from .polynomial import Poly

SQRT2 = np.sqrt(2.0)


@dataclass(frozen=True)
class ConicProblem:
    """minimize qᵀz + offset s.t. A z + s = b, s ∈ zero^n_zero × R+^n_nonneg × PSD(sizes)."""

    q: np.ndarray
    offset: float
    A: sp.csc_matrix
    b: np.ndarray
    n_zero: int
    n_nonneg: int
    psd_sizes: tuple
    n_program: int          # the first n_program variables are the program's own
    sense_max: bool
    rows: dict = field(default_factory=dict)   # constraint name -> (first row, stop row)
    row_monomials: dict = field(default_factory=dict)   # name -> exponents of its rows

    @property
    def n(self) -> int:
        """Number of conic variables."""
        return self.A.shape[1]

    @property
    def m(self) -> int:
        """Number of conic constraint rows."""
        return self.A.shape[0]


class _Rows:
    """Accumulates blocks of rows (sparse over variables) and right-hand sides."""

    def __init__(self):
        self.blocks: list[sp.spmatrix] = []
        self.rhs: list[np.ndarray] = []

    def add(self, a: sp.spmatrix, b: np.ndarray) -> None:
        if a.shape[0]:
            self.blocks.append(sp.coo_matrix(a))
            self.rhs.append(np.asarray(b, dtype=float).reshape(-1))

    def add_coo(self, rows, cols, vals, n_rows: int, b) -> None:
        cols = np.asarray(cols, dtype=np.int64)
        width = int(cols.max()) + 1 if cols.size else 0
        self.add(sp.coo_matrix((vals, (rows, cols)), shape=(n_rows, width)), b)

    @property
    def count(self) -> int:
        return sum(r.size for r in self.rhs)

    def stack(self, n: int) -> tuple[sp.coo_matrix, np.ndarray]:
        """One COO matrix of all blocks (rows offset block by block), and the rhs."""
        if not self.blocks:
            return sp.coo_matrix((0, n)), np.zeros(0)
        offsets = np.cumsum([0] + [m.shape[0] for m in self.blocks])
        rows = np.concatenate([m.row + off for m, off in zip(self.blocks, offsets)])
        cols = np.concatenate([m.col for m in self.blocks])
        vals = np.concatenate([m.data for m in self.blocks])
        return sp.coo_matrix((vals, (rows, cols)), shape=(int(offsets[-1]), n)), \
            np.concatenate(self.rhs)


def _add_affine_zero(rows: _Rows, expr: Poly) -> None:
    """Rows 'coefficient(expr) = 0': lin z + const = 0, i.e. A = lin, b = −const."""
    if expr.nterms == 0:
        return
    lin = expr.lin if expr.lin is not None else sp.csr_matrix((expr.nterms, 0))
    rows.add(lin, -expr.const)


def _add_gram_identity(zero: _Rows, con) -> np.ndarray:
    """Rows 'coefficients of identity − Σ_blocks m_bᵀ Q_b m_b = 0' (3.25), one per monomial,
    assembled in one pass: a single sort of all monomials, then COO triplets."""
    ident = con.identity()
    pair_exps, pair_cols, pair_vals = [], [], []
    for gram in con.grams:
        rows, cols = triu_indices_colmajor(gram.size)
        pair_exps.append(gram.basis[rows] + gram.basis[cols])
        pair_cols.append(gram.start + np.arange(rows.size))
        pair_vals.append(np.where(rows == cols, -1.0, -2.0))
    exps = np.vstack([ident.exps] + pair_exps)
    if exps.shape[0] == 0:
        return exps
    monos, inverse = unique_rows(exps)
    m0 = ident.nterms
    row_ident, row_pair = inverse[:m0], inverse[m0:]
    b = -np.bincount(row_ident, weights=ident.const, minlength=monos.shape[0])
    r, c, v = [row_pair], [np.concatenate(pair_cols) if pair_cols else np.zeros(0, int)], \
        [np.concatenate(pair_vals) if pair_vals else np.zeros(0)]
    if ident.lin is not None:
        lin = ident.lin.tocoo()
        r.append(row_ident[lin.row])
        c.append(lin.col)
        v.append(lin.data)
    zero.add_coo(np.concatenate(r), np.concatenate(c).astype(np.int64), np.concatenate(v),
                 monos.shape[0], b)
    return monos


def transcribe(program) -> ConicProblem:
    """Build the :class:`ConicProblem` of ``program``."""
    zero, nonneg, psd = _Rows(), _Rows(), _Rows()
    psd_sizes: list[int] = []
    n_aux = [program.ndecision]     # next free auxiliary column

    def new_aux(count: int) -> np.ndarray:
        idx = n_aux[0] + np.arange(count)
        n_aux[0] += count
        return idx

    rows, monomials = {}, {}
    for con in program.sos_constraints:
        start = zero.count
        monomials[con.name] = _add_gram_identity(zero, con)
        rows[con.name] = (start, zero.count)
    for eq in program.equalities:
        start = zero.count
        _add_affine_zero(zero, eq.expr)
        rows[eq.name], monomials[eq.name] = (start, zero.count), eq.expr.exps
    ineq_rows = {}
    for ineq in program.inequalities:
        e = ineq.expr
        ineq_rows[ineq.name] = (nonneg.count, nonneg.count + (1 if e.nterms else 0))
        if e.nterms:
            lin = e.lin if e.lin is not None else sp.csr_matrix((1, 0))
            nonneg.add(-lin, e.const)
    for gram in program.grams:
        if gram.size == 0:
            continue
        if gram.kind is SosKind.SOS:
            _add_psd(psd, gram)
            psd_sizes.append(gram.size)
        elif gram.kind is SosKind.DSOS:
            _add_dsos(nonneg, gram, new_aux)
        else:
            _add_sdsos(zero, nonneg, psd, psd_sizes, gram, new_aux)

    n = n_aux[0]
    a_z, b_z = zero.stack(n)
    a_l, b_l = nonneg.stack(n)
    a_s, b_s = psd.stack(n)
    A = sp.coo_matrix((np.concatenate([a_z.data, a_l.data, a_s.data]),
                       (np.concatenate([a_z.row, a_l.row + a_z.shape[0],
                                        a_s.row + a_z.shape[0] + a_l.shape[0]]),
                        np.concatenate([a_z.col, a_l.col, a_s.col]))),
                      shape=(a_z.shape[0] + a_l.shape[0] + a_s.shape[0], n)).tocsc()
    b = np.concatenate([b_z, b_l, b_s])
    q = np.zeros(n)
    obj = program.objective
    offset = float(obj.const.sum()) if obj.nterms else 0.0
    if obj.lin is not None:
        q[: obj.lin.shape[1]] = np.asarray(obj.lin.sum(axis=0)).reshape(-1)
    if program.sense_max:
        q, offset = -q, -offset
    rows.update({k: (a + zero.count, b_ + zero.count) for k, (a, b_) in ineq_rows.items()})
    return ConicProblem(q, offset, A, b, zero.count, nonneg.count, tuple(psd_sizes),
                        program.ndecision, program.sense_max, rows, monomials)


def _add_psd(psd: _Rows, gram: GramHandle) -> None:
    """s = svec(Q) (scaled triangle): A = −diag(scale) on the Gram's columns, b = 0."""
    rows, cols = triu_indices_colmajor(gram.size)
    scale = np.where(rows == cols, 1.0, SQRT2)
    k = rows.size
    psd.add_coo(np.arange(k), gram.start + np.arange(k), -scale, k, np.zeros(k))


def _entry_col(gram: GramHandle, i, j):
    i, j = np.minimum(i, j), np.maximum(i, j)
    return gram.start + j * (j + 1) // 2 + i


def _add_dsos(nonneg: _Rows, gram: GramHandle, new_aux) -> None:
    """Diagonal dominance: Q_ii − Σ_{j≠i} t_ij ≥ 0 and t_ij ± Q_ij ≥ 0."""
    n = gram.size
    iu, ju = np.triu_indices(n, 1)
    t = new_aux(iu.size)
    q_off = _entry_col(gram, iu, ju)
    p = iu.size
    # t − Q ≥ 0 and t + Q ≥ 0   (row form: s = b − A z ≥ 0 with A = −coef)
    r = np.arange(p)
    nonneg.add_coo(np.concatenate([r, r]), np.concatenate([t, q_off]),
                   np.concatenate([-np.ones(p), np.ones(p)]), p, np.zeros(p))
    nonneg.add_coo(np.concatenate([r, r]), np.concatenate([t, q_off]),
                   -np.ones(2 * p), p, np.zeros(p))
    diag = _entry_col(gram, np.arange(n), np.arange(n))
    rows = [np.arange(n)]
    cols = [diag]
    vals = [-np.ones(n)]
    rows += [iu, ju]
    cols += [t, t]
    vals += [np.ones(p), np.ones(p)]
    nonneg.add_coo(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), n,
                   np.zeros(n))


def _add_sdsos(zero: _Rows, nonneg: _Rows, psd: _Rows, psd_sizes: list, gram: GramHandle,
               new_aux) -> None:
    """Scaled diagonal dominance: Q = Σ_{i<j} M^{ij}, every 2 × 2 block M^{ij} PSD."""
    n = gram.size
    diag = _entry_col(gram, np.arange(n), np.arange(n))
    if n == 1:
        nonneg.add_coo([0], [diag[0]], [-1.0], 1, [0.0])
        return
    iu, ju = np.triu_indices(n, 1)
    p = iu.size
    a, c = new_aux(p), new_aux(p)
    q_off = _entry_col(gram, iu, ju)
    # one 2 × 2 cone per pair, rows (a, √2 Q_ij, c)
    cols = np.stack([a, q_off, c], axis=1).reshape(-1)
    vals = np.tile([-1.0, -SQRT2, -1.0], p)
    psd.add_coo(np.arange(3 * p), cols, vals, 3 * p, np.zeros(3 * p))
    psd_sizes.extend([2] * p)
    # Q_ii − Σ_j (a_ij if i is first else c_ij) = 0
    rows = [np.arange(n), iu, ju]
    cols = [diag, a, c]
    vals = [np.ones(n), -np.ones(p), -np.ones(p)]
    zero.add_coo(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), n,
                 np.zeros(n))
