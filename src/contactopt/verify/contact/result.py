"""The result of a verification: the certificate's pieces, its independent check and the
program's size. Frozen; saved as JSON (human-readable metadata) plus NPZ (arrays), loaded
with ``allow_pickle=False`` and validated (DESIGN.md: files from elsewhere are untrusted).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...bundle import read_bundle, write_bundle
from ...errors import ModelError
from ...sos import Poly
from .certify import CertificateCheck, ConditionCheck

FORMAT = "contactopt.verify.contact/1"


@dataclass(frozen=True)
class Verification:
    """A verification outcome. ``verified`` is true only when the solver reported the
    program solved *and* every condition passed the independent check."""

    kind: str
    system: str
    V: Poly | None
    check: CertificateCheck
    G_I: np.ndarray | None = None
    G_O: np.ndarray | None = None
    rho: float = math.nan
    u: tuple = ()
    size: dict = field(default_factory=dict)
    solve_time_s: float = 0.0
    build_time_s: float = 0.0
    history: tuple = ()
    message: str = ""

    @property
    def verified(self) -> bool:
        """True when a V was found and its independent check passed."""
        return self.V is not None and self.check.verified

    def summary(self) -> str:
        """One line: kind, system and the check's verdict."""
        return f"{self.kind} for {self.system}: {self.check.summary()}" + (
            f" ({self.message})" if self.message else "")

    # ---- persistence -----------------------------------------------------------------
    def save(self, path) -> Path:
        """Write ``path.json`` (metadata, conditions' verdicts) + ``path.npz`` (V, u, G_I,
        G_O)."""
        arrays, polys = {}, {}
        for key, p in [("V", self.V)] + [(f"u{k}", p) for k, p in enumerate(self.u)]:
            if p is not None:
                arrays[f"{key}.exps"], arrays[f"{key}.const"] = p.exps, p.const
                polys[key] = list(p.vars)
        for key in ("G_I", "G_O"):
            value = getattr(self, key)
            if value is not None:
                arrays[key] = np.asarray(value, float)
        meta = {"format": FORMAT, "kind": self.kind, "system": self.system,
                "verified": self.verified, "rho": None if math.isnan(self.rho) else self.rho,
                "polys": polys, "n_u": len(self.u), "size": self.size,
                "solve_time_s": self.solve_time_s, "build_time_s": self.build_time_s,
                "history": list(self.history), "message": self.message,
                "status": self.check.status,
                "conditions": [c.__dict__ for c in self.check.conditions]}
        return write_bundle(path, meta, arrays)

    @staticmethod
    def load(path) -> "Verification":
        """Read a verification written by :meth:`save` (validated; never runs code)."""
        meta, arrays = read_bundle(path, what="saved verification", key="format",
                                   expected=FORMAT)
        try:
            return Verification._from_saved(path, meta, arrays)
        except (KeyError, TypeError, ValueError) as err:
            raise ModelError(f"{path}: saved verification is malformed: {err!r}") from None

    @staticmethod
    def _from_saved(path, meta: dict, arrays: dict) -> "Verification":

        def poly(key):
            if key not in meta["polys"]:
                return None
            vars = tuple(str(v) for v in meta["polys"][key])
            exps, const = arrays[f"{key}.exps"], arrays[f"{key}.const"]
            if exps.ndim != 2 or exps.shape != (const.size, len(vars)):
                raise ModelError(f"{path}: polynomial {key} has exponents of shape "
                                 f"{exps.shape} for {const.size} terms in {len(vars)} vars")
            return Poly(vars, exps.astype(np.int64), const)

        conds = tuple(ConditionCheck(**{k: c[k] for k in ("name", "passed", "margin",
                                                          "residual", "detail")})
                      for c in meta["conditions"])
        rho = meta.get("rho")
        return Verification(meta["kind"], meta["system"], poly("V"),
                            CertificateCheck(meta["status"], conds), arrays.get("G_I"),
                            arrays.get("G_O"), math.nan if rho is None else float(rho),
                            tuple(poly(f"u{k}") for k in range(int(meta["n_u"]))),
                            dict(meta["size"]), float(meta["solve_time_s"]),
                            float(meta["build_time_s"]), tuple(meta["history"]),
                            meta["message"])


__all__ = ["Verification"]
