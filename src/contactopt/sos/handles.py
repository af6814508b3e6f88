"""Handles returned by every ``SosProgram.add_*`` / ``new_*`` (STYLE.md, principle 3).

A handle names one piece of the program and holds what is needed later to read it back
from a result: Gram matrices (3.25)–(3.26), multipliers of the S-procedure (3.22)–(3.24),
coefficient identities. Handles are frozen and serializable (see :mod:`.certificate`).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .monomials import triu_indices_colmajor
from .polynomial import Poly


class SosKind(enum.Enum):
    """How a Gram matrix is constrained: PSD (SOS), diagonally dominant (DSOS) or scaled
    diagonally dominant (SDSOS); DSOS ⊂ SDSOS ⊂ SOS are inner approximations."""

    SOS = "sos"
    DSOS = "dsos"
    SDSOS = "sdsos"


@dataclass(frozen=True)
class GramHandle:
    """A symmetric matrix block of decision variables: entries z[start + k] are the upper
    triangle, column by column. ``basis`` is the monomial vector m(x) of (3.25) (empty
    rows for a plain PSD matrix)."""

    name: str
    vars: tuple
    basis: np.ndarray
    start: int
    size: int
    kind: SosKind = SosKind.SOS

    @property
    def n_entries(self) -> int:
        """Free entries of the symmetric Gram block."""
        return self.size * (self.size + 1) // 2

    def matrix(self, decision) -> np.ndarray:
        """The symmetric matrix at decision vector ``decision`` (or a result)."""
        z = getattr(decision, "x", decision)
        vals = np.asarray(z, dtype=float)[self.start:self.start + self.n_entries]
        rows, cols = triu_indices_colmajor(self.size)
        q = np.zeros((self.size, self.size))
        q[rows, cols] = vals
        q[cols, rows] = vals
        return q

    def entry(self, i: int, j: int, ndecision: int) -> Poly:
        """Entry (i, j) as an affine scalar expression."""
        i, j = min(i, j), max(i, j)
        k = self.start + j * (j + 1) // 2 + i
        row = np.zeros(max(ndecision, k + 1))
        row[k] = 1.0
        return Poly.affine(0.0, row)


@dataclass(frozen=True)
class SosConstraint:
    """"``expr`` + ``slack``·m(x)ᵀm(x) is SOS" with block-diagonal Gram matrix ``grams``.

    ``grams`` are the diagonal blocks (sign-symmetry classes of the basis, see
    :func:`~contactopt.sos.monomials.sign_symmetry_classes`); m(x) is their bases stacked.
    ``slack`` (an affine scalar or None) is the strict-feasibility slack of 7.3.1.1: a
    solution with slack < 0 proves ``expr`` strictly inside the SOS cone."""

    name: str
    expr: Poly
    grams: tuple
    slack: Poly | None = None

    @property
    def basis(self) -> np.ndarray:
        """m(x): the stacked bases of the blocks."""
        if not self.grams:
            return np.zeros((0, self.expr.nvars), dtype=np.int64)
        return np.vstack([g.basis for g in self.grams])

    @property
    def size(self) -> int:
        """Total side length of the constraint's Gram blocks."""
        return sum(g.size for g in self.grams)

    def identity(self) -> Poly:
        """The polynomial that must equal m(x)ᵀ Q m(x)."""
        if self.slack is None or self.size == 0:
            return self.expr
        squares = Poly(self.expr.vars, 2 * self.basis, np.ones(self.size))
        return self.expr + self.slack * squares

    def matrix(self, decision) -> np.ndarray:
        """The full (block-diagonal) Gram matrix, rows in the order of ``basis``."""
        q = np.zeros((self.size, self.size))
        k = 0
        for g in self.grams:
            q[k:k + g.size, k:k + g.size] = g.matrix(decision)
            k += g.size
        return q


@dataclass(frozen=True)
class EqualityConstraint:
    """"``expr`` = 0" coefficient by coefficient."""

    name: str
    expr: Poly


@dataclass(frozen=True)
class ScalarInequality:
    """"``expr`` ≥ 0" for an affine scalar expression."""

    name: str
    expr: Poly


@dataclass(frozen=True)
class PsdConstraint:
    """A free symmetric matrix constrained PSD."""

    name: str
    gram: GramHandle


@dataclass(frozen=True)
class NonnegativeOn:
    """"``target`` ≥ 0 on {g_i ≥ 0, h_j = 0}" by the S-procedure (3.22)–(3.24):
    target − Σ σ_i g_i − Σ q_j h_j is SOS with σ_i SOS and q_j free."""

    name: str
    target: Poly
    ineqs: tuple = ()
    eqs: tuple = ()
    sigma: tuple = ()
    sigma_grams: tuple = ()
    q: tuple = ()
    sos: SosConstraint | None = None

    def multipliers(self, result) -> tuple[list[Poly], list[Poly]]:
        """The numeric multipliers σ_i and q_j of a solved program."""
        return [s.at(result.x) for s in self.sigma], [q.at(result.x) for q in self.q]
