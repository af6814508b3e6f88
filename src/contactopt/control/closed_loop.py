"""Closed-loop execution: a controller in the time-stepping simulator (3.7)–(3.13).

:func:`run_closed_loop` runs ``contactopt.sim``'s time stepper with the controller called
at a chosen control rate (zero-order hold between calls), optional disturbance impulses,
and returns a :class:`ClosedLoopResult`: the executed simulation, the nominal sampled at
the same times, the controller's statistics (QP solve times, failures, contact counts),
and tracking errors. Results save to JSON + ``.npz`` and load without running code.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..bundle import bundle_base, read_bundle, write_bundle
from ..errors import DimensionError, SolveError
from ..model import ContactSystem
from ..sim import Disturbance, SimulationResult, TimeStepper, TimeSteppingOptions
from .nominal import Nominal


class SampledController:
    """Zero-order hold: calls ``controller`` every ``1/rate`` seconds, holds u between."""

    def __init__(self, controller, rate: float | None, t0: float = 0.0):
        if rate is not None and not rate > 0:
            raise DimensionError(f"control rate must be positive (Hz), got {rate}")
        self.controller = controller
        self.period = None if rate is None else 1.0 / rate
        self._next = t0
        self._u = None

    def __call__(self, t: float, q, v) -> np.ndarray:
        if self._u is None or self.period is None or t >= self._next - 1e-9:
            self._u = np.asarray(self.controller(t, q, v), float)
            if self.period is not None:
                while self._next <= t + 1e-9:
                    self._next += self.period
        return self._u


@dataclass(frozen=True)
class ClosedLoopResult:
    """Executed vs nominal: ``sim`` (t, q, v, u, impulses) and the nominal at ``sim.t``."""

    sim: SimulationResult
    q_nominal: np.ndarray
    v_nominal: np.ndarray
    u_nominal: np.ndarray
    control_rate: float
    stats: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """Simulation sample times."""
        return self.sim.t

    def position_error(self) -> np.ndarray:
        """Executed minus nominal configuration at every sample (samples x nq)."""
        return self.sim.q - self.q_nominal

    def max_abs_error(self, index: int) -> float:
        """Largest absolute tracking error of configuration coordinate ``index``."""
        return float(np.abs(self.position_error()[:, index]).max())

    def min_gap(self, system: ContactSystem) -> float:
        """The smallest gap φ over the run, recomputed from the model (penetration < 0)."""
        return float(min(system.phi(q).min(initial=np.inf) for q in self.sim.q))

    def qp_solve_times(self) -> np.ndarray:
        """Wall time of each QP solve (s); empty for controllers without a QP."""
        return np.asarray(self.stats.get("qp_solve_time", ()), float)

    def save(self, path) -> Path:
        """Write the simulation (``NAME_sim``) and the nominal and controller statistics
        (``NAME.json`` + ``NAME.npz``); returns the JSON path."""
        base = bundle_base(path)
        self.sim.save(base.with_name(base.name + "_sim"))
        arrays = dict(q_nominal=self.q_nominal, v_nominal=self.v_nominal,
                      u_nominal=self.u_nominal, **self.stats)
        meta = {"kind": "ClosedLoopResult", "control_rate": self.control_rate,
                "stats": sorted(self.stats)}
        return write_bundle(base, meta, arrays, indent=None)

    @classmethod
    def load(cls, path) -> "ClosedLoopResult":
        """Read a result written by :meth:`save` (validated; never runs code)."""
        base = bundle_base(path)
        meta, arrays = read_bundle(base, what="saved ClosedLoopResult", key="kind",
                                   expected="ClosedLoopResult",
                                   required=("q_nominal", "v_nominal", "u_nominal"))
        sim = SimulationResult.load(base.with_name(base.name + "_sim"))
        for k in ("q_nominal", "v_nominal"):
            if arrays[k].shape != getattr(sim, k[0]).shape:
                raise DimensionError(f"{base}.npz: {k} is not shaped like the simulation")
        stats = {k: arrays[k] for k in meta.get("stats", []) if k in arrays}
        return cls(sim, arrays["q_nominal"], arrays["v_nominal"], arrays["u_nominal"],
                   float(meta.get("control_rate", 0.0)), stats)


def run_closed_loop(system: ContactSystem, controller, nominal: Nominal, *,
                    duration: float | None = None, h: float = 1e-3,
                    control_rate: float | None = 500.0, disturbances=(), q0=None, v0=None,
                    stepper: TimeStepper | None = None, keep_failure: bool = False,
                    **sim_options) -> ClosedLoopResult:
    """Run ``controller(t, q, v)`` at ``control_rate`` Hz (None: every step) in the time
    stepper from the nominal's first state (or q0, v0) for ``duration`` (default: the
    nominal's). ``disturbances`` are :class:`~contactopt.sim.Disturbance` impulses.
    ``keep_failure``: when a time step fails (its LCP unsolved, e.g. after a fall) and
    the stepper's error carries the motion up to it, return that motion (``sim.status``
    FAILED, ``sim.message`` saying why) instead of raising, so the run can be judged."""
    t0 = float(nominal.t[0])
    duration = nominal.duration if duration is None else float(duration)
    q0 = nominal.q[0] if q0 is None else np.asarray(q0, float)
    v0 = nominal.v[0] if v0 is None else np.asarray(v0, float)
    stepper = stepper or TimeStepper(system, TimeSteppingOptions(h=h, **sim_options))
    sampled = SampledController(controller, control_rate, t0)
    disturbances = [d if isinstance(d, Disturbance) else Disturbance(*d)
                    for d in disturbances]
    try:
        sim = stepper.simulate(q0, v0, duration, controller=sampled,
                               disturbances=disturbances, t0=t0)
    except SolveError as err:
        if not (keep_failure and isinstance(err.last_iterate, SimulationResult)):
            raise
        sim = err.last_iterate
    samples = [nominal.sample(t) for t in sim.t]
    stats = controller.stats.arrays() if hasattr(controller, "stats") else {}
    return ClosedLoopResult(sim, np.array([s[0] for s in samples]),
                            np.array([s[1] for s in samples]),
                            np.array([s[2] for s in samples]),
                            float(control_rate or 1.0 / stepper.options.h), stats)


def absolute_work(system: ContactSystem, t, v, u) -> float:
    """∫ Σ_j |u_j q̇_j| dt over the actuated joints (rates Bᵀv, averaged over each step);
    ``u`` holds one input per step (len(t) − 1 rows), ``v`` one velocity per knot."""
    t, v, u = np.asarray(t, float), np.asarray(v, float), np.asarray(u, float)
    B = np.asarray(system.B, float).reshape(system.nv, system.nu)
    n = min(len(t) - 1, len(u))
    rates = 0.5 * (v[1:n + 1] + v[:n]) @ B
    return float(np.sum(np.abs(u[:n] * rates).sum(axis=1) * np.diff(t)[:n]))


def cost_of_transport(system: ContactSystem, t, q, v, u, *, distance_index: int = 0) -> float:
    """Mechanical cost of transport (5.4.1): ∫ |work| dt / (M g d), M the total mass and d
    the distance travelled by coordinate ``distance_index`` (the base x)."""
    mass = sum(b.mass for b in system.tree.bodies)
    d = abs(float(q[-1][distance_index] - q[0][distance_index]))
    if d <= 0:
        raise DimensionError("the cost of transport needs a nonzero distance travelled")
    return absolute_work(system, t, v, u) / (mass * system.tree.gravity * d)
