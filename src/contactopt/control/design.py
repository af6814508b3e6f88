"""LQR design along a nominal: constrained TVLQR per mode and the jump Riccati at impacts.

:func:`design_lqr` linearizes the constrained dynamics at every sample
(:class:`~contactopt.control.linearize.ConstrainedDynamics`), solves the
equality-constrained Riccati equation of each mode backward in time
(:func:`~contactopt.control.riccati.constrained_riccati`, (5.13)–(5.17)), and carries the
cost-to-go through every mode transition with the jump Riccati equation

    S(t_i⁻) = Ξᵀ S(t_i⁺) Ξ,

where Ξ is the linearization of the impact map (3.3) with its saltation term for the
state-dependent impact time (guard φ_i(q) = 0 of the contact that closes):

    Ξ = DΔ + (f⁺ − DΔ f⁻) Dg / (Dg f⁻).

At a transition without a velocity jump (lift-off) Ξ = I. With no active constraints the
result is the standard TVLQR of (5.12).

Mode ends of a sampled controller (``end_layer``): where a mode's terminal value has
weight on directions the inputs move fast (a light swing foot), the exact S(t) has a
boundary layer far thinner than one control period: S falls by one to two orders of
magnitude within the last fraction of a millisecond. Interpolated between samples 5 ms
apart, and held there when a touchdown is late, that layer becomes gains a zero-order
hold cannot realize (the QP chatters between its input limits). With ``end_layer = δ``,
S on the last δ of each mode is its value at t_N − δ, integrated by the same constrained
sweep; δ = one control period keeps what a sampled controller can follow.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..bundle import bundle_base, read_bundle, write_bundle
from ..errors import DimensionError
from ..model import ContactSystem
from .linearize import ConstrainedDynamics, Linearization
from .nominal import Nominal, Segment
from .riccati import constrained_riccati, gains, manifold_residual
from .tangent import state_error

log = logging.getLogger("contactopt.control")


def weight_matrix(value, n: int, name: str) -> np.ndarray:
    """A square weight from a scalar, a diagonal (n) or a matrix (n × n)."""
    arr = np.asarray(value, float)
    if arr.ndim == 0:
        return float(arr) * np.eye(n)
    if arr.shape == (n,):
        return np.diag(arr)
    if arr.shape == (n, n):
        return 0.5 * (arr + arr.T)
    raise DimensionError(f"{name} must be a scalar, {n} diagonal entries or {n}×{n}, "
                         f"got shape {arr.shape}")


def state_weight(system: ContactSystem, position: float, velocity: float) -> np.ndarray:
    """The thesis's diagonal Q: ``position`` on q, ``velocity`` on v (5.4.1: 100 and 1)."""
    return np.diag(np.r_[np.full(system.nv, position), np.full(system.nv, velocity)])


