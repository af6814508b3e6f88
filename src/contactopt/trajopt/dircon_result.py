"""The answer of a (hybrid) DIRCON solve: a piecewise trajectory, one piece per mode.

:class:`DirconResult` holds the knots (t, q, v, u, v̇), per mode the knot forces λ, the
collocation forces λ̄ and corrections γ̄, the relative offsets, and per transition the
impulse Λ; the solver's :class:`~contactopt.trajopt.result.ProgramResult` (status,
residuals by constraint group, the last iterate when it failed). ``interpolate(t)`` is the
cubic Hermite spline of 3.3.1 in each mode (inputs by first-order hold): the nominal for
tracking. ``check()`` recomputes every residual from the model's numeric functions
(:mod:`contactopt.trajopt.dircon_check`) and integrates each mode under the constrained
dynamics with a high-order integrator to measure the true integration error and the drift
off the manifold.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DimensionError, ModelError
from .collocation import hermite
from .result import FromProgram, ProgramResult, read_bundle, write_bundle


@dataclass(frozen=True)
class ModePiece:
    """One mode of the trajectory: its knots and forces."""

    name: str
    active: tuple
    knots: range
    lam: np.ndarray           # N_j × m_j
    lam_c: np.ndarray         # (N_j − 1) × m_j
    gamma_c: np.ndarray       # (N_j − 1) × m_j (zeros unless projection = dircon)
    offset: np.ndarray        # relative rows' offsets c
    h: float


@dataclass(frozen=True)
class DirconResult(FromProgram):
    system_name: str
    q_names: tuple
    projection: str
    modes: tuple              # Mode descriptions (name, active, knots, duration, relative)
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    vdot: np.ndarray
    pieces: tuple
    impulses: tuple           # Λ_j per transition
    program: ProgramResult
    system: object = field(default=None, compare=False, repr=False)
    friction: str = "cone"
    guards: bool = True
    friction_directions: int = 4

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_program(cls, raw: ProgramResult, problem) -> "DirconResult":
        """Split a solved program into per-mode pieces (times, states, inputs, forces,
        impulses)."""
        val = raw.values
        pieces, t, t0 = [], [], 0.0
        for j, m in enumerate(problem.modes):
            ks = problem.knots(j)
            h = float(val[f"h:{j}"].ravel()[0])
            t.append(t0 + h * np.arange(m.knots))
            t0 = t[-1][-1]
            gam = val.get(f"gamma_c:{j}", np.zeros_like(val[f"lambda_c:{j}"]))
            pieces.append(ModePiece(m.name, tuple(m.active), ks, val[f"lambda:{j}"],
                                    val[f"lambda_c:{j}"], gam, val[f"offset:{j}"].ravel(), h))
        imp = tuple(val[f"impulse:{j}"].ravel() for j in range(len(problem.modes) - 1))
        s = problem.system
        return cls(s.name, tuple(s.q_names), problem.projection, tuple(problem.modes),
                   np.concatenate(t), val["q"], val["v"], val["u"], val["vdot"],
                   tuple(pieces), imp, raw, s, problem.friction, problem.guards,
                   problem.friction_directions)

    @property
    def duration(self) -> float:
        """Total duration of the trajectory."""
        return float(self.t[-1] - self.t[0])

    def piece(self, mode) -> ModePiece:
        """The piece of a mode given by name or position."""
        for p in self.pieces:
            if p.name == mode:
                return p
        if isinstance(mode, int):
            return self.pieces[mode]
        raise ModelError(f"no mode {mode!r}; modes are {[p.name for p in self.pieces]}")

    # ------------------------------------------------------------------ interpolation
    def interpolate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, u) at times ``t`` (array): the cubic Hermite spline of each mode; at a
        mode boundary the later mode (post-impact) is used."""
        system = self._need_system("interpolate()")
        t = np.atleast_1d(np.asarray(t, float))
        Q, V, U = (np.zeros((t.size, n)) for n in (self.q.shape[1], self.v.shape[1],
                                                    self.u.shape[1]))
        for i, ti in enumerate(t):
            p, k = self._locate(ti)
            s = (ti - self.t[k]) / p.h
            q0, q1, v0, v1 = self.q[k], self.q[k + 1], self.v[k], self.v[k + 1]
            Q[i] = hermite(s, q0, q1, system.qdot(q0, v0), system.qdot(q1, v1), p.h)[0][0]
            V[i] = hermite(s, v0, v1, self.vdot[k], self.vdot[k + 1], p.h)[0][0]
            U[i] = (1 - s) * self.u[k] + s * self.u[k + 1]
        return Q, V, U

    def _locate(self, ti: float):
        if not self.t[0] - 1e-12 <= ti <= self.t[-1] + 1e-12:
            raise DimensionError(f"time {ti} is outside the trajectory [{self.t[0]}, "
                                 f"{self.t[-1]}]")
        for p in reversed(self.pieces):
            if ti >= self.t[p.knots[0]] - 1e-12 or p is self.pieces[0]:
                k = p.knots[0] + int(np.clip(np.floor((ti - self.t[p.knots[0]]) / p.h),
                                             0, len(p.knots) - 2))
                return p, k
        raise AssertionError("unreachable")

    # ------------------------------------------------------------------ check
    def _need_system(self, what: str):
        if self.system is None:
            raise ModelError(f"{what} needs the ContactSystem: pass system= (a loaded "
                             f"result does not carry its model)")
        return self.system

    def check(self, system=None, *, tol: float = 1e-6, integrate: bool = True):
        """Residuals recomputed from the model and each mode re-integrated (DOP853)."""
        from .dircon_check import check_result

        system = system or self._need_system("check()")
        if system.name != self.system_name or list(system.q_names) != list(self.q_names):
            raise ModelError(f"check(): this result is for model {self.system_name!r}, "
                             f"got {system.name!r}")
        return check_result(self, system, tol=tol, integrate=integrate)

    # ------------------------------------------------------------------ persistence
    def save(self, path):
        """``path.json`` + ``path.npz``; works for a failed solve (the last iterate)."""
        meta = {"kind": "dircon", "system_name": self.system_name,
                "q_names": list(self.q_names), "projection": self.projection,
                "friction": self.friction, "guards": self.guards,
                "friction_directions": self.friction_directions,
                "modes": [{"name": m.name, "active": list(m.active), "knots": m.knots,
                           "duration": m.duration if np.isscalar(m.duration)
                           else list(m.duration),
                           "relative": None if m.relative is None else list(m.relative)}
                          for m in self.modes],
                "program": self.program.to_json()}
        return write_bundle(path, meta, self.program.arrays())

    @classmethod
    def load(cls, path, system) -> "DirconResult":
        """Load a saved result; ``system`` rebuilds the problem layout (shapes checked)."""
        from .dircon import DirconProblem, Mode

        meta, arrays = read_bundle(path)
        if meta.get("kind") != "dircon":
            raise ModelError(f"{path}: not a saved DIRCON result")
        if meta.get("system_name") != system.name:
            raise ModelError(f"{path}: saved for model {meta.get('system_name')!r}, got "
                             f"{system.name!r}")
        try:
            modes = [Mode(str(m["name"]), tuple(m["active"]), int(m["knots"]),
                          m["duration"] if np.isscalar(m["duration"])
                          else tuple(m["duration"]),
                          None if m["relative"] is None else tuple(m["relative"]))
                     for m in meta["modes"]]
        except (KeyError, TypeError, ValueError) as err:
            raise ModelError(f"{path}: malformed mode list: {err!r}") from None
        problem = DirconProblem(system, modes, projection=str(meta["projection"]),
                                friction=str(meta.get("friction", "cone")),
                                guards=bool(meta.get("guards", True)),
                                friction_directions=int(meta.get("friction_directions", 4)))
        raw = ProgramResult.from_json(meta["program"], arrays)
        for name, b in problem.program.blocks.items():
            if name not in raw.values or raw.values[name].shape != (b.copies, b.size):
                raise DimensionError(f"{path}: block {name!r} does not match the modes")
        return cls.from_program(raw, problem)
