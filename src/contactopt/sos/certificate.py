"""Results of SOS programs and their solver-independent check (3.25)–(3.26).

An :class:`SosResult` holds the decision vector, the solver's status and statistics and
the program's description (every identity with its Gram basis), so ``check()`` can
recompute, without the solver:

- each identity p(x) (+ slack·m(x)ᵀm(x)) − m(x)ᵀ Q m(x): the largest coefficient residual;
- each Gram matrix's smallest eigenvalue, before and after projecting the residual onto
  the Gram matrix (the minimum-Frobenius-norm E with m(x)ᵀ E m(x) = residual; it spreads
  each residual coefficient evenly over the entries that produce that monomial). When
  Q + E is PSD and nothing is left over, the identity holds exactly for Q + E;
- each S-procedure claim "p ≥ 0 on {g ≥ 0}" by sampling: at random points where every
  g_i ≥ 0, p must be nonnegative (up to tolerance).

Results are saved as JSON (metadata, human-readable) plus NPZ (arrays), loaded with
``allow_pickle=False``.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ModelError, SolveError
from .handles import (EqualityConstraint, GramHandle, NonnegativeOn, ScalarInequality,
                      SosConstraint)
from .monomials import gram_pairs, row_lookup, triu_indices_colmajor, unique_rows
from .options import CheckOptions, SolveStatus
from .polynomial import Poly


@dataclass(frozen=True)
class CheckItem:
    """The outcome of checking one constraint."""

    name: str
    kind: str
    passed: bool
    residual: float = 0.0
    min_eig: float = float("nan")
    projected_min_eig: float = float("nan")
    exact: bool = False
    detail: str = ""


@dataclass(frozen=True)
class CertificateReport:
    """All checks of one result; ``valid`` only when every item passed."""

    items: tuple
    status: SolveStatus

    @property
    def valid(self) -> bool:
        """True when the solve succeeded and every check item passed."""
        ok = self.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE)
        return ok and all(item.passed for item in self.items)

    @property
    def exact(self) -> bool:
        """Valid, and every SOS identity was also made exact by projection."""
        grams = [i for i in self.items if i.kind == "sos"]
        return self.valid and all(i.exact for i in grams)

    def failures(self) -> list[CheckItem]:
        """The check items that failed."""
        return [i for i in self.items if not i.passed]

    def summary(self) -> str:
        """One line of verdict plus one per failed item."""
        bad = self.failures()
        head = f"certificate {'valid' if self.valid else 'INVALID'} (status {self.status.value})"
        return head + "".join(f"\n  {i.name}: {i.detail}" for i in bad)


@dataclass(frozen=True)
class SosResult:
    """The outcome of :meth:`SosProgram.solve` (see module docstring)."""

    program: str
    status: SolveStatus
    solver: str
    solver_status: str
    objective: float
    x: np.ndarray
    build_time_s: float
    solve_time_s: float
    iterations: int
    sos_constraints: tuple = ()
    equalities: tuple = ()
    inequalities: tuple = ()
    psd_constraints: tuple = ()
    claims: tuple = ()
    duals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dual_rows: dict = field(default_factory=dict)
    dual_monomials: dict = field(default_factory=dict)
    multipliers: tuple = ()      # Gram blocks of SOS polynomials made by new_sos_poly

    @staticmethod
    def from_solve(program, conic, raw, build_time_s: float) -> "SosResult":
        """Build the result from a conic solve of ``program`` (objective sign restored)."""
        x = np.asarray(raw.x, dtype=float)[: conic.n_program]
        objective = -raw.objective if conic.sense_max else raw.objective
        return SosResult(program.name, raw.status, raw.solver, raw.solver_status, objective,
                         x, build_time_s, raw.solve_time_s, raw.iterations,
                         tuple(program.sos_constraints), tuple(program.equalities),
                         tuple(program.inequalities), tuple(program.psd_constraints),
                         tuple(program.claims), np.asarray(raw.y, dtype=float),
                         dict(conic.rows), dict(conic.row_monomials),
                         free_grams(program))

    @property
    def success(self) -> bool:
        """True when the solver reported SOLVED."""
        return self.status is SolveStatus.SOLVED

    def raise_if_failed(self, options) -> None:
        """Raise SolveError (with the last iterate) if the solver failed and the options ask
        for it."""
        if options.raise_on_failure and self.status in (SolveStatus.SOLVER_ERROR,
                                                        SolveStatus.ITERATION_LIMIT):
            raise SolveError(f"SOS program {self.program!r}: {self.solver} stopped with "
                             f"{self.solver_status!r} ({self.status.value}); the last iterate "
                             "is attached; try solver=Solver.SCS or a lower degree",
                             status=self.status, last_iterate=self)

    def value(self, expr: Poly) -> Poly | float:
        """A decision expression at the solution: a number for scalars, else a Poly."""
        p = expr.at(self.x)
        if p.nvars == 0:
            return float(p.const.sum())
        return p

    def dual(self, handle) -> tuple[np.ndarray, np.ndarray] | float:
        """The solver's dual of a constraint (Clarabel/SCS sign convention for A z + s = b):
        for an SOS identity or an equality, (monomial exponents, one multiplier per
        coefficient: the pseudo-moments); for a scalar inequality, one number."""
        name = getattr(handle, "name", handle)
        if name not in self.dual_rows:
            raise ModelError(f"no dual stored for {name!r} (constraints: "
                             f"{sorted(self.dual_rows)})")
        start, stop = self.dual_rows[name]
        values = self.duals[start:stop]
        if name in self.dual_monomials:
            return self.dual_monomials[name], values
        return float(values[0]) if values.size else 0.0

    def gram(self, handle) -> np.ndarray:
        """The Gram matrix of an SOS constraint (block diagonal, in the order of its
        ``basis``), of a PSD matrix handle, or of one Gram block."""
        if isinstance(handle, SosConstraint):
            return handle.matrix(self.x)
        gram = handle.gram if hasattr(handle, "gram") else handle
        return gram.matrix(self.x)

    # ---- the independent check ----------------------------------------------------------
    def check(self, options: CheckOptions | None = None) -> CertificateReport:
        """Recompute every identity, eigenvalue and sampled claim (module docstring)."""
        options = CheckOptions() if options is None else options
        rng = np.random.default_rng(options.seed)
        items = [_check_sos(c, self.x, options, rng) for c in self.sos_constraints]
        items += [_check_equality(e, self.x, options) for e in self.equalities]
        items += [_check_inequality(e, self.x, options) for e in self.inequalities]
        items += [_check_psd(p.name, p.gram, self.x, options) for p in self.psd_constraints]
        items += [_check_psd(g.name, g, self.x, options) for g in self.multipliers]
        items += [_check_claim(c, self.x, options, rng) for c in self.claims]
        return CertificateReport(tuple(items), self.status)

    def tightened(self) -> "SosResult":
        """A copy whose Gram matrices absorb their identities' residuals (the projection of
        the module docstring): the identities then hold to rounding, and the certificate is
        exact wherever the projected matrices stay PSD (``check().exact``)."""
        x = self.x.copy()
        for con in self.sos_constraints:
            if con.size == 0:
                continue
            _, corrections, _, _ = _projection(con.identity().at(self.x), con.grams, self.x, 0.0)
            for gram, e in zip(con.grams, corrections):
                rows, cols = triu_indices_colmajor(gram.size)
                x[gram.start:gram.start + rows.size] += e[rows, cols]
        return replace(self, x=x)

    # ---- persistence --------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write ``path`` (JSON metadata) and ``path`` with suffix ``.npz`` (arrays)."""
        from .serialize import result_to_files

        return result_to_files(self, Path(path))

    @staticmethod
    def load(path) -> "SosResult":
        """Read a result written by :meth:`save` (validated; never runs code)."""
        from .serialize import result_from_files

        return result_from_files(Path(path))