@dataclass(frozen=True)
class TrackingLQR:
    """The LQR of a nominal: per sample S (cost-to-go x̃ᵀSx̃), K (u = u₀ − K x̃), the
    linearization A, B, F, the basis P, and the nominal accelerations."""

    nominal: Nominal
    S: np.ndarray
    K: np.ndarray
    A: np.ndarray
    B: np.ndarray
    vdot: np.ndarray
    P: tuple
    F: tuple
    Q: np.ndarray
    R: np.ndarray
    jumps: tuple = ()
    manifold_residual: float = 0.0
    info: dict = field(default_factory=dict)

    def at(self, t: float):
        """(k, w, x₀, u₀, S, K) at time t, interpolated within the mode."""
        nom = self.nominal
        k, w = nom.locate(t)
        j = min(k + 1, nom.n_samples - 1)
        lerp = lambda X: (1 - w) * X[k] + w * X[j]  # noqa: E731
        x0 = np.concatenate([lerp(nom.q), lerp(nom.v)])
        return k, w, x0, lerp(nom.u), lerp(self.S), lerp(self.K)

    def error(self, t: float, q, v) -> np.ndarray:
        """State error x̃ = x − x₀(t) against the nominal at time t ((q ⊖ q₀, v − v₀) in
        tangent coordinates for a quaternion base, :mod:`contactopt.control.tangent`)."""
        _, _, x0, _, S, _ = self.at(t)
        return state_error(q, v, x0, S.shape[0] // 2)

    def policy(self, t: float, q, v) -> np.ndarray:
        """The LQR input u₀(t) − K(t) x̃ (unsaturated)."""
        _, _, x0, u0, S, K = self.at(t)
        return u0 - K @ state_error(q, v, x0, S.shape[0] // 2)

    def cost_to_go(self, t: float, q, v) -> float:
        """LQR cost-to-go x̃ᵀ S(t) x̃ of the state error at time t."""
        _, _, x0, _, S, _ = self.at(t)
        e = state_error(q, v, x0, S.shape[0] // 2)
        return float(e @ S @ e)

    def save(self, path) -> Path:
        """Write the nominal (``NAME_nominal``) and the gains and cost-to-go (``NAME.json`` +
        ``NAME.npz``); returns the JSON path."""
        base = bundle_base(path)
        self.nominal.save(base.with_name(base.name + "_nominal"))
        arrays = dict(S=self.S, K=self.K, A=self.A, B=self.B, vdot=self.vdot, Q=self.Q,
                      R=self.R)
        meta = {"kind": "TrackingLQR", "jumps": list(self.jumps),
                "manifold_residual": self.manifold_residual, "info": self.info}
        return write_bundle(base, meta, arrays, indent=None)

    @classmethod
    def load(cls, path) -> "TrackingLQR":
        """Load S, K, A, B (P and F are not saved: they are design-time data)."""
        base = bundle_base(path)
        _keys = ("S", "K", "A", "B", "vdot", "Q", "R")
        meta, arr = read_bundle(base, what="saved TrackingLQR", key="kind",
                                expected="TrackingLQR", required=_keys)
        nominal = Nominal.load(base.with_name(base.name + "_nominal"))
        N = nominal.n_samples
        for k in ("S", "K", "A", "B", "vdot"):
            if arr[k].shape[0] != N:
                raise DimensionError(f"{base}.npz: {k} has {arr[k].shape[0]} samples, the "
                                     f"nominal {N}")
        return cls(nominal, arr["S"], arr["K"], arr["A"], arr["B"], arr["vdot"], (), (),
                   arr["Q"], arr["R"], tuple(float(x) for x in meta.get("jumps", ())),
                   float(meta.get("manifold_residual", 0.0)), dict(meta.get("info", {})))


def linearize_nominal(dyn: ConstrainedDynamics, nominal: Nominal):
    """Linearizations of every sample, with one row basis per mode (constant rank)."""
    lins: list[Linearization | None] = [None] * nominal.n_samples
    segments = nominal.segments()
    for seg in segments:
        mid = (seg.start + seg.stop - 1) // 2
        rows = dyn.rows_at(nominal.q[mid], seg.active)
        for k in range(seg.start, seg.stop):
            lins[k] = dyn.linearize(nominal.q[k], nominal.v[k], nominal.u[k], rows)
    return segments, lins


def saltation(dyn: ConstrainedDynamics, nominal: Nominal, before: Segment, after: Segment,
              lin_minus: Linearization, lin_plus: Linearization) -> np.ndarray:
    """Ξ, the linearized transition map from sample ``before.stop − 1`` to ``after.start``."""
    s, n = dyn.system, dyn.system.nv
    a, b = before.stop - 1, after.start
    if np.allclose(nominal.v[a], nominal.v[b], atol=1e-9):
        return np.eye(2 * n)                     # no velocity jump: lift-off or a mode
    q, vm = nominal.q[a], nominal.v[a]
    _, D = dyn.impact_map(q, vm, lin_plus.rows)
    Dd = np.zeros((2 * n, 2 * n))
    Dd[:n, :n] = np.eye(n)
    Dd[n:] = D
    new = sorted(after.active.contact_names() - before.active.contact_names())
    if not new:
        log.warning("velocity jump at t = %.6g without a newly active contact: using the "
                    "impact map without its saltation term", nominal.t[a])
        return Dd
    index = {c.name: c.index for c in s.contacts}[new[0]]
    Dg = np.concatenate([s.J_n(q)[index], np.zeros(n)])
    f_minus = np.concatenate([vm, lin_minus.vdot])
    f_plus = np.concatenate([nominal.v[b], lin_plus.vdot])
    rate = Dg @ f_minus
    if abs(rate) < 1e-9:
        log.warning("grazing impact at t = %.6g (dφ/dt ≈ 0): saltation term dropped",
                    nominal.t[a])
        return Dd
    return Dd + np.outer(f_plus - Dd @ f_minus, Dg) / rate


def _left_limit(nominal: Nominal, seg: Segment, lins, A, B, Qm, Rm, S_end, delta: float,
                alpha: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """(samples of ``seg`` within ``delta`` of its end, S(t_N − δ)): the constrained
    sweep (5.13)–(5.17) from t_N to t_N − δ, A, B, F linear between samples."""
    t = nominal.t[seg.start:seg.stop]
    t_a = t[-1] - delta
    inside = seg.start + np.flatnonzero(t > t_a + 1e-12)
    if delta <= 0 or len(t) < 2 or t_a <= t[0]:
        return inside[:0], S_end
    k = seg.start + int(np.searchsorted(t, t_a, side="right")) - 1   # t[k] ≤ t_a < t[k+1]
    w = (t_a - nominal.t[k]) / (nominal.t[k + 1] - nominal.t[k])
    lerp = lambda X: (1 - w) * X[k] + w * X[k + 1]                    # noqa: E731
    F_a = (1 - w) * lins[k].F + w * lins[k + 1].F
    end = seg.stop - 1
    S_a, _, _ = constrained_riccati(np.array([t_a, t[-1]]), np.stack([lerp(A), A[end]]),
                                    np.stack([lerp(B), B[end]]),
                                    np.stack([F_a, lins[end].F]), Qm, Rm, S_end,
                                    alpha=alpha, substeps=max(substeps, 16))
    return inside, S_a[0]


def design_lqr(system: ContactSystem, nominal: Nominal, Q, R, Qf=None, *,
               alpha: float = 10.0, substeps: int = 1, end_layer: float = 0.0,
               dynamics: ConstrainedDynamics | None = None) -> TrackingLQR:
    """The constrained time-varying LQR of a (hybrid) nominal (5.12)–(5.18) with jumps.

    ``Q`` (2n), ``R`` (nu) and ``Qf`` (2n, default Q) are scalars, diagonals or matrices;
    ``alpha`` regularizes the null-space ODE (5.16); ``substeps`` caps the sweep's steps
    at 1/substeps of a sample interval; ``end_layer`` (s, default 0: exact) holds S on
    the last δ of every mode at its value at t_N − δ (module docstring), typically one
    control period.
    """
    n, nu = system.nv, system.nu
    if nominal.q.shape[1] != system.nq or nominal.u.shape[1] != nu:
        raise DimensionError(f"the nominal has q of width {nominal.q.shape[1]} and u of "
                             f"width {nominal.u.shape[1]}; model {system.name!r} has nq = "
                             f"{system.nq}, nu = {nu}")
    Qm, Rm = weight_matrix(Q, 2 * n, "Q"), weight_matrix(R, nu, "R")
    Qfm = Qm if Qf is None else weight_matrix(Qf, 2 * n, "Qf")
    dyn = dynamics or ConstrainedDynamics(system)
    segments, lins = linearize_nominal(dyn, nominal)
    N = nominal.n_samples
    A = np.array([lin.A for lin in lins])
    B = np.array([lin.B for lin in lins]).reshape(N, 2 * n, nu)
    S = np.zeros((N, 2 * n, 2 * n))
    P_all, F_all, jumps, residual = [None] * len(segments), [None] * len(segments), [], 0.0
    S_end = Qfm
    for j in range(len(segments) - 1, -1, -1):
        seg = segments[j]
        sl = slice(seg.start, seg.stop)
        F = np.array([lins[k].F for k in range(seg.start, seg.stop)])
        S_seg, P, _ = constrained_riccati(nominal.t[sl], A[sl], B[sl], F, Qm, Rm, S_end,
                                          alpha=alpha, substeps=substeps)
        S[sl] = S_seg
        layer, S_left = _left_limit(nominal, seg, lins, A, B, Qm, Rm, S_end, end_layer,
                                    alpha, substeps)
        S[layer] = S_left
        P_all[j], F_all[j] = P, F
        residual = max(residual, manifold_residual(P, F))
        if j > 0:
            before = segments[j - 1]
            Xi = saltation(dyn, nominal, before, seg, lins[before.stop - 1], lins[seg.start])
            if not np.allclose(Xi, np.eye(2 * n)):
                jumps.append(float(nominal.t[seg.start]))
            S_end = Xi.T @ S[seg.start] @ Xi
    K = gains(B, Rm, S)
    vdot = np.array([lin.vdot for lin in lins])
    info = {"segments": [(s.start, s.stop, sorted(s.active.names)) for s in segments],
            "alpha": alpha, "substeps": substeps, "end_layer": end_layer}
    return TrackingLQR(nominal, S, K, A, B, vdot, tuple(P_all), tuple(F_all), Qm, Rm,
                       tuple(sorted(jumps)), residual, info)
