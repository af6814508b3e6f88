"""Simulation results: frozen, savable (JSON metadata + ``.npz`` arrays), checkable.

Loading never runs code: arrays come from ``np.load(allow_pickle=False)``, metadata from
JSON, and every shape is validated against the metadata before use.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np

from ..bundle import bundle_base, read_bundle, write_bundle
from ..errors import DimensionError, ModelError


class SimStatus(Enum):
    """Outcome of a simulation."""
    COMPLETED = "completed"
    FAILED = "failed"          # a step could not be solved: the result holds the steps before
    EVENT_LIMIT = "event_limit"  # hybrid simulation stopped at max_events (e.g. Zeno)


_ARRAYS = ("t", "q", "v", "u", "lambda_n", "lambda_t", "active", "lcp_iterations",
           "fallback")


@dataclass(frozen=True)
class SimulationResult:
    """A trajectory: N + 1 knots of (t, q, v) and N steps of (u, impulses, active set).

    ``lambda_n`` (N × m) and ``lambda_t`` (N × n_tangent, tangent coordinates of J_T)
    are impulses over each step (force × h) for time stepping, impact impulses for
    hybrid simulation. ``active[k, i]`` is true when unilateral constraint i carried a
    normal impulse in step k. ``fallback[k]`` is true when Lemke failed and projected
    Gauss–Seidel solved step k. ``events`` lists hybrid events as dicts.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lambda_n: np.ndarray
    lambda_t: np.ndarray
    active: np.ndarray
    lcp_iterations: np.ndarray
    fallback: np.ndarray
    status: SimStatus = SimStatus.COMPLETED
    message: str = ""
    system: str = ""
    contact_names: tuple[str, ...] = ()
    method: str = "time-stepping"
    options: dict = field(default_factory=dict)
    events: tuple = ()

    @property
    def success(self) -> bool:
        """True when the simulation ran to its end."""
        return self.status is SimStatus.COMPLETED

    @property
    def n_steps(self) -> int:
        """Number of steps taken (samples minus one)."""
        return len(self.t) - 1

    def energy(self, system) -> np.ndarray:
        """Total energy at every knot (kinetic + potential, springs included)."""
        return np.array([system.energy(q, v) for q, v in zip(self.q, self.v)])

    def active_names(self, k: int) -> list[str]:
        """Names of the constraints active in step k."""
        return [n for n, a in zip(self.contact_names, self.active[k]) if a]

    def check(self, system, *, tol: float = 1e-6) -> dict:
        """Independent checks, recomputed from ``system`` (not from the solver's data).

        Always: shapes, the smallest gap, nonnegative normal impulses. For time
        stepping also the residuals of (3.8)–(3.13) at every step
        (:func:`contactopt.sim.residuals.step_residuals`). ``passed`` is true when
        every residual is within ``tol`` (gaps within ``penetration`` below).
        """
        if self.q.shape[1] != system.nq or self.v.shape[1] != system.nv:
            raise DimensionError(f"this result has nq={self.q.shape[1]}, nv={self.v.shape[1]}"
                                 f"; the system {system.name!r} has nq={system.nq}, "
                                 f"nv={system.nv}")
        phi = np.array([system.phi(q) for q in self.q])
        out = {"min_gap": float(phi.min()) if phi.size else 0.0,
               "normal_impulses_nonnegative": bool(np.all(self.lambda_n >= -tol))}
        passed = out["normal_impulses_nonnegative"]
        if self.method == "time-stepping" and self.n_steps:
            from .residuals import step_residuals
            res = step_residuals(system, self)
            out.update(res)
            passed = passed and all(v <= tol for v in res.values())
        out["passed"] = bool(passed)
        return out

    # ------------------------------------------------------------------ files
    def save(self, path) -> Path:
        """Write ``path.json`` (metadata) and ``path.npz`` (arrays); returns the json path."""
        meta = {"kind": "SimulationResult", "status": self.status.value,
                "message": self.message, "system": self.system,
                "contact_names": list(self.contact_names), "method": self.method,
                "options": self.options, "events": list(self.events),
                "shapes": {k: list(np.shape(getattr(self, k))) for k in _ARRAYS}}
        return write_bundle(path, meta, {k: getattr(self, k) for k in _ARRAYS}, indent=2,
                            lenient=True)

    @classmethod
    def load(cls, path) -> "SimulationResult":
        """Read a result written by :meth:`save` (validated; never runs code)."""
        base = bundle_base(path)
        meta, arrays = read_bundle(base, what="saved SimulationResult", key="kind",
                                   expected="SimulationResult", required=_ARRAYS)
        shapes = meta.get("shapes", {})
        if not isinstance(shapes, dict):
            raise ModelError(f"{base}.json: 'shapes' must map array names to shapes")
        arrays = {k: arrays[k] for k in _ARRAYS}
        for k, shape in shapes.items():
            if k in arrays and list(arrays[k].shape) != list(shape):
                raise DimensionError(f"{base}.npz: array {k} has shape {arrays[k].shape}, "
                                     f"metadata says {tuple(shape)}")
        n = arrays["t"].shape[0]
        if arrays["q"].shape[0] != n or arrays["v"].shape[0] != n:
            raise DimensionError(f"{base}.npz: t, q and v must have the same number of knots")
        try:
            status = SimStatus(meta["status"])
        except (KeyError, ValueError):
            raise ModelError(f"{base}.json: unknown status {meta.get('status')!r}") from None
        return cls(**arrays, status=status, message=str(meta.get("message", "")),
                   system=str(meta.get("system", "")),
                   contact_names=tuple(str(c) for c in meta.get("contact_names", ())),
                   method=str(meta.get("method", "")), options=dict(meta.get("options", {})),
                   events=tuple(meta.get("events", ())))
