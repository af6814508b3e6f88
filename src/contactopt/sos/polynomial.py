"""Sparse multivariate polynomials whose coefficients may be affine in decision variables.

A :class:`Poly` is three arrays: ``exps`` (terms × indeterminates, integer exponents),
``const`` (the numeric part of each coefficient) and ``lin`` (a sparse terms × decision
variables matrix, or ``None``), so the coefficient of term k is ``const[k] + lin[k] @ z``
for the decision vector z of an :class:`~contactopt.sos.program.SosProgram`. Every
operation is vectorized over terms, which keeps SOS assembly cheap (DESIGN.md: assemble
conic data directly). A polynomial with no indeterminates is an affine scalar expression:
decision scalars, objectives and integrals (6.3.2, 7.2) are such polynomials.

Polynomials are immutable and canonical: unique exponent rows, sorted, zero terms dropped.
Products of two polynomials with decision-variable coefficients are bilinear and rejected
with a :class:`ModelError`: fix one factor (3.4.3) before multiplying.
"""
from __future__ import annotations

from numbers import Number
from typing import Iterable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from ..errors import DimensionError, ModelError
from .monomials import unique_rows

def _as_csr(lin, rows: int) -> sp.csr_matrix | None:
    if lin is None:
        return None
    if not isinstance(lin, sp.csr_matrix):
        lin = sp.csr_matrix(lin)
    if lin.shape[0] != rows:
        raise DimensionError(f"lin must have {rows} rows, got {lin.shape[0]}")
    return lin


def _scale_rows(lin: sp.csr_matrix, scale: np.ndarray) -> sp.csr_matrix:
    """diag(scale) @ lin without a sparse product."""
    data = lin.data * np.repeat(scale, np.diff(lin.indptr))
    return sp.csr_matrix((data, lin.indices.copy(), lin.indptr.copy()), shape=lin.shape)


def _pad_cols(lin: sp.csr_matrix | None, rows: int, nd: int) -> sp.csr_matrix:
    if lin is None:
        return sp.csr_matrix((rows, nd))
    if lin.shape[1] < nd:
        lin = sp.csr_matrix((lin.data, lin.indices, lin.indptr), shape=(rows, nd))
    return lin


