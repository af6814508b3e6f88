"""The answer of a contact-implicit solve: a frozen trajectory with its provenance.

:class:`ContactImplicitResult` holds the knots (q, v), the per-step inputs, forces, slacks
and steps, the solver's :class:`~contactopt.trajopt.result.ProgramResult` (status, residuals
by constraint group, iterations, schedule stages), and the mode sequence read from the
forces. ``check(system)`` recomputes every residual of (4.2)–(4.7), (4.18)–(4.19) from the
model's numeric functions and re-simulates the inputs (:mod:`contactopt.trajopt.resim`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError
from ..model import friction_basis_2d
from .complementarity import natural_residual
from .result import FromProgram, ProgramResult, read_bundle, write_bundle

_BLOCKS = ("q", "v", "u", "lambda_n", "lambda_d", "gamma", "lambda_eq", "h")


@dataclass(frozen=True)
class FrictionRows:
    """One frictional contact: its normal row, tangent rows of J_T, cone directions D."""

    name: str
    index: int
    tangent_rows: tuple[int, ...]
    mu: float
    D: np.ndarray             # d × (1 or 2): rows D_iᵀ (planar: [[1], [−1]])
    rows: tuple[int, int]     # its slice of λ_D


@dataclass(frozen=True)
class Layout:
    """Where each contact's variables sit (shared by transcription, check and modes)."""

    contact_names: tuple[str, ...]
    friction: tuple[FrictionRows, ...]
    n_directions: int

    @classmethod
    def of(cls, system, d: int = 4) -> "Layout":
        """Friction layout of a system: the frictional contacts and their polyhedral bases
        (4.18)."""
        rows, start = [], 0
        for c in system.contacts:
            if not c.tangent_rows or c.mu <= 0:
                continue
            D = np.array([[1.0], [-1.0]]) if system.planar else friction_basis_2d(d).T
            rows.append(FrictionRows(c.name, c.index, c.tangent_rows, c.mu, D,
                                     (start, start + D.shape[0])))
            start += D.shape[0]
        return cls(tuple(c.name for c in system.contacts), tuple(rows), start)

    def friction_jacobian(self, J_t: np.ndarray, nv: int) -> np.ndarray:
        """J_D of (4.18): every friction direction's Jacobian stacked."""
        blocks = [f.D @ J_t[list(f.tangent_rows)] for f in self.friction]
        return np.vstack(blocks) if blocks else np.zeros((0, nv))


@dataclass(frozen=True)
class CheckReport:
    """Residuals recomputed without the solver, and the re-simulation's verdict."""

    residuals: dict
    dynamics_residual: float
    complementarity_residual: float
    resim_max_state_error: float | None    # one re-simulated step from every knot
    resim_rollout_error: float | None      # the open-loop rollout from the first knot
    resim_note: str
    tol: float

    @property
    def passed(self) -> bool:
        """True when every recomputed residual is within tolerance."""
        return max(self.residuals.values(), default=0.0) <= self.tol


def worst_check_metrics(reports) -> dict:
    """The study metrics of several CheckReports: the worst of each residual and
    re-simulation error (None when any re-simulation was not possible)."""
    reports = list(reports)

    def worst(values):
        values = list(values)
        return max(values) if None not in values else None

    return {"complementarity_residual": max(r.complementarity_residual for r in reports),
            "dynamics_residual": max(r.dynamics_residual for r in reports),
            "resim_max_state_error": worst(r.resim_max_state_error for r in reports),
            "resim_rollout_error": worst(r.resim_rollout_error for r in reports)}