def free_grams(program) -> tuple:
    """The Gram blocks of ``program`` that no SOS or PSD constraint holds: those of SOS
    polynomials made by ``new_sos_poly`` (S-procedure multipliers σ_i of
    ``add_nonnegative_on``, 3.27). An identity p − Σ σ_i g_i ∈ Σ certifies p ≥ 0 on the
    set only if every σ_i is SOS too, so :meth:`SosResult.check` checks these blocks'
    eigenvalues like any other Gram matrix (a DSOS/SDSOS block is PSD as well)."""
    held = {id(g) for c in program.sos_constraints for g in c.grams}
    held |= {id(p.gram) for p in program.psd_constraints}
    return tuple(g for g in program.grams if id(g) not in held and g.size)


def _slack_value(con: SosConstraint, x: np.ndarray) -> float:
    if con.slack is None:
        return 0.0
    val = con.slack.at(x)
    return float(val.const.sum()) if val.nterms else 0.0


def _sampled_min(p: Poly, options: CheckOptions, rng) -> tuple[float, float]:
    """Smallest sampled value of a numeric polynomial and the tolerance it must meet."""
    if p.nterms == 0 or options.samples <= 0:
        return 0.0, 0.0
    vals = p.evaluate(rng.normal(scale=options.sample_scale, size=(options.samples, p.nvars)))
    return float(vals.min()), options.residual_tol * (1.0 + float(np.abs(vals).max()))