class Poly:
    """An immutable sparse polynomial in named indeterminates (see module docstring)."""

    __slots__ = ("vars", "exps", "const", "lin")
    __array_priority__ = 100.0

    def __init__(self, vars: Sequence[str], exps, const, lin=None, *, canonical: bool = False):
        vars = tuple(vars)
        const = np.asarray(const, dtype=float).reshape(-1)
        exps = np.asarray(exps, dtype=np.int64)
        exps = exps.reshape(const.size, len(vars)) if not vars or exps.size == 0 \
            else exps.reshape(-1, len(vars))
        if const.size != exps.shape[0]:
            raise DimensionError(f"{exps.shape[0]} exponent rows but {const.size} coefficients")
        if len(set(vars)) != len(vars):
            raise ModelError(f"indeterminate names must be distinct, got {vars}")
        if np.any(exps < 0):
            raise ModelError("exponents must be nonnegative integers")
        lin = _as_csr(lin, exps.shape[0])
        if lin is not None and lin.nnz == 0:
            lin = None
        if not canonical:
            exps, const, lin = _canonicalize(exps, const, lin)
        object.__setattr__(self, "vars", vars)
        object.__setattr__(self, "exps", exps)
        object.__setattr__(self, "const", const)
        object.__setattr__(self, "lin", lin)

    def __setattr__(self, name, value):
        raise AttributeError("Poly is immutable")

    # ---- construction -------------------------------------------------------------
    @staticmethod
    def constant(value: float, vars: Sequence[str] = ()) -> "Poly":
        """The constant polynomial ``value`` in ``vars``."""
        return Poly(vars, np.zeros((1, len(tuple(vars))), dtype=np.int64), [float(value)])

    @staticmethod
    def affine(const: float, lin_row, vars: Sequence[str] = ()) -> "Poly":
        """A degree-0 polynomial ``const + lin_row @ z``: an affine decision expression."""
        lin = sp.csr_matrix(np.asarray(lin_row, dtype=float).reshape(1, -1)) \
            if not sp.issparse(lin_row) else sp.csr_matrix(lin_row)
        return Poly(vars, np.zeros((1, len(tuple(vars))), dtype=np.int64), [const], lin)

    @staticmethod
    def monomial(vars: Sequence[str], exponent: Sequence[int], coefficient: float = 1.0) -> "Poly":
        """coefficient · Π vars^exponent."""
        return Poly(vars, np.asarray(exponent).reshape(1, -1), [coefficient])

    # ---- introspection ------------------------------------------------------------
    @property
    def nvars(self) -> int:
        """Number of indeterminates."""
        return len(self.vars)

    @property
    def nterms(self) -> int:
        """Number of monomials stored."""
        return self.exps.shape[0]

    @property
    def ndecision(self) -> int:
        """Number of decision variables the coefficients are affine in."""
        return 0 if self.lin is None else self.lin.shape[1]

    @property
    def is_numeric(self) -> bool:
        """True when no coefficient depends on a decision variable."""
        return self.lin is None

    @property
    def degree(self) -> int:
        """Total degree (-1 for the zero polynomial)."""
        return int(self.exps.sum(axis=1).max()) if self.nterms else -1

    def degree_in(self, var: str) -> int:
        """Highest power of ``var``."""
        if var not in self.vars or self.nterms == 0:
            return 0
        return int(self.exps[:, self.vars.index(var)].max())

    def coefficient(self, exponent: Sequence[int]) -> float:
        """Numeric coefficient of one monomial (0 when absent)."""
        hit = np.flatnonzero(np.all(self.exps == np.asarray(exponent), axis=1))
        return float(self.const[hit[0]]) if hit.size else 0.0

    def scalar_value(self) -> float:
        """The value of a numeric degree-0 polynomial."""
        if self.lin is not None or self.degree > 0:
            raise ModelError("scalar_value() needs a numeric constant polynomial")
        return float(self.const.sum())

    def __repr__(self) -> str:
        return f"Poly({self.to_string()})"

    def to_string(self, precision: int = 6) -> str:
        """Readable form with ``precision`` significant digits."""
        if self.nterms == 0:
            return "0"
        parts = []
        for k in range(self.nterms):
            mono = "*".join(v if e == 1 else f"{v}^{e}" for v, e in zip(self.vars, self.exps[k])
                            if e > 0)
            coef = f"{self.const[k]:.{precision}g}"
            if self.lin is not None and self.lin[k].nnz:
                coef = f"({coef}+z·{self.lin[k].nnz} terms)"
            parts.append(coef if not mono else f"{coef}*{mono}")
        return " + ".join(parts)

    # ---- alignment ----------------------------------------------------------------
    def with_vars(self, vars: Sequence[str]) -> "Poly":
        """The same polynomial written over ``vars`` (a superset of its own)."""
        vars = tuple(vars)
        if vars == self.vars:
            return self
        missing = [v for v in self.vars if v not in vars and self.degree_in(v) > 0]
        if missing:
            raise ModelError(f"cannot drop indeterminates {missing}: the polynomial depends "
                             "on them")
        exps = np.zeros((self.nterms, len(vars)), dtype=np.int64)
        for j, v in enumerate(self.vars):
            if v in vars:
                exps[:, vars.index(v)] = self.exps[:, j]
        return Poly(vars, exps, self.const, self.lin)

    def _aligned(self, other: "Poly") -> tuple["Poly", "Poly"]:
        if self.vars == other.vars:
            return self, other
        vars = self.vars + tuple(v for v in other.vars if v not in self.vars)
        return self.with_vars(vars), other.with_vars(vars)

    # ---- ring operations ----------------------------------------------------------
    def __add__(self, other) -> "Poly":
        other = as_poly(other, self.vars)
        a, b = self._aligned(other)
        nd = max(a.ndecision, b.ndecision)
        lin = None
        if nd:
            lin = sp.vstack([_pad_cols(a.lin, a.nterms, nd), _pad_cols(b.lin, b.nterms, nd)])
        return Poly(a.vars, np.vstack([a.exps, b.exps]), np.concatenate([a.const, b.const]), lin)

    __radd__ = __add__

    def __neg__(self) -> "Poly":
        return Poly(self.vars, self.exps, -self.const, None if self.lin is None else -self.lin,
                    canonical=True)

    def __sub__(self, other) -> "Poly":
        return self + (-as_poly(other, self.vars))

    def __rsub__(self, other) -> "Poly":
        return as_poly(other, self.vars) + (-self)

    def __mul__(self, other) -> "Poly":
        if isinstance(other, Number):
            lin = None if self.lin is None else self.lin * float(other)
            return Poly(self.vars, self.exps, self.const * float(other), lin)
        other = as_poly(other, self.vars)
        a, b = self._aligned(other)
        if a.lin is not None and b.lin is not None:
            raise ModelError("product of two polynomials that both have decision-variable "
                             "coefficients is bilinear; fix one of them (bilinear alternation, "
                             "3.4.3) before multiplying")
        if b.lin is not None:
            a, b = b, a
        i = np.repeat(np.arange(a.nterms), b.nterms)
        j = np.tile(np.arange(b.nterms), a.nterms)
        exps = a.exps[i] + b.exps[j]
        const = a.const[i] * b.const[j]
        lin = None
        if a.lin is not None:
            lin = _scale_rows(a.lin[i], b.const[j])
        return Poly(a.vars, exps, const, lin)

    __rmul__ = __mul__

    def __truediv__(self, other) -> "Poly":
        if not isinstance(other, Number):
            raise ModelError("polynomials can only be divided by numbers")
        return self * (1.0 / float(other))

    def __pow__(self, k) -> "Poly":
        if not isinstance(k, (int, np.integer)) or k < 0:
            raise ModelError(f"polynomial powers must be nonnegative integers, got {k!r}")
        result, base = Poly.constant(1.0, self.vars), self
        k = int(k)
        while k:
            if k & 1:
                result = result * base
            k >>= 1
            if k:
                base = base * base
        return result

    def __eq__(self, other) -> bool:  # structural equality, for tests and caching
        if not isinstance(other, (Poly, Number)):
            return NotImplemented
        diff = self - other
        return diff.nterms == 0

    __hash__ = None

    def chop(self, rel_tol: float = 1e-12) -> "Poly":
        """Drop numeric terms with |coefficient| ≤ rel_tol · (largest |coefficient|)."""
        if self.lin is not None or self.nterms == 0:
            return self
        keep = np.abs(self.const) > rel_tol * np.abs(self.const).max()
        return Poly(self.vars, self.exps[keep], self.const[keep], canonical=True)

    def is_zero(self, tol: float = 0.0) -> bool:
        """True when every coefficient is within ``tol`` of zero."""
        if self.nterms == 0:
            return True
        lin_ok = self.lin is None or (abs(self.lin).max() <= tol if self.lin.nnz else True)
        return bool(np.all(np.abs(self.const) <= tol) and lin_ok)

    # ---- calculus and substitution --------------------------------------------------
    def diff(self, var: str) -> "Poly":
        """Partial derivative with respect to the indeterminate ``var``."""
        if var not in self.vars:
            return Poly(self.vars, np.zeros((0, self.nvars)), [])
        j = self.vars.index(var)
        e = self.exps[:, j]
        exps = self.exps.copy()
        exps[:, j] = np.maximum(e - 1, 0)
        lin = None if self.lin is None else _scale_rows(self.lin, e.astype(float))
        return Poly(self.vars, exps, self.const * e, lin)

    def gradient(self, vars: Sequence[str] | None = None) -> list["Poly"]:
        """Partial derivatives with respect to ``vars`` (default: all)."""
        return [self.diff(v) for v in (self.vars if vars is None else vars)]

    def subs(self, mapping: Mapping[str, "Poly | float"]) -> "Poly":
        """Substitute polynomials (composition) or numbers for indeterminates."""
        result = self
        for var, value in mapping.items():
            result = result._subs_one(var, as_poly(value))
        return result

    def _subs_one(self, var: str, value: "Poly") -> "Poly":
        """Replace ``var`` by ``value``; the result keeps this polynomial's variable tuple
        (extended by any new indeterminate of ``value``)."""
        if var not in self.vars:
            return self
        vars = self.vars + tuple(v for v in value.vars if v not in self.vars)
        total = Poly(vars, np.zeros((0, len(vars))), [])
        if self.nterms == 0:
            return total
        j = self.vars.index(var)
        powers = self.exps[:, j]
        exps = self.exps.copy()
        exps[:, j] = 0
        value_pow = Poly.constant(1.0, vars)
        for k in range(int(powers.max()) + 1):
            rows = np.flatnonzero(powers == k)
            if rows.size:
                part = Poly(self.vars, exps[rows], self.const[rows],
                            None if self.lin is None else self.lin[rows])
                total = total + part * value_pow
            value_pow = value_pow * value
        return total.with_vars(vars)

    def evaluate(self, points, decision=None) -> np.ndarray:
        """Values at ``points`` (N × nvars array, or a mapping name → array of N).

        Decision-variable coefficients need ``decision`` (the decision vector)."""
        poly = self if decision is None else self.at(decision)
        if poly.lin is not None:
            raise ModelError("this polynomial has decision-variable coefficients: pass decision=")
        x = _points_array(points, poly.vars)
        if poly.nterms == 0:
            return np.zeros(x.shape[0])
        return monomial_values(x, poly.exps) @ poly.const

    __call__ = evaluate

    def evaluate_gradient(self, points) -> np.ndarray:
        """Gradient at ``points``: an N × nvars array."""
        return np.stack([g.evaluate(points) for g in self.gradient()], axis=1)

    def at(self, decision) -> "Poly":
        """The numeric polynomial obtained by fixing the decision vector."""
        if self.lin is None:
            return self
        z = np.zeros(self.lin.shape[1])
        decision = np.asarray(decision, dtype=float).reshape(-1)
        n = min(z.size, decision.size)
        if decision.size < self.lin.shape[1]:
            raise DimensionError(f"decision vector has {decision.size} entries; this polynomial "
                                 f"refers to {self.lin.shape[1]}")
        z[:n] = decision[:n]
        return Poly(self.vars, self.exps, self.const + self.lin @ z)

    def integrate_box(self, lower: Mapping[str, float] | Sequence[float],
                      upper: Mapping[str, float] | Sequence[float]) -> "Poly":
        """∫ over the box lower ≤ x ≤ upper of every indeterminate (affine in z)."""
        from .integrate import box_moments

        lo, hi = _bounds(lower, self.vars), _bounds(upper, self.vars)
        return self._against(box_moments(self.exps, lo, hi))

    def integrate_ball(self, radius: float = 1.0, center: Sequence[float] | None = None) -> "Poly":
        """∫ over the ball ‖x - center‖ ≤ radius (the volume proxy of 7.3.1)."""
        from .integrate import ball_moments

        poly = self
        if center is not None:
            c = np.asarray(center, dtype=float).reshape(-1)
            if c.size != self.nvars:
                raise DimensionError(f"center must have {self.nvars} entries, got {c.size}")
            poly = self.subs({v: variable(v, self.vars) + ci for v, ci in zip(self.vars, c)})
        return poly._against(ball_moments(poly.exps, float(radius)))

    def _against(self, moments: np.ndarray) -> "Poly":
        const = float(moments @ self.const)
        lin = None if self.lin is None else sp.csr_matrix(moments.reshape(1, -1)) @ self.lin
        return Poly((), np.zeros((1, 0)), [const], lin)