@dataclass(frozen=True)
class ContactImplicitResult(FromProgram):
    """A contact-implicit trajectory (N steps, N + 1 knots) and how it was found."""

    system_name: str
    q_names: tuple
    contact_names: tuple
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lambda_n: np.ndarray
    lambda_d: np.ndarray
    gamma: np.ndarray
    lambda_eq: np.ndarray
    h: np.ndarray
    program: ProgramResult
    friction_directions: int = 4
    system: object = field(default=None, compare=False, repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_program(cls, raw: ProgramResult, system, layout: Layout, N: int):
        """The trajectory (t, q, v, u, λ, γ) of a solved contact-implicit program."""
        val = raw.values
        h = np.broadcast_to(val["h"].ravel(), (N,)).astype(float)
        d = next((f.D.shape[0] for f in layout.friction if not system.planar), 4)
        return cls(system.name, tuple(system.q_names), layout.contact_names,
                   np.r_[0.0, np.cumsum(h)], val["q"], val["v"], val["u"], val["lambda_n"],
                   val["lambda_d"], val["gamma"], val["lambda_eq"], h, raw, d, system)

    @property
    def N(self) -> int:
        """Number of time steps."""
        return len(self.h)

    def resampled(self, N: int) -> dict:
        """The trajectory's blocks on N steps (linear in normalized time): a warm start.
        ``h`` comes back per step (uniform T/N when N changes)."""
        blocks = {"q": self.q, "v": self.v, "u": self.u, "lambda_n": self.lambda_n,
                  "lambda_d": self.lambda_d, "gamma": self.gamma, "lambda_eq": self.lambda_eq}
        if N == self.N:
            return {**blocks, "h": self.h[:, None]}
        s_old, s_new = np.linspace(0, 1, self.N + 1), np.linspace(0, 1, N + 1)
        out = {}
        for name, arr in blocks.items():
            src, dst = (s_old, s_new) if name in ("q", "v") else (s_old[1:], s_new[1:])
            out[name] = (np.column_stack([np.interp(dst, src, arr[:, j])
                                          for j in range(arr.shape[1])])
                         if arr.shape[1] else np.zeros((len(dst), 0)))
        out["h"] = np.full((N, 1), float(np.sum(self.h)) / N)
        return out

    # ------------------------------------------------------------------ modes
    def modes(self, force_tol: float = 1e-6, speed_tol: float = 1e-6) -> list[tuple[str, ...]]:
        """Per step k = 1 … N and contact: "free", "stick", "slide" (or "active" for a
        frictionless row such as a joint limit), read from λ_N and γ."""
        fric = {f.index: j for j, f in enumerate(Layout.of(self._need_system("modes"),
                                                           self.friction_directions).friction)}
        out = []
        for k in range(self.N):
            row = []
            for i in range(len(self.contact_names)):
                if self.lambda_n[k, i] <= force_tol:
                    row.append("free")
                elif i not in fric:
                    row.append("active")
                else:
                    row.append("slide" if self.gamma[k, fric[i]] > speed_tol else "stick")
            out.append(tuple(row))
        return out

    def mode_changes(self, **tol) -> int:
        """Number of knots at which the active set differs from the previous knot's."""
        m = self.modes(**tol)
        return sum(1 for a, b in zip(m, m[1:]) if a != b)

    # ------------------------------------------------------------------ check
    def _need_system(self, what: str):
        if self.system is None:
            raise ModelError(f"{what} needs the ContactSystem: pass system= (a loaded "
                             f"result does not carry its model)")
        return self.system

    def check(self, system=None, *, tol: float = 1e-6, resimulate: bool = True) -> CheckReport:
        """Recompute every residual from the model's numeric functions; re-simulate."""
        from .residuals import trajectory_residuals
        from .resim import resimulate as resim

        system = system or self._need_system("check()")
        if system.name != self.system_name or list(system.q_names) != list(self.q_names):
            raise ModelError(f"check(): this result is for model {self.system_name!r}, got "
                             f"{system.name!r}")
        layout = Layout.of(system, self.friction_directions)
        res = trajectory_residuals(system, layout, self)
        dyn = max(v for k, v in res.items() if k.startswith("dynamics"))
        comp = max((v for k, v in res.items() if k.startswith("complementarity")), default=0.0)
        sim = resim(system, layout, self) if resimulate else None
        if sim is None:
            return CheckReport(res, dyn, comp, None, None, "re-simulation not requested", tol)
        return CheckReport(res, dyn, comp, sim.step_error, sim.rollout_error, sim.note, tol)

    # ------------------------------------------------------------------ persistence
    def save(self, path) -> None:
        """Write ``path.json`` + ``path.npz``."""
        meta = {"kind": "contact-implicit", "system_name": self.system_name,
                "q_names": list(self.q_names), "contact_names": list(self.contact_names),
                "friction_directions": self.friction_directions,
                "program": self.program.to_json()}
        arrays = {b: np.asarray(getattr(self, b), float) for b in _BLOCKS}
        arrays.update(self.program.arrays())
        write_bundle(path, meta, arrays)

    @classmethod
    def load(cls, path, system=None) -> "ContactImplicitResult":
        """Read a result written by :meth:`save` (validated; never runs code)."""
        meta, arrays = read_bundle(path)
        if meta.get("kind") != "contact-implicit":
            raise ModelError(f"{path}: not a saved contact-implicit result")
        raw = ProgramResult.from_json(meta["program"], arrays)
        missing = [b for b in _BLOCKS if b not in arrays]
        if missing:
            raise ModelError(f"{path}: arrays {missing} are missing")
        N = arrays["h"].shape[0]
        q = arrays["q"]
        if q.ndim != 2 or q.shape[0] != N + 1 or q.shape[1] != len(meta["q_names"]):
            raise ModelError(f"{path}: q has shape {q.shape}, expected ({N + 1}, "
                             f"{len(meta['q_names'])})")
        h = arrays["h"]
        return cls(str(meta["system_name"]), tuple(meta["q_names"]),
                   tuple(meta["contact_names"]), np.r_[0.0, np.cumsum(h)],
                   *(arrays[b] for b in _BLOCKS[:-1]), h, raw,
                   int(meta.get("friction_directions", 4)), system)


def complementarity_rows(system, layout: Layout, q, v, lam_n, lam_d, gamma) -> dict:
    """Natural residuals of (4.3)–(4.6)/(4.18)–(4.19) at one knot, by kind."""
    phi = system.phi(q)
    out = {"normal": natural_residual(phi, lam_n) if phi.size else 0.0}
    if layout.friction:
        J_d = layout.friction_jacobian(system.J_t(q), system.nv)
        Jv = J_d @ v
        cone = np.array([f.mu * lam_n[f.index] - lam_d[f.rows[0]:f.rows[1]].sum()
                         for f in layout.friction])
        slide = np.concatenate([gamma[j] + Jv[f.rows[0]:f.rows[1]]
                                for j, f in enumerate(layout.friction)])
        out["friction_cone"] = natural_residual(cone, gamma)
        out["sliding"] = natural_residual(slide, lam_d)
    return out
