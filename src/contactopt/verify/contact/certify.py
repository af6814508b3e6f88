"""Independent checks of a solved verification program, per thesis condition.

A program the solver reports feasible is *verified* only when the SOS engine's
``check()`` passes every identity and Gram matrix and, in addition, every S-procedure
multiplier's Gram matrix is PSD, at the decision vector projected onto the PSD
cones (:func:`project_psd`) (the engine's ``check()`` samples a claim but does not
look at the multipliers' Gram matrices, and a multiplier with a negative eigenvalue
breaks the S-procedure argument (3.22)–(3.24)). Each failure names the condition of the
thesis it belongs to and its margin (smallest eigenvalue, or residual).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...sos.monomials import triu_indices_colmajor
from ...sos.options import CheckOptions, SolveStatus


@dataclass(frozen=True)
class ConditionCheck:
    """The outcome for one condition: ``margin`` is the smallest Gram eigenvalue over its
    SOS part and multipliers at the solver's point (before the PSD projection);
    ``residual`` the largest identity residual at the projected point."""

    name: str
    passed: bool
    margin: float
    residual: float
    detail: str = ""


@dataclass(frozen=True)
class CertificateCheck:
    """Per-condition outcomes; ``clipped`` is the largest eigenvalue clipped by the PSD
    projection and ``x`` the projected decision vector the checks were made at."""

    status: str
    conditions: tuple
    clipped: float = 0.0
    x: np.ndarray | None = None

    @property
    def verified(self) -> bool:
        """True when the solve succeeded and every condition passed the independent check."""
        return self.status in ("solved", "inaccurate") and all(c.passed for c in
                                                                self.conditions)

    def failures(self) -> list[ConditionCheck]:
        """The conditions that failed."""
        return [c for c in self.conditions if not c.passed]

    @property
    def worst_margin(self) -> float:
        """Smallest margin over the conditions (negative: a failure)."""
        return min((c.margin for c in self.conditions), default=float("nan"))

    def summary(self) -> str:
        """One line of verdict, naming failed conditions and their margins."""
        if self.verified:
            return f"verified ({len(self.conditions)} conditions, smallest margin " \
                   f"{self.worst_margin:.3g})"
        bad = self.failures()
        if self.status not in ("solved", "inaccurate"):
            return f"unverified: solver status {self.status}"
        return "unverified: " + "; ".join(f"{c.name} (margin {c.margin:.3g}, residual "
                                          f"{c.residual:.3g}: {c.detail})" for c in bad)


def _blocks(con) -> list:
    """The Gram blocks of an SOS constraint (one matrix, or sign-symmetry blocks)."""
    if con is None:
        return []
    return list(con.grams) if hasattr(con, "grams") else [con.gram]


def _grams(result):
    grams = [g for c in result.sos_constraints for g in _blocks(c)]
    grams += [p.gram for p in result.psd_constraints]
    grams += [g for c in result.claims for g in c.sigma_grams]
    return grams


def project_psd(result) -> tuple[np.ndarray, float]:
    """The decision vector with every Gram matrix replaced by its nearest PSD matrix
    (eigenvalues clipped at 0), and the largest clipped amount. An interior-point solver
    ends slightly outside the cone; the projected matrices are PSD by construction, so
    the certificate is then judged by its identity residuals alone, recomputed."""
    x = np.array(result.x, dtype=float, copy=True)
    worst = 0.0
    for gram in _grams(result):
        if gram.size == 0:
            continue
        q = gram.matrix(x)
        w, U = np.linalg.eigh(q)
        if w[0] >= 0:
            continue
        worst = max(worst, float(-w[0]))
        q = (U * np.maximum(w, 0.0)) @ U.T
        rows, cols = triu_indices_colmajor(gram.size)
        x[gram.start:gram.start + gram.n_entries] = q[rows, cols]
    return x, worst


def certify(result, imposed: dict, options: CheckOptions | None = None,
            trivial: tuple = (), images: tuple = ()) -> CertificateCheck:
    """Check ``result`` (an SosResult) condition by condition; ``imposed`` maps a
    condition's name to its :class:`~.conditions.Imposed`. The Gram matrices are first
    projected onto the PSD cone (:func:`project_psd`); the check then recomputes every
    identity residual at the projected point. ``images`` lists (condition, the imposed
    condition it mirrors, relative R-odd part of V): such a condition passes when its
    original passes and V is invariant (odd part ≤ 1e-9, see :mod:`.symmetry`)."""
    options = CheckOptions() if options is None else options
    x, clipped = project_psd(result)
    x_solver = result.x
    result = replace(result, x=x)
    report = result.check(options)
    by_name = {item.name: item for item in report.items}
    out, used = [], set()
    for name, imp in imposed.items():
        handle = imp.handle
        prefix = handle.name
        items = [i for k, i in by_name.items() if k == prefix or k.startswith(prefix + ".")]
        used.update(i.name for i in items)
        passed = all(i.passed for i in items)
        details = [f"{i.name}: {i.detail}" for i in items if not i.passed and i.detail]
        eigs = []
        own = [(None, g) for g in _blocks(handle.sos)]
        mult = [(label, g) for label, gs in imp.grams for g in gs]
        for label, gram in own + mult:
            if gram.size:
                eigs.append(float(np.linalg.eigvalsh(gram.matrix(x_solver))[0]))
            ev = np.linalg.eigvalsh(gram.matrix(result.x)) if gram.size else np.zeros(1)
            if label is not None and ev[0] < -options.psd_tol * (1.0 + max(float(ev[-1]),
                                                                         0.0)):
                passed = False
                details.append(f"multiplier of '{label}' has eigenvalue {ev[0]:.3g}")
        if imp.symmetrized > 1e-9:
            passed = False
            details.append(f"the data are not invariant under the reflection (odd part "
                           f"{imp.symmetrized:.3g})")
        residual = max((i.residual for i in items), default=0.0)
        out.append(ConditionCheck(name, bool(passed), min(eigs) if eigs else 0.0,
                                  float(residual), "; ".join(details)))
    out += [ConditionCheck(name, True, float("inf"), 0.0, "identically zero: holds exactly")
            for name in trivial]
    by_name_out = {c.name: c for c in out}
    for name, original, odd in images:
        ref = by_name_out.get(original)
        ok = ref is not None and ref.passed and odd <= 1e-9
        out.append(ConditionCheck(name, bool(ok), ref.margin if ref else float("nan"),
                                  ref.residual if ref else float("nan"),
                                  f"mirror image of '{original}' (V's odd part {odd:.3g})"))
    rest = [i for k, i in by_name.items() if k not in used]
    for item in rest:
        margin = item.min_eig if np.isfinite(item.min_eig) else -item.residual
        out.append(ConditionCheck(item.name, item.passed, float(margin), item.residual,
                                  item.detail))
    status = result.status.value if isinstance(result.status, SolveStatus) else str(
        result.status)
    return CertificateCheck(status, tuple(out), clipped, x)


__all__ = ["CertificateCheck", "ConditionCheck", "certify"]