def _projection(ident: Poly, grams, x: np.ndarray, shift: float):
    """Residual of ident − Σ m_bᵀ (Q_b − shift·I) m_b and its minimum-norm correction.

    Returns the blocks [(Q_b − shift·I, GramMap)], the corrections E_b (each residual
    coefficient spread evenly over the entries producing its monomial), the largest
    residual, and the largest residual on monomials no Gram entry produces."""
    blocks = [(g.matrix(x) - shift * np.eye(g.size), gram_pairs(g.basis)) for g in grams]
    monos, inverse = unique_rows(np.vstack([gm.monomials for _, gm in blocks]))
    offsets = np.cumsum([0] + [gm.monomials.shape[0] for _, gm in blocks])
    targets = [inverse[offsets[b] + gm.target] for b, (_, gm) in enumerate(blocks)]
    gvals = np.zeros(monos.shape[0])
    counts = np.zeros(monos.shape[0])
    for (q, gm), t in zip(blocks, targets):
        np.add.at(gvals, t, q[gm.rows, gm.cols] * gm.weights)
        np.add.at(counts, t, gm.weights)
    pos = row_lookup(monos, ident.exps)
    r = -gvals
    inside = pos >= 0
    np.add.at(r, pos[inside], ident.const[inside])
    outside = float(np.abs(ident.const[~inside]).max()) if np.any(~inside) else 0.0
    res = max(float(np.abs(r).max()), outside)
    corrections = []
    for (q, gm), t in zip(blocks, targets):
        e = np.zeros_like(q)
        per_entry = (r / counts)[t]
        e[gm.rows, gm.cols] = per_entry
        e[gm.cols, gm.rows] = per_entry
        corrections.append(e)
    return blocks, corrections, res, outside


def _check_sos(con: SosConstraint, x: np.ndarray, options: CheckOptions, rng) -> CheckItem:
    """Check "expr is SOS". With a slack γ ≤ 0 the Gram matrix of expr itself is Q − γI
    (strictly inside the cone when γ < 0); γ > 0 certifies nothing about expr."""
    gamma = _slack_value(con, x)
    if gamma > options.residual_tol:
        return CheckItem(con.name, "sos", False,
                         detail=f"slack {gamma:.3g} > 0: the constraint is not certified")
    ident = con.expr.at(x)
    scale = 1.0 + (np.abs(ident.const).max() if ident.nterms else 0.0)
    if con.size == 0:
        res = float(np.abs(ident.const).max()) if ident.nterms else 0.0
        ok = res <= options.residual_tol * scale
        return CheckItem(con.name, "sos", ok, res, exact=res == 0.0,
                         detail="" if ok else f"empty Gram basis but residual {res:.3g}")
    blocks, corrections, res, outside = _projection(ident, con.grams, x, min(gamma, 0.0))
    eigs, proj, top = [], [], 1.0
    for (q, _), e in zip(blocks, corrections):
        w = np.linalg.eigvalsh(q)
        eigs.append(w)
        proj.append(float(np.linalg.eigvalsh(q + e)[0]))
        top = max(top, float(np.abs(w).max()))
    eig = np.array([float(min(w[0] for w in eigs)), float(max(w[-1] for w in eigs))])
    proj_eig = min(proj)
    rounding = 8 * np.finfo(float).eps * con.size * top
    exact = outside == 0.0 and proj_eig > rounding
    eig_ok = eig[0] >= -options.psd_tol * (1.0 + max(float(eig[-1]), 0.0))
    res_ok = res <= options.residual_tol * scale
    worst, tol = _sampled_min(ident, options, rng)
    sample_ok = worst >= -tol
    ok = eig_ok and res_ok and sample_ok and (exact or not options.require_exact)
    detail = []
    if not sample_ok:
        detail.append(f"negative at a sampled point ({worst:.3g})")
    if not res_ok:
        detail.append(f"coefficient residual {res:.3g} > {options.residual_tol:g}·{scale:.3g}")
    if not eig_ok:
        detail.append(f"Gram matrix has eigenvalue {eig[0]:.3g} < 0")
    if options.require_exact and not exact:
        detail.append(f"not exact after projection (min eigenvalue {proj_eig:.3g})")
    if con.slack is not None:
        detail.append(f"slack {gamma:.3g}")
    return CheckItem(con.name, "sos", bool(ok), res, float(eig[0]), proj_eig, bool(exact),
                     "; ".join(detail))