def _canonicalize(exps, const, lin):
    uniq, inverse = unique_rows(exps)
    m = uniq.shape[0]
    if m != exps.shape[0] or not np.all(inverse == np.arange(m)):
        const = np.bincount(inverse, weights=const, minlength=m)
        if lin is not None:       # duplicates are summed by the COO → CSR conversion
            coo = lin.tocoo()
            lin = sp.csr_matrix((coo.data, (inverse[coo.row], coo.col)), shape=(m, lin.shape[1]))
        exps = uniq
    keep = const != 0
    if lin is not None:
        if np.any(lin.data == 0):       # never mutate a matrix another Poly may share
            lin = lin.copy()
            lin.eliminate_zeros()
        keep |= np.diff(lin.indptr) > 0
    if not np.all(keep):
        exps, const = exps[keep], const[keep]
        lin = None if lin is None else lin[keep]
    if lin is not None and lin.nnz == 0:
        lin = None
    return exps, const, lin


def _points_array(points, vars) -> np.ndarray:
    if isinstance(points, Mapping):
        missing = [v for v in vars if v not in points]
        if missing:
            raise DimensionError(f"values missing for indeterminates {missing}")
        cols = [np.asarray(points[v], dtype=float).reshape(-1) for v in vars]
        n = max((c.size for c in cols), default=1)
        if not cols:
            return np.zeros((1, 0))
        return np.stack([np.broadcast_to(c, (n,)) for c in cols], axis=1)
    x = np.asarray(points, dtype=float)
    if x.ndim == 1:
        x = x.reshape(1, -1)
    if x.shape[1] != len(vars):
        raise DimensionError(f"points must have {len(vars)} columns ({vars}), got {x.shape[1]}")
    return x


