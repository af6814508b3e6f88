"""The result of a verification: the certificate's pieces, its independent check and the
program's size. Frozen; saved as JSON (human-readable metadata) plus NPZ (arrays), loaded
with ``allow_pickle=False`` and validated (DESIGN.md: files from elsewhere are untrusted).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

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
        return self.V is not None and self.check.verified

    def summary(self) -> str:
        return f"{self.kind} for {self.system}: {self.check.summary()}" + (
            f" ({self.message})" if self.message else "")

    # ---- persistence -----------------------------------------------------------------
    def save(self, path) -> Path:
        path = Path(path)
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
        path.with_suffix(".json").write_text(json.dumps(meta, indent=1, default=_plain))
        np.savez(path.with_suffix(".npz"), **arrays)
        return path.with_suffix(".json")

    @staticmethod
    def load(path) -> "Verification":
        path = Path(path)
        meta = json.loads(path.with_suffix(".json").read_text())
        if meta.get("format") != FORMAT:
            raise ModelError(f"{path}: not a saved verification (format "
                             f"{meta.get('format')!r}, expected {FORMAT!r})")
        with np.load(path.with_suffix(".npz"), allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}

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


def _plain(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


__all__ = ["Verification"]
