"""Independent checks of a solved verification program, per thesis condition.

A program the solver reports feasible is *verified* only when the SOS engine's
``check()`` passes every identity and Gram matrix and, in addition, every S-procedure
multiplier's Gram matrix is PSD (the engine's ``check()`` samples a claim but does not
look at the multipliers' Gram matrices, and a multiplier with a negative eigenvalue
breaks the S-procedure argument (3.22)–(3.24)). Each failure names the condition of the
thesis it belongs to and its margin (smallest eigenvalue, or residual).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...sos.options import CheckOptions, SolveStatus


@dataclass(frozen=True)
class ConditionCheck:
    """The outcome for one condition: ``margin`` is the smallest Gram eigenvalue over its
    SOS part and multipliers (≥ −tolerance to pass); ``residual`` the identity residual."""

    name: str
    passed: bool
    margin: float
    residual: float
    detail: str = ""


@dataclass(frozen=True)
class CertificateCheck:
    status: str
    conditions: tuple

    @property
    def verified(self) -> bool:
        return self.status in ("solved", "inaccurate") and all(c.passed for c in
                                                                self.conditions)

    def failures(self) -> list[ConditionCheck]:
        return [c for c in self.conditions if not c.passed]

    @property
    def worst_margin(self) -> float:
        return min((c.margin for c in self.conditions), default=float("nan"))

    def summary(self) -> str:
        if self.verified:
            return f"verified ({len(self.conditions)} conditions, smallest margin " \
                   f"{self.worst_margin:.3g})"
        bad = self.failures()
        if self.status not in ("solved", "inaccurate"):
            return f"unverified: solver status {self.status}"
        return "unverified: " + "; ".join(f"{c.name} (margin {c.margin:.3g}, residual "
                                          f"{c.residual:.3g}: {c.detail})" for c in bad)


def certify(result, imposed: dict, options: CheckOptions | None = None) -> CertificateCheck:
    """Check ``result`` (an SosResult) condition by condition; ``imposed`` maps a
    condition's name to its :class:`~.conditions.Imposed` (or to a raw SOS handle name)."""
    options = CheckOptions() if options is None else options
    report = result.check(options)
    by_name = {item.name: item for item in report.items}
    out, used = [], set()
    for name, imp in imposed.items():
        handle = imp.handle
        prefix = handle.name
        items = [i for k, i in by_name.items() if k == prefix or k.startswith(prefix + ".")]
        used.update(i.name for i in items)
        eigs = [i.min_eig for i in items if np.isfinite(i.min_eig)]
        passed = all(i.passed for i in items)
        details = [f"{i.name}: {i.detail}" for i in items if not i.passed and i.detail]
        for k, gram in enumerate(handle.sigma_grams):
            q = gram.matrix(result.x)
            if q.size == 0:
                continue
            ev = np.linalg.eigvalsh(q)
            eigs.append(float(ev[0]))
            if ev[0] < -options.psd_tol * (1.0 + max(float(ev[-1]), 0.0)):
                passed = False
                label = list(imp.multipliers)[k] if k < len(imp.multipliers) else str(k)
                details.append(f"multiplier of '{label}' has eigenvalue {ev[0]:.3g}")
        residual = max((i.residual for i in items), default=0.0)
        out.append(ConditionCheck(name, bool(passed), min(eigs) if eigs else 0.0,
                                  float(residual), "; ".join(details)))
    rest = [i for k, i in by_name.items() if k not in used]
    for item in rest:
        margin = item.min_eig if np.isfinite(item.min_eig) else -item.residual
        out.append(ConditionCheck(item.name, item.passed, float(margin), item.residual,
                                  item.detail))
    status = result.status.value if isinstance(result.status, SolveStatus) else str(
        result.status)
    return CertificateCheck(status, tuple(out))


__all__ = ["CertificateCheck", "ConditionCheck", "certify"]