def monomial_values(x: np.ndarray, exps: np.ndarray) -> np.ndarray:
    """Matrix of monomial values: entry (i, k) is x_i^exps[k] (N × terms)."""
    out = np.ones((x.shape[0], exps.shape[0]))
    for j in range(exps.shape[1]):
        e = exps[:, j]
        top = int(e.max()) if e.size else 0
        if top:     # a table of x_j^0 … x_j^top, gathered (much faster than a power)
            table = np.empty((x.shape[0], top + 1))
            table[:, 0] = 1.0
            for k in range(1, top + 1):
                table[:, k] = table[:, k - 1] * x[:, j]
            out *= table[:, e]
    return out


def _bounds(values, vars) -> np.ndarray:
    if isinstance(values, Mapping):
        return np.array([float(values[v]) for v in vars])
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size != len(vars):
        raise DimensionError(f"bounds must have {len(vars)} entries ({vars}), got {arr.size}")
    return arr


def as_poly(value, vars: Sequence[str] = ()) -> Poly:
    """``value`` as a :class:`Poly` (numbers become constants)."""
    if isinstance(value, Poly):
        return value
    if isinstance(value, (Number, np.number)):
        return Poly.constant(float(value), vars)
    raise ModelError(f"expected a polynomial or a number, got {type(value).__name__}")


