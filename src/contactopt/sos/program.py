"""Sums-of-squares programs (3.4.2), built step by step and compiled to conic form.

An :class:`SosProgram` holds decision scalars, free polynomials, SOS polynomials (Gram
matrices, (3.25)–(3.26)) and PSD matrices; constraints "p is SOS", "p = q", "p ≥ 0 on a
basic semialgebraic set" (the S-procedure (3.22)–(3.24)) and affine scalar inequalities;
and one linear objective. Nothing is solved at construction; :meth:`SosProgram.solve`
transcribes the program (:mod:`.conic`), runs a backend (:mod:`.backends`) and returns an
:class:`~contactopt.sos.certificate.SosResult` whose ``check()`` is independent of the
solver.

Gram bases default to the Newton-polytope reduction of :mod:`.monomials`.
"""
from __future__ import annotations

import time
import warnings
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from ..errors import DimensionError, ModelError
from .handles import (EqualityConstraint, GramHandle, NonnegativeOn, PsdConstraint,
                      ScalarInequality, SosConstraint, SosKind)
from .monomials import gram_pairs, monomial_basis, newton_basis, sign_symmetry_classes
from .options import SolveOptions, SolveStatus
from .polynomial import Poly, as_poly

if TYPE_CHECKING:
    from .certificate import SosResult


