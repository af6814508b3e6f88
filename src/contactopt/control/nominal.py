"""The nominal trajectory a controller tracks: plain arrays plus the mode schedule.

A :class:`Nominal` holds samples (t, q, v, u), optional forces, and per sample the
:class:`~contactopt.control.linearize.ActiveSet` of constraints that hold there. Modes
change only at a *duplicated knot* (t[k] == t[k+1]): sample k ends the old mode, sample
k+1 starts the new one; the velocity may jump there (an impact, (5.10)–(5.11)) or not (a
lift-off). :meth:`Nominal.build` inserts the duplicate knot when an active set changes
between two distinct times (the change is placed at the later time), so a trajectory from
a time-stepping simulation or from DIRCON can be handed over as it is.

Between samples of one mode q, v and u are interpolated linearly; at a duplicated knot
the later (post-transition) sample is used: the schedule is right-continuous.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bundle import bundle_base, read_bundle, write_bundle
from ..errors import DimensionError
from .linearize import ActiveSet


@dataclass(frozen=True)
class Segment:
    """One mode: samples ``start`` … ``stop − 1`` and their active set."""

    start: int
    stop: int
    active: ActiveSet


@dataclass(frozen=True)
class Nominal:
    """A nominal trajectory: t (N), q (N × nq), v (N × nv), u (N × nu), active sets (N)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    active: tuple
    lam: np.ndarray | None = None
    system: str = ""

    @classmethod
    def build(cls, t, q, v, u, active=None, *, lam=None, impact_times=(),
              system: str = "") -> "Nominal":
        """Validate and normalize (see the module docstring). ``active`` is one set of
        names for every sample (a sequence of strings) or N sets (see ActiveSet). ``impact_times``, if
        given, must each be a duplicated knot of the result."""
        t = np.asarray(t, float).reshape(-1)
        N = len(t)
        q, v, u = (np.asarray(x, float) for x in (q, v, u))
        u = u.reshape(N, -1)
        for name, x in (("q", q), ("v", v), ("u", u)):
            if x.ndim != 2 or x.shape[0] != N:
                raise DimensionError(f"nominal {name} must have {N} rows (one per sample of "
                                     f"t), got shape {x.shape}")
        if N < 2:
            raise DimensionError("a nominal trajectory needs at least two samples")
        if np.any(np.diff(t) < 0):
            raise DimensionError("nominal sample times must be nondecreasing")
        if active is None:
            active = [()] * N
        elif isinstance(active, (str, ActiveSet)) or all(isinstance(a, str) for a in active):
            active = [active] * N               # one set of names for every sample
        if len(active) != N:
            raise DimensionError(f"active must be one set or {N} sets, got {len(active)}")
        sets = [ActiveSet.of(a) for a in active]
        lam = None if lam is None else np.asarray(lam, float).reshape(N, -1)
        idx = [0]
        for k in range(N - 1):
            if sets[k + 1] != sets[k] and t[k + 1] > t[k]:
                idx.append(k + 1)               # duplicate sample k+1 under the old mode
            idx.append(k + 1)
        order = np.array(idx)
        new_sets = []
        for j, k in enumerate(order):
            dup_old = j + 1 < len(order) and order[j + 1] == k
            new_sets.append(sets[k - 1] if dup_old else sets[k])
        nominal = cls(t[order], q[order], v[order], u[order], tuple(new_sets),
                      None if lam is None else lam[order], system)
        times = nominal.transition_times()
        for ti in impact_times:
            if not np.any(np.isclose(times, ti, atol=1e-9)):
                raise DimensionError(f"impact time {ti} is not a mode transition of the "
                                     f"nominal (transitions at {times.tolist()})")
        return nominal

    @classmethod
    def from_simulation(cls, result, *, sticking: bool = True) -> "Nominal":
        """A nominal from a simulation (any simulated trajectory is dynamically
        consistent): the knots (t, q, v), the step inputs (the last one repeated at the
        final knot) and the constraints that carried an impulse in each step as the active
        set (contacts sticking, or ``"/normal"`` with ``sticking=False``). A contact made
        during a step becomes active at the step's end (a duplicated knot there)."""
        n = len(result.t)
        u = np.asarray(result.u, float).reshape(n - 1, -1)
        u = np.vstack([u, u[-1:]]) if n > 1 else u
        names = tuple(result.contact_names)
        act = np.asarray(result.active, bool)
        suffix = "" if sticking else "/normal"
        per_step = [tuple(nm if nm.startswith("limit:") else nm + suffix
                          for nm, a in zip(names, row) if a) for row in act]
        per_knot = per_step + per_step[-1:] if per_step else [()] * n
        return cls.build(result.t, result.q, result.v, u, per_knot, system=result.system)

    # ------------------------------------------------------------------ structure
    @property
    def n_samples(self) -> int:
        """Number of samples (a transition appears as two samples at the same time)."""
        return len(self.t)

    @property
    def duration(self) -> float:
        """Time from the first sample to the last."""
        return float(self.t[-1] - self.t[0])

    def segments(self) -> list[Segment]:
        """The modes, split at every duplicated knot."""
        out, start = [], 0
        for k in range(self.n_samples - 1):
            if self.t[k + 1] == self.t[k]:
                out.append(Segment(start, k + 1, self.active[start]))
                start = k + 1
        out.append(Segment(start, self.n_samples, self.active[start]))
        for seg in out:
            if any(self.active[i] != seg.active for i in range(seg.start, seg.stop)):
                raise DimensionError(f"the active set changes inside samples {seg.start}–"
                                     f"{seg.stop - 1} without a duplicated knot; build the "
                                     "nominal with Nominal.build")
        return out

    def transition_times(self) -> np.ndarray:
        """Times of mode transitions (where two consecutive samples share a time)."""
        return np.array([self.t[k] for k in range(self.n_samples - 1)
                         if self.t[k + 1] == self.t[k]])

    def impact_times(self) -> np.ndarray:
        """Transitions where the velocity jumps (impacts)."""
        return np.array([self.t[k] for k in range(self.n_samples - 1)
                         if self.t[k + 1] == self.t[k]
                         and not np.allclose(self.v[k], self.v[k + 1])])

    def locate(self, t: float) -> tuple[int, float]:
        """(k, w): t lies between samples k and k + 1 of one mode, weight w on k + 1."""
        t = float(np.clip(t, self.t[0], self.t[-1]))
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        k = min(max(k, 0), self.n_samples - 2)
        while k + 1 < self.n_samples - 1 and self.t[k + 1] == self.t[k]:
            k += 1
        if self.t[k + 1] == self.t[k]:          # t at the very end after a transition
            return k + 1, 0.0
        w = (t - self.t[k]) / (self.t[k + 1] - self.t[k])
        return k, float(min(max(w, 0.0), 1.0))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q₀, v₀, u₀) at time t (linear within a mode, right-continuous at transitions)."""
        k, w = self.locate(t)
        j = min(k + 1, self.n_samples - 1)
        return tuple((1 - w) * x[k] + w * x[j] for x in (self.q, self.v, self.u))

    def active_at(self, t: float) -> ActiveSet:
        """The active constraint set at time t (right-continuous)."""
        k, w = self.locate(t)
        return self.active[k]

    # ------------------------------------------------------------------ files
    def save(self, path) -> Path:
        """Write ``path.json`` + ``path.npz``; returns the JSON path."""
        arrays = dict(t=self.t, q=self.q, v=self.v, u=self.u)
        if self.lam is not None:
            arrays["lam"] = self.lam
        meta = {"kind": "Nominal", "system": self.system,
                "active": [sorted(a.names) for a in self.active]}
        return write_bundle(path, meta, arrays, indent=None)

    @classmethod
    def load(cls, path) -> "Nominal":
        """Read a nominal written by :meth:`save` (validated; never runs code)."""
        base = bundle_base(path)
        meta, arrays = read_bundle(base, what="saved Nominal", key="kind", expected="Nominal",
                                   required=("t", "q", "v", "u"))
        active = meta.get("active", [])
        if not isinstance(active, list) or len(active) != len(arrays["t"]):
            raise DimensionError(f"{base}.json: 'active' must list one set per sample")
        sets = tuple(ActiveSet.of([str(n) for n in a]) for a in active)
        nominal = cls(arrays["t"], arrays["q"], arrays["v"], arrays["u"].reshape(
            len(arrays["t"]), -1), sets, arrays.get("lam"), str(meta.get("system", "")))
        nominal.segments()  # validates the schedule
        return nominal