def variable(name: str, vars: Sequence[str] | None = None) -> Poly:
    """The indeterminate ``name`` as a polynomial (optionally over a wider tuple ``vars``)."""
    vars = (name,) if vars is None else tuple(vars)
    exps = np.zeros((1, len(vars)), dtype=np.int64)
    exps[0, vars.index(name)] = 1
    return Poly(vars, exps, [1.0])


def variables(names: str | Iterable[str]) -> tuple[Poly, ...]:
    """Several indeterminates over the same variable tuple: ``x, y = variables("x y")``."""
    names = tuple(names.split()) if isinstance(names, str) else tuple(names)
    return tuple(variable(n, names) for n in names)


def from_basis(vars: Sequence[str], basis: np.ndarray, coefficients) -> Poly:
    """Σ_k coefficients[k] · x^basis[k]."""
    return Poly(vars, basis, coefficients)


def poly_sum(polys: Sequence[Poly]) -> Poly:
    """Σ polys in one pass (a single canonicalization instead of one per addition)."""
    polys = [as_poly(p) for p in polys]
    if not polys:
        return Poly.constant(0.0)
    vars = tuple(dict.fromkeys(v for p in polys for v in p.vars))
    polys = [p.with_vars(vars) for p in polys]
    nd = max(p.ndecision for p in polys)
    lin = sp.vstack([_pad_cols(p.lin, p.nterms, nd) for p in polys]) if nd else None
    return Poly(vars, np.vstack([p.exps for p in polys]),
                np.concatenate([p.const for p in polys]), lin)