def _check_equality(eq: EqualityConstraint, x, options: CheckOptions) -> CheckItem:
    val = eq.expr.at(x)
    res = float(np.abs(val.const).max()) if val.nterms else 0.0
    scale = 1.0 + (np.abs(eq.expr.const).max() if eq.expr.nterms else 0.0)
    ok = res <= options.residual_tol * scale
    return CheckItem(eq.name, "equality", ok, res,
                     detail="" if ok else f"coefficient residual {res:.3g}")


def _check_inequality(ineq: ScalarInequality, x, options: CheckOptions) -> CheckItem:
    val = ineq.expr.at(x)
    v = float(val.const.sum()) if val.nterms else 0.0
    ok = v >= -options.residual_tol * (1.0 + abs(v))
    return CheckItem(ineq.name, "inequality", ok, max(-v, 0.0),
                     detail="" if ok else f"value {v:.3g} < 0")


def _check_psd(name: str, gram: GramHandle, x, options: CheckOptions) -> CheckItem:
    eig = np.linalg.eigvalsh(gram.matrix(x)) if gram.size else np.zeros(1)
    ok = eig[0] >= -options.psd_tol * (1.0 + max(float(eig[-1]), 0.0))
    return CheckItem(name, "psd", bool(ok), min_eig=float(eig[0]), exact=bool(eig[0] >= 0),
                     detail="" if ok else f"smallest eigenvalue {eig[0]:.3g} < 0")


def _check_claim(claim: NonnegativeOn, x, options: CheckOptions, rng) -> CheckItem:
    """Sampling spot-check of "target ≥ 0 on {g ≥ 0, h = 0}"."""
    sos = claim.sos
    if sos is not None:
        gamma = _slack_value(sos, x)
        if gamma > options.residual_tol:
            return CheckItem(claim.name, "claim", False,
                             detail=f"slack {gamma:.3g} > 0: the claim is not certified")
    vars = sos.expr.vars if sos is not None else claim.target.vars
    pts = rng.normal(scale=options.sample_scale, size=(options.samples, len(vars)))
    if claim.eqs:
        # points on {h = 0} are not sampled: check the certified SOS part instead
        values = sos.expr.at(x).evaluate(pts)
        where = "the SOS part of the identity"
    else:
        mask = np.ones(pts.shape[0], dtype=bool)
        for g in claim.ineqs:
            mask &= g.with_vars(vars).evaluate(pts) >= 0
        pts = pts[mask]
        values = claim.target.with_vars(vars).at(x).evaluate(pts) if pts.size else np.zeros(0)
        where = f"{pts.shape[0]} sampled points of the set"
    if values.size == 0:
        return CheckItem(claim.name, "claim", True, detail="no sampled point in the set")
    worst = float(values.min())
    tol = options.residual_tol * (1.0 + float(np.abs(values).max()))
    ok = worst >= -tol
    return CheckItem(claim.name, "claim", ok, max(-worst, 0.0),
                     detail=f"min over {where}: {worst:.3g}" + ("" if ok else " < 0"))

