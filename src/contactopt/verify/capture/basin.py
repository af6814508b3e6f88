"""A certified N-step basin: the polynomial that describes it, its certificate, and the
independent re-check (DESIGN.md: results are frozen, savable, checkable).

An inner basin is {x : V_N(0, x / scale) < level} (7.3.1): every state in it is captured
within N steps by the bang-bang policy of its switching surfaces S. An outer basin is
{x : V_N(0, x / scale) ≥ −δ, ‖x / scale‖ ≤ R} (7.3.2): no state outside it is N-step
capturable (failed states are those leaving the ball X = B_R). δ (:attr:`Basin.tolerance`)
is the check's resolution: the re-check accepts coefficient residuals of
``CheckOptions.residual_tol`` relative to 1 + the largest coefficient, so values of V
below that are not certified, neither their sign. A V that vanishes to within δ
(:attr:`Basin.resolved` false: (O2) solutions V ≡ 0 up to solver noise, measured at
1e-9) certifies nothing, and its outer basin is all of X, as the rule gives; read with
δ = 0 the noise looked like a boundary (capture-impacts at degree 6: states captured
outside it). The polynomials are over
the normalized state (and ``t`` for N ≥ 1); ``scale`` maps physical states to it.

A basin is *verified* only when its saved certificate passes
:meth:`~contactopt.sos.certificate.SosResult.check` (Gram matrices PSD, identities hold)
— the certificate is re-checked after loading, never trusted from the file.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...bundle import read_bundle, write_bundle
from ...errors import ModelError
from ...sos import CheckOptions, Poly
from ...sos.certificate import CertificateReport, SosResult
from .model import TIME_VAR

FORMAT = "contactopt.capture.basin/1"
RESOLUTION = CheckOptions().residual_tol   # the check's relative coefficient tolerance


@dataclass(frozen=True)
class Basin:
    """One inner or outer approximation of the N-step viable-capture basin."""

    kind: str                    # "inner" or "outer"
    steps: int                   # N
    model: str
    states: tuple
    scale: tuple
    value: Poly                  # V_N over states (+ t when time-varying), normalized
    level: float                 # inner: V < level; outer: V ≥ level (= 0)
    radius: float                # the ball X = B_R of the normalized state
    certificate: SosResult | None
    report: CertificateReport | None
    switching: tuple = ()        # inner: S_i over the same variables (u_i = sgn S_i)
    degrees: dict = field(default_factory=dict)
    solve_time_s: float = 0.0
    message: str = ""
    history: tuple = ()
    slack: float = float("nan")  # inner: γ of the certifying program (must be < 0)

    @property
    def time_varying(self) -> bool:
        """True when the basin's function depends on time within the step (an N-step funnel).
        True when the basin's function depends on time within the step (an N-step funnel)."""
        return TIME_VAR in self.value.vars and self.value.degree_in(TIME_VAR) > 0

    @property
    def verified(self) -> bool:
        """True when the certificate re-checks and the strict-feasibility slack is negative."""
        strict = not np.isfinite(self.slack) or self.slack < 0.0
        return self.report is not None and self.report.valid and strict

    @property
    def tolerance(self) -> float:
        """δ of an outer basin {V ≥ −δ}: ``RESOLUTION`` (1 + largest |coefficient| of V), the
        size of a value the certificate check cannot tell from 0 (module docstring); 0 for
        inner basins (their level is strict: the bisection on it keeps the slack γ < 0)."""
        if self.kind != "outer":
            return 0.0
        return RESOLUTION * (1.0 + float(np.abs(self.value.const).max(initial=0.0)))

    @property
    def resolved(self) -> bool:
        """False when V vanishes to within :attr:`tolerance` (every coefficient below it):
        such an outer certificate is valid but trivial (its basin is all of X)."""
        return self.kind != "outer" or float(np.abs(self.value.const).max(initial=0.0)) > \
            self.tolerance

    def start_minimum(self) -> float:
        """min over z of V_N(0, z) for a V of degree ≤ 2 in the states (exact: the
        stationary point of the quadratic; −inf when it is unbounded below). An inner
        basin with ``start_minimum() >= level`` is the empty set: a certificate of nothing
        (the free-constant 1-step funnels of the extended models, docs/capture.md).
        Raises ModelError for a V of higher degree in the states."""
        V = self.at_start()
        n = len(self.states)
        e = np.asarray(V.exps, dtype=int)
        if e.size and e.sum(axis=1).max() > 2:
            raise ModelError(f"start_minimum: V of the {self.kind} {self.steps}-step basin "
                             f"of {self.model} has degree {int(e.sum(axis=1).max())} > 2")
        c, b, H = 0.0, np.zeros(n), np.zeros((n, n))
        for ex, a in zip(e, np.asarray(V.const, dtype=float)):
            idx = [i for i in range(n) for _ in range(ex[i])]
            if not idx:
                c += a
            elif len(idx) == 1:
                b[idx[0]] += a
            else:                               # a z_i z_j: H_ij + H_ji = 2a (i ≠ j)
                H[idx[0], idx[1]] += a
                H[idx[1], idx[0]] += a
        w, Q = np.linalg.eigh(H)                # V = c + bᵀz + zᵀ(H/2)z
        bq = Q.T @ b
        if np.any((w <= 1e-12 * max(1.0, np.abs(w).max())) & (np.abs(bq) > 1e-12)) \
                or np.any(w < -1e-12 * max(1.0, np.abs(w).max())):
            return -np.inf
        keep = w > 1e-12 * max(1.0, np.abs(w).max())
        return float(c - 0.5 * np.sum(bq[keep] ** 2 / w[keep]))

    def at_start(self) -> Poly:
        """V_N(0, z) over the states only."""
        return _at_time(self.value, 0.0, self.states)

    def at_time(self, t: float) -> Poly:
        """The basin's function with time fixed to t (a polynomial in the states)."""
        return _at_time(self.value, t, self.states)

    def normalize(self, x) -> np.ndarray:
        """States divided by the basin's scaling (the coordinates its polynomial is written
        in)."""
        x = np.asarray(x, dtype=float)
        x = x.reshape(1, -1) if x.ndim == 1 else x
        return x / np.asarray(self.scale)[None, :]

    def contains(self, x) -> np.ndarray:
        """Membership of physical states (rows of ``x``) at t = 0."""
        z = self.normalize(x)
        v = self.at_start().evaluate(z)
        if self.kind == "inner":
            return v < self.level
        return (v >= self.level - self.tolerance) & (np.sum(z * z, axis=1) <= self.radius ** 2)

    def recheck(self, options: CheckOptions | None = None) -> CertificateReport:
        """Re-run the certificate's independent check (3.25)–(3.26)."""
        if self.certificate is None:
            raise ModelError(f"{self.kind} {self.steps}-step basin of {self.model} has no "
                             "certificate to check")
        return self.certificate.check(options)

    # ---- persistence -----------------------------------------------------------------
    def save(self, path) -> Path:
        """``path``.json (metadata), ``path``.npz (polynomials) and the certificate as
        ``path``.cert.json/.npz. Returns the JSON path."""
        path = Path(path).with_suffix(".json")
        arrays = {}
        polys = {"value": self.value, **{f"switching{i}": s for i, s in
                                         enumerate(self.switching)}}
        for key, p in polys.items():
            arrays[key + ".exps"] = p.exps
            arrays[key + ".const"] = p.const
        meta = {"format": FORMAT, "kind": self.kind, "steps": self.steps, "model": self.model,
                "states": list(self.states), "scale": list(self.scale), "level": self.level,
                "radius": self.radius, "degrees": self.degrees,
                "solve_time_s": self.solve_time_s, "message": self.message,
                "slack": self.slack if np.isfinite(self.slack) else None,
                "vars": {k: list(p.vars) for k, p in polys.items()},
                "n_switching": len(self.switching), "verified": self.verified,
                "history": [list(h) for h in self.history]}
        cert = None
        if self.certificate is not None:
            cert = self.certificate.save(path.with_name(path.stem + ".cert.json"))
            meta["certificate"] = cert.name
        return write_bundle(path, meta, arrays)

    @staticmethod
    def load(path, options: CheckOptions | None = None) -> "Basin":
        """Load a saved basin and re-check its certificate (never trusted from the file)."""
        path = Path(path).with_suffix(".json")
        meta, arrays = read_bundle(path, what="saved capture basin", key="format",
                                   expected=FORMAT)
        try:
            def poly(key):
                vars = tuple(str(v) for v in meta["vars"][key])
                exps, const = arrays[key + ".exps"], arrays[key + ".const"]
                if exps.ndim != 2 or exps.shape != (const.size, len(vars)):
                    raise ModelError(f"{path}: polynomial {key!r} has inconsistent shapes")
                return Poly(vars, exps, const)

            value = poly("value")
            switching = tuple(poly(f"switching{i}") for i in range(int(meta["n_switching"])))
            cert = report = None
            if meta.get("certificate"):
                cert = SosResult.load(path.with_name(str(meta["certificate"])))
                report = cert.check(options)
            return Basin(str(meta["kind"]), int(meta["steps"]), str(meta["model"]),
                         tuple(meta["states"]), tuple(float(s) for s in meta["scale"]), value,
                         float(meta["level"]), float(meta["radius"]), cert, report, switching,
                         dict(meta["degrees"]), float(meta["solve_time_s"]),
                         str(meta["message"]), tuple(tuple(h) for h in meta["history"]),
                         float("nan") if meta.get("slack") is None else float(meta["slack"]))
        except (KeyError, TypeError, ValueError) as err:
            raise ModelError(f"{path}: malformed basin ({err})") from err


def _at_time(p: Poly, t: float, states: tuple) -> Poly:
    if TIME_VAR in p.vars:
        p = p.subs({TIME_VAR: float(t)})
    return p.with_vars(tuple(states))