class SosProgram:
    """A sums-of-squares program (see module docstring)."""

    def __init__(self, name: str = "sos", relax: tuple | None = None):
        """``relax = (size, kind)``: every polynomial Gram block (SOS part or multiplier)
        of at least ``size`` monomials is constrained ``kind`` (SosKind.SDSOS or DSOS)
        instead of PSD — an inner approximation (DSOS ⊂ SDSOS ⊂ SOS), so a solution is
        still an SOS certificate, with far smaller cones for the largest blocks."""
        if relax is not None:
            size, kind = relax
            kind = SosKind(kind)
            if int(size) < 1 or kind is SosKind.SOS:
                raise ModelError(f"relax must be (size >= 1, SosKind.SDSOS or DSOS), got "
                                 f"{relax!r}")
            relax = (int(size), kind)
        self.relax = relax
        self.name = name
        self.ndecision = 0
        self.blocks: list[tuple[str, int, int]] = []   # (name, start, size) of variable blocks
        self.grams: list[GramHandle] = []
        self.sos_constraints: list[SosConstraint] = []
        self.equalities: list[EqualityConstraint] = []
        self.inequalities: list[ScalarInequality] = []
        self.psd_constraints: list[PsdConstraint] = []
        self.claims: list[NonnegativeOn] = []
        self.objective: Poly = Poly.constant(0.0)
        self.sense_max = False
        self._names: set[str] = set()

    # ---- naming and variables -------------------------------------------------------
    def _name(self, name: str | None, prefix: str) -> str:
        if name is None:
            name = f"{prefix}{len(self._names)}"
        if name in self._names:
            raise ModelError(f"the name {name!r} is already used in program {self.name!r}")
        self._names.add(name)
        return name

    def _new_block(self, name: str, size: int) -> int:
        start = self.ndecision
        self.ndecision += size
        self.blocks.append((name, start, size))
        return start

    def _unit_lin(self, start: int, count: int) -> sp.csr_matrix:
        return sp.csr_matrix((np.ones(count), (np.arange(count), start + np.arange(count))),
                             shape=(count, start + count))

    def new_scalar(self, name: str | None = None) -> Poly:
        """A free decision scalar, as an affine expression."""
        return self.new_scalars(1, name)[0]

    def new_scalars(self, count: int, name: str | None = None) -> list[Poly]:
        """``count`` new scalar decision variables (as constant polynomials in no
        indeterminates)."""
        name = self._name(name, "z")
        start = self._new_block(name, count)
        lin = self._unit_lin(start, count)
        return [Poly((), np.zeros((1, 0)), [0.0], lin[k]) for k in range(count)]

    def new_free_poly(self, vars: Sequence[str], degree: int, *, min_degree: int = 0,
                      basis: np.ndarray | None = None, name: str | None = None) -> Poly:
        """A polynomial with free coefficients on ``basis`` (default all monomials of
        degree ``min_degree``..``degree``)."""
        vars = tuple(vars)
        name = self._name(name, "p")
        basis = monomial_basis(len(vars), degree, min_degree) if basis is None else \
            np.asarray(basis, dtype=np.int64).reshape(-1, len(vars))
        start = self._new_block(name, basis.shape[0])
        return Poly(vars, basis, np.zeros(basis.shape[0]), self._unit_lin(start, basis.shape[0]))

    def _new_gram(self, name: str, vars: tuple, basis: np.ndarray, kind: SosKind) -> GramHandle:
        n = basis.shape[0]
        if self.relax is not None and kind is SosKind.SOS and basis.shape[1] \
                and n >= self.relax[0]:
            kind = self.relax[1]          # a large polynomial Gram block: (S)DSOS
        start = self._new_block(name, n * (n + 1) // 2)
        handle = GramHandle(name, vars, basis, start, n, kind)
        self.grams.append(handle)
        return handle

    def _gram_poly(self, gram: GramHandle) -> Poly:
        gm = gram_pairs(gram.basis)
        k = gm.rows.size
        lin = sp.csr_matrix((gm.weights, (gm.target, gram.start + np.arange(k))),
                            shape=(gm.monomials.shape[0], gram.start + k))
        return Poly(gram.vars, gm.monomials, np.zeros(gm.monomials.shape[0]), lin,
                    canonical=True)

    def new_sos_poly(self, vars: Sequence[str], degree: int, *, min_degree: int = 0,
                     kind: SosKind = SosKind.SOS, name: str | None = None,
                     max_exponent: Mapping[str, int] | None = None,
                     basis: np.ndarray | None = None) -> tuple[Poly, GramHandle]:
        """An SOS polynomial m(x)ᵀ Q m(x), Q ⪰ 0 (3.25)–(3.26), of even ``degree``;
        ``max_exponent`` bounds the exponent of a variable in m(x) (see :meth:`add_sos`);
        ``basis`` gives m(x) itself (rows of exponents; ``degree`` is then not used)."""
        if basis is not None:
            vars = tuple(vars)
            basis = np.asarray(basis, dtype=np.int64).reshape(-1, len(vars))
            gram = self._new_gram(self._name(name, "sigma"), vars, basis, kind)
            return self._gram_poly(gram), gram
        if degree % 2:
            raise ModelError(f"an SOS polynomial has even degree; got degree {degree} for "
                             f"{name or 'the new SOS polynomial'}: use {degree - 1} or "
                             f"{degree + 1}")
        vars = tuple(vars)
        name = self._name(name, "sigma")
        half_lo = (min_degree + 1) // 2
        basis = _bounded(monomial_basis(len(vars), degree // 2, half_lo), vars, max_exponent)
        gram = self._new_gram(name, vars, basis, kind)
        return self._gram_poly(gram), gram

    def new_psd_matrix(self, size: int, name: str | None = None) -> PsdConstraint:
        """A symmetric size × size matrix of decision variables constrained PSD."""
        name = self._name(name, "P")
        gram = self._new_gram(name, (), np.zeros((size, 0), dtype=np.int64), SosKind.SOS)
        handle = PsdConstraint(name, gram)
        self.psd_constraints.append(handle)
        return handle

    def psd_entry(self, handle: PsdConstraint, i: int, j: int) -> Poly:
        """Entry (i, j) of a PSD matrix, as an affine scalar."""
        return handle.gram.entry(i, j, self.ndecision)

    # ---- constraints ------------------------------------------------------------------
    def add_sos(self, p, *, name: str | None = None, basis: np.ndarray | None = None,
                kind: SosKind = SosKind.SOS, slack: Poly | None = None,
                block_diagonalize: bool = True,
                max_exponent: Mapping[str, int] | None = None) -> SosConstraint:
        """Require ``p`` (+ ``slack``·m(x)ᵀm(x)) to be a sum of squares (3.25)–(3.26).

        The Gram basis is the Newton-polytope basis of ``p`` unless ``basis`` is given; with
        ``block_diagonalize`` the Gram matrix is split by sign symmetry (exact).
        ``max_exponent`` ({variable: k}) keeps only basis monomials of degree ≤ k in that
        variable: lossless for s with k = 1 when p carries a free multiplier of
        s² + c² − 1 of degree deg p − 2 (every polynomial is congruent, modulo the ideal,
        to one at most linear in s, of no higher degree), a restriction otherwise."""
        p = as_poly(p)
        name = self._name(name, "sos")
        if p.nterms and p.degree % 2:
            raise ModelError(
                f"SOS constraint {name!r} has odd degree {p.degree} in {p.vars}: a polynomial "
                "of odd degree is never a sum of squares; check the signs and degrees of its "
                "terms (for an S-procedure, raise the multiplier degrees)")
        if basis is None:
            basis = newton_basis(p.exps)
        basis = _bounded(np.asarray(basis, dtype=np.int64).reshape(-1, p.nvars), p.vars,
                         max_exponent)
        blocks = sign_symmetry_classes(p.exps, basis) if block_diagonalize \
            else ([np.arange(basis.shape[0])] if basis.shape[0] else [])
        grams = tuple(self._new_gram(f"{name}.gram{b}", p.vars, basis[idx], kind)
                      for b, idx in enumerate(blocks))
        handle = SosConstraint(name, p, grams, None if slack is None else as_poly(slack))
        self.sos_constraints.append(handle)
        return handle

    def add_equality(self, p, q=0.0, *, name: str | None = None) -> EqualityConstraint:
        """Require the polynomials ``p`` and ``q`` to be equal coefficient by coefficient."""
        expr = as_poly(p) - q
        handle = EqualityConstraint(self._name(name, "eq"), expr)
        self.equalities.append(handle)
        return handle

    def add_inequality(self, expr, *, name: str | None = None) -> ScalarInequality:
        """Require the affine scalar ``expr`` ≥ 0."""
        expr = as_poly(expr)
        if expr.degree > 0:
            raise ModelError("add_inequality takes an affine scalar; for a polynomial "
                             "inequality use add_sos or add_nonnegative_on")
        handle = ScalarInequality(self._name(name, "ineq"), expr)
        self.inequalities.append(handle)
        return handle

    def add_nonnegative_on(self, p, *, ineqs: Sequence = (), eqs: Sequence = (),
                           multiplier_degree: int | Sequence[int] | None = None,
                           eq_multiplier_degree: int | Sequence[int] | None = None,
                           kind: SosKind = SosKind.SOS, slack: Poly | None = None,
                           name: str | None = None,
                           max_exponent: Mapping[str, int] | None = None) -> NonnegativeOn:
        """Require ``p`` ≥ 0 on {g_i ≥ 0, h_j = 0} by the S-procedure (3.22)–(3.24).

        Creates SOS multipliers σ_i (even degrees) and free multipliers q_j and requires
        p − Σ σ_i g_i − Σ q_j h_j to be SOS. Default degrees balance the degree of p.
        ``max_exponent`` bounds the Gram bases of the σ_i and of the SOS part
        (:meth:`add_sos`)."""
        p = as_poly(p)
        ineqs = [as_poly(g) for g in ineqs]
        eqs = [as_poly(h) for h in eqs]
        name = self._name(name, "on")
        vars = tuple(dict.fromkeys(p.vars + tuple(v for g in ineqs + eqs for v in g.vars)))
        sig_deg = _degrees(multiplier_degree, ineqs, p, even=True, what="multiplier_degree")
        q_deg = _degrees(eq_multiplier_degree, eqs, p, even=False, what="eq_multiplier_degree")
        for d, g in zip(sig_deg, ineqs):
            if d % 2:
                raise ModelError(f"{name!r}: SOS multipliers have even degree, got "
                                 f"multiplier_degree={d}; use {d - 1} or {d + 1}")
        expr = p.with_vars(vars)
        sigmas, grams, qs = [], [], []
        for i, (g, d) in enumerate(zip(ineqs, sig_deg)):
            sigma, gram = self.new_sos_poly(vars, d, kind=kind, name=f"{name}.sigma{i}",
                                            max_exponent=max_exponent)
            sigmas.append(sigma)
            grams.append(gram)
            expr = expr - sigma * g
        for j, (h, d) in enumerate(zip(eqs, q_deg)):
            q = self.new_free_poly(vars, d, name=f"{name}.q{j}")
            qs.append(q)
            expr = expr - q * h
        if expr.nterms and expr.degree % 2:
            raise ModelError(f"{name!r}: p − Σσ_i g_i − Σq_j h_j has odd degree "
                             f"{expr.degree}, so it can never be SOS: "
                             f"{_balance_hint(expr, ineqs, sig_deg)}")
        sos = self.add_sos(expr, kind=kind, slack=slack, name=f"{name}.sos",
                           max_exponent=max_exponent)
        handle = NonnegativeOn(name, p, tuple(ineqs), tuple(eqs), tuple(sigmas), tuple(grams),
                               tuple(qs), sos)
        self.claims.append(handle)
        return handle

    def add_claim(self, claim: NonnegativeOn) -> NonnegativeOn:
        """Register a claim "target ≥ 0 on {g ≥ 0, h = 0}" whose S-procedure certificate
        the caller assembled from this program's pieces (multipliers from
        :meth:`new_sos_poly` / :meth:`new_free_poly`, SOS part from :meth:`add_sos`, e.g.
        multipliers tied by a symmetry), so that :meth:`SosResult.check` samples it like
        the claims of :meth:`add_nonnegative_on`."""
        self._name(claim.name, "on")
        if claim.sos is not None and claim.sos not in self.sos_constraints:
            raise ModelError(f"claim {claim.name!r}: its SOS part is not a constraint of "
                             f"program {self.name!r}")
        self.claims.append(claim)
        return claim

    # ---- objective and solve ----------------------------------------------------------
    def minimize(self, expr) -> None:
        """Minimize the affine scalar ``expr`` (a linear objective)."""
        self._set_objective(expr, maximize=False)

    def maximize(self, expr) -> None:
        """Maximize a linear function of the decision variables."""
        self._set_objective(expr, maximize=True)

    def _set_objective(self, expr, maximize: bool) -> None:
        expr = as_poly(expr)
        if expr.degree > 0:
            raise ModelError("the objective must be an affine scalar of the decision "
                             "variables (e.g. a coefficient or an integral), not a polynomial "
                             f"in {expr.vars}")
        self.objective = expr
        self.sense_max = maximize

    def solve(self, options: SolveOptions | None = None) -> SosResult:
        """Transcribe to conic form, solve, and return an :class:`SosResult`."""
        from .backends import run_backend
        from .certificate import SosResult
        from .conic import transcribe

        options = SolveOptions() if options is None else options
        t0 = time.perf_counter()
        conic = transcribe(self)
        build_time = time.perf_counter() - t0
        raw = run_backend(conic, options)
        result = SosResult.from_solve(self, conic, raw, build_time)
        if options.verbose:
            print(f"[sos] {self.name}: {result.status.value} in {raw.solve_time_s:.3f} s "
                  f"(build {build_time:.3f} s, {conic.n} variables, {conic.m} rows)")
        result.raise_if_failed(options)
        if result.status is SolveStatus.INACCURATE:
            warnings.warn(f"SOS program {self.name!r}: {raw.solver} reports {raw.solver_status!r} "
                          "(inaccurate); use result.check() before trusting the certificate",
                          RuntimeWarning, stacklevel=2)
        return result


def _bounded(basis: np.ndarray, vars: Sequence[str],
             max_exponent: Mapping[str, int] | None) -> np.ndarray:
    """The rows of ``basis`` within ``max_exponent`` (variables not in ``vars`` ignored)."""
    if not max_exponent:
        return basis
    keep = np.ones(basis.shape[0], dtype=bool)
    for var, k in max_exponent.items():
        if var in vars:
            keep &= basis[:, list(vars).index(var)] <= int(k)
    return basis[keep]


def _balance_hint(expr: Poly, ineqs: list[Poly], sig_deg: list[int]) -> str:
    """Which multiplier degree would make the top degree even (and able to dominate)."""
    even_g = [g.degree for g in ineqs if g.degree % 2 == 0]
    if not even_g:
        return ("no SOS multiplier can balance it, because every g_i has odd degree "
                f"{[g.degree for g in ineqs]}; multiply g_i by another constraint (e.g. use "
                "g_i·g_j or g_i²) or change p")
    need = expr.degree + 1 - max(even_g)
    need += need % 2
    return (f"the multiplier degrees {list(sig_deg)} are too low to balance degree "
            f"{expr.degree}; raise multiplier_degree to at least {max(need, 0)}")


def _degrees(given, polys: list[Poly], p: Poly, *, even: bool, what: str) -> list[int]:
    if given is None:
        out = []
        for g in polys:
            d = max(0, p.degree - max(g.degree, 0))
            out.append(d + (d % 2) if even else d)
        return out
    if isinstance(given, (int, np.integer)):
        return [int(given)] * len(polys)
    given = [int(d) for d in given]
    if len(given) != len(polys):
        raise DimensionError(f"{what} has {len(given)} entries for {len(polys)} polynomials")
    return given
