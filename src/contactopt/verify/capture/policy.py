"""Policies and validation by simulation (issue 9, item 5).

:class:`BangBangPolicy` is the synthesized policy of the inner approximations: during a
stepping phase of the k-step basin, u_i = sgn S_k,i(t, x) (7.3.1); at t = T the step s
minimizes the (k−1)-step barrier after the reset, V_{k−1}(0, r(x, s)) over s ∈ [−1, 1];
in the 0-step basin u_i = sgn S_0,i(x) forever. :func:`simulate` integrates the model (RK4,
inputs held over each time step) for many initial states at once and reports which were
*captured*: they never entered a failed state (outside the ball ‖x/scale‖ ≤ R or an
unsafe set) within the horizon.

:func:`policy_family` builds the other policies the outer approximations are tested
against: constant bang-bang inputs, saturated LQR, bang-bang LQR, each with capture-point
stepping (s = (x + ẋ/ω)/r_step, clipped) or none.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.linalg as sla

from .basin import Basin
from .model import CaptureModel

Control = Callable[[float, np.ndarray, int], np.ndarray]   # (t in phase, z, phase) -> u
StepRule = Callable[[np.ndarray, int], np.ndarray]          # (z, phase) -> s


@dataclass(frozen=True)
class SimPolicy:
    """A policy in normalized coordinates: inputs per phase and a step rule."""

    name: str
    control: Control
    step: StepRule | None


class BangBangPolicy:
    """The certified policy of a chain of inner basins [B_0, …, B_N] (module docstring)."""

    def __init__(self, model: CaptureModel, chain: Sequence[Basin], s_grid: int = 401):
        self.model = model.normalized()
        self.chain = list(chain)
        self.S = [[s for s in b.switching] for b in self.chain]
        self.V0 = [b.at_start() for b in self.chain]
        self.s_grid = np.linspace(-1.0, 1.0, s_grid)

    def first_phase(self, z: np.ndarray) -> np.ndarray:
        """The smallest k whose inner basin holds each state (−1: none)."""
        phase = np.full(z.shape[0], -1)
        for k in reversed(range(len(self.chain))):
            phase[self.V0[k].evaluate(z) < self.chain[k].level] = k
        return phase

    def control(self, t: float, z: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """Inputs at time t for states z in phases ``phase`` (bang-bang on the switching
        surfaces)."""
        u = np.zeros((z.shape[0], self.model.m))
        for k in np.unique(phase):
            rows = phase == k
            kk = max(int(k), 0)
            pts = z[rows] if kk == 0 else np.column_stack([z[rows], np.full(rows.sum(), t)])
            u[rows] = np.column_stack([np.sign(s.evaluate(pts)) for s in self.S[kk]])
        return u

    def step(self, z: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """argmin_s V_{k−1}(0, r(z, s)) over the grid, for states in phase k ≥ 1."""
        s = np.zeros(z.shape[0])
        for k in np.unique(phase):
            if k < 1:
                continue
            rows = np.flatnonzero(phase == k)
            best = np.full(rows.size, np.inf)
            for sv in self.s_grid:
                v = self.V0[k - 1].evaluate(self.model.step(z[rows], sv))
                better = v < best
                best[better], s[rows[better]] = v[better], sv
        return s

    def as_sim(self) -> SimPolicy:
        """The policy in the form the capture simulator takes."""
        return SimPolicy("synthesized bang-bang", self.control, self.step)


def simulate(model: CaptureModel, z0: np.ndarray, policy: SimPolicy, phase0: np.ndarray,
             radius: float, horizon: float = 2.0, dt: float = 2e-3) -> np.ndarray:
    """Captured flags for normalized initial states ``z0`` (module docstring). ``phase0``:
    the number of steps each state takes (one step at the end of each phase of T)."""
    m = model.normalized()
    z = np.array(z0, dtype=float)
    phase = np.array(phase0, dtype=int)
    alive = np.ones(z.shape[0], dtype=bool)
    T = m.period
    steps_per_phase = int(round(T / dt))
    total = int(phase.max(initial=0)) * steps_per_phase + int(round(horizon / dt))
    t_phase = 0.0
    for k in range(total):
        u = policy.control(t_phase, z, np.maximum(phase, 0))
        z = _rk4(m, z, u, dt)
        t_phase += dt
        alive &= _safe(m, z, radius)
        z[~alive] = 0.0
        if (k + 1) % steps_per_phase == 0 and np.any(phase > 0):
            stepping = phase > 0
            if policy.step is not None:
                s = policy.step(z[stepping], phase[stepping])
                z[stepping] = m.step(z[stepping], s)
            phase[stepping] -= 1
            t_phase = 0.0
            alive &= _safe(m, z, radius)
    return alive


def _rk4(m: CaptureModel, z, u, dt):
    k1 = m.dynamics(z, u)
    k2 = m.dynamics(z + 0.5 * dt * k1, u)
    k3 = m.dynamics(z + 0.5 * dt * k2, u)
    k4 = m.dynamics(z + dt * k3, u)
    return z + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def _safe(m: CaptureModel, z, radius) -> np.ndarray:
    ok = np.sum(z * z, axis=1) <= radius ** 2
    for zeta in m.unsafe:
        ok &= zeta.evaluate(z) < 0
    return ok


def policy_family(model: CaptureModel) -> list[SimPolicy]:
    """Bang-bang constants, saturated LQR and bang-bang LQR, with capture-point stepping
    and without (normalized coordinates)."""
    m = model.normalized()
    A, B = m.linearization()
    P = sla.solve_continuous_are(A, B, np.eye(m.n), np.eye(m.m) * 0.1)
    K = B.T @ P
    out = []
    controls = {f"constant {c:+.0f}": (lambda c: lambda t, z, ph: np.full((z.shape[0], m.m), c))(c)
                for c in (-1.0, 1.0)}
    controls["lqr"] = lambda t, z, ph: np.clip(-z @ K.T * 10.0, -1.0, 1.0)
    controls["bang-bang lqr"] = lambda t, z, ph: -np.sign(z @ K.T)
    steps = {"no step": None, "capture-point step": _capture_point_step(model)}
    for cname, c in controls.items():
        for sname, s in steps.items():
            out.append(SimPolicy(f"{cname}, {sname}", c, s))
    return out


def _capture_point_step(model: CaptureModel) -> StepRule:
    """s = (x + ẋ/ω)/r_step in physical units (clipped by the model's reset)."""
    p = model.parameters
    w = np.sqrt(p.get("gravity", 9.81) / p.get("height", 1.0))
    r_step = p.get("r_step", 1.0)
    i, j = model.states.index("x"), model.states.index("xd")
    sc = np.asarray(model.scale)

    def rule(z, phase):
        x = z * sc[None, :]
        return np.clip((x[:, i] + x[:, j] / w) / r_step, -1.0, 1.0)

    return rule
