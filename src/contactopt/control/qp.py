"""The QP feedback controller (5.19): LQR cost-to-go, whole-body dynamics, contact.

At each control step, with x̃ = x − x₀(t), ũ = u − u₀(t) and S(t) from the LQR, the
controller solves over z = (u, β, λ_eq)

    minimize    ũᵀ R ũ + 2 x̃ᵀ S ẋ̃ + ε‖β‖² + ε‖λ_eq‖²
    subject to  H v̇ + C = B u + Σ_c W_cᵀ β_c + J_eqᵀ λ_eq     (manipulator equations)
                J_c v̇ + J̇_c v = 0        for every contact c in the QP, loop closures
                u_min ≤ u ≤ u_max,   β ≥ 0,

with ẋ̃ = (ṽ, v̇ − v̇₀). The v̇ of the manipulator equations is eliminated (v̇ is affine in
z), so the derivative of the cost-to-go x̃ᵀSx̃ is taken along the true constrained
dynamics; without active inequalities, the solution is the LQR input u₀ − K x̃ whenever
the QP's contact set is the planned one (5.3's claim; exactly when q = q₀, to second
order in x̃ otherwise). Friction: λ_c = Σ_i β_ci w_ci over the generators
w = n ± μ t (planar) or n + μ d_i (3D, d directions) of a polyhedral cone; joint limits
and ``"name/normal"`` constraints have one frictionless generator.

The contact set is chosen at every step: every planned contact whose gap is below
``planned_gap``, and every other unilateral constraint in contact (gap ≤
``contact_gap``) where the nominal is clear of it (nominal gap > ``plan_margin``) — an
unplanned contact the controller may push on. By default (``unplanned="sticking"``) an
unplanned contact enters like a planned one, J_c v̇ + J̇_c v = 0 on its normal and tangent
rows. With ``unplanned="released"`` it carries no force and only J_n v̇ + J̇_n v ≥ 0
(it may separate, never penetrate), so a swing foot that scuffs the ground can still be
lifted; with ``unplanned="best"`` both QPs are solved when an unplanned contact is made
and the one of lower cost is applied — the opportunity to push of 5.3, taken only when
it pays. (Force and separation together, without complementarity, would let the QP use
the contact as a free actuator: a knee limit pushing while the knee leaves it.)
A failed QP never stops the loop: the
controller logs it and returns the fallback action (the saturated LQR input by default).
An optional swing-height term (``QPOptions.swing_weight``, off by default) adds
w ‖φ̈ − φ̈_des‖² for the swing corners (all, or only those below their nominal height), a
PD pull to the nominal gap φ₀(t): the LQR's joint-space weights barely see the gap of a light foot, so
a pushed robot's swing foot otherwise lands early (5.5). An optional swing-placement term
(``QPOptions.step_weight``, off by default) pulls the same corners' horizontal position to
the nominal foothold moved by a capture-point offset of the base's velocity error
(``step_gain``): foot placement for push recovery, zero on the nominal. Its offset may
take a different gain backward along the walking direction (``step_gain_back``) and
across it (``step_gain_lateral``), be clipped (``step_clip``) and be ramped in before
each planned touchdown (``step_ramp``), so a leg that lands later is not pulled early.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from ..errors import DimensionError, check_vector
from ..model import ContactSystem, JointType, friction_basis_2d
from .design import TrackingLQR
from .linearize import independent_rows
from .qp_solvers import QPSolution, make_backend
from .tangent import state_error

log = logging.getLogger("contactopt.control")


class Fallback(Enum):
    """What the QP controller applies when a QP fails: the saturated LQR input, the nominal
    input, or the last successful QP input."""
    LQR = "lqr"        # u₀ − K x̃, saturated
    NOMINAL = "nominal"  # u₀
    LAST = "last"      # the last successful QP input


@dataclass(frozen=True)
class QPOptions:
    """Options of :class:`QPController`; unknown keys are refused.

    solver : "daqp" (default) or "osqp"
    friction_directions : d of the polyhedral cone in 3D (planar: 2 generators)
    force_regularization : ε on β and λ_eq (makes the Hessian positive definite)
    planned_gap : a planned contact enters the QP only when its gap is below this (m)
    contact_gap : a contact counts as made at gaps below this (m)
    plan_margin : an unplanned contact enters when the nominal's gap exceeds this (m)
    unplanned : how an unplanned contact enters the QP: "sticking" (default; as a planned
        contact: normal and tangent accelerations zero, forces in the cone), "released"
        (no force, normal acceleration ≥ 0) or "best" (both solved, the cheaper applied)
    slack_weight : weight of the contact-acceleration slacks of the relaxed QP that is
        tried when the exact one fails (infeasible: no sticking forces exist); None skips
    fallback : the action when both fail (Fallback)
    resync_window : phase reset at impacts (s; 0, the default, disables): a planned
        touchdown that happens up to this early moves the controller's clock to the
        planned impact (the post-impact reference); a late one holds the pre-impact
        reference until it happens or the window ends. Time-indexed tracking otherwise
        compares a landed foot with a swinging reference (5.5's observation on footfall
        timing). On the five-link walk it lowered tracking errors but raised the
        executed cost of transport (docs/control.md), hence off by default.
    swing_weight : w of the swing-height term (0, the default, disables): every frictional
        contact not planned at t whose nominal gap exceeds ``swing_margin`` (touching or
        not) adds w (φ̈ − φ̈_des)² to the cost with
        φ̈_des = φ̈₀ + k_p (φ₀ − φ) + k_d (φ̇₀ − φ̇) (φ₀, φ̇₀, φ̈₀ the nominal's gap and its
        rates). The LQR's position weights hardly see the gap of a light swing foot, which
        then lands early after a push (5.5's footfall timing); zero on the nominal, so
        5.3's claim still holds there.
    swing_gains : (k_p, k_d) of the swing-height term (1/s², 1/s)
    swing_margin : the nominal gap above which a contact is swinging (m)
    swing_below : None (default): the term tracks φ₀ both ways; a band b ≥ 0 (m): it
        applies only to contacts more than b below their nominal height (φ < φ₀ − b),
        keeping a swing foot from landing early without ever holding it down
    step_weight : w_s of the swing-placement term (0, the default, disables): the same
        swing corners (nominal gap > ``swing_margin``, not planned; regardless of
        ``swing_below``) add w_s ‖p̈_xy − p̈_des‖² for their horizontal (tangent-row)
        acceleration, p̈_des = p̈₀ + k_p (p₀ + Δ − p) + k_d (ṗ₀ − ṗ) with ``swing_gains``
    step_gain : k of the capture-point offset Δ = k (v_b − v_b₀)_xy √(z_b₀ / g) of the
        swing-placement term (v_b the floating base's world linear velocity, z_b₀ its
        nominal height): a pushed robot steps along its velocity error (0: the nominal
        foothold)
    step_gain_back : None (default: ``step_gain`` in every direction) or the gain of the
        velocity error's component along the nominal walking direction u = v_b₀/|v_b₀|
        when it is negative (a backward push): Δ = √(z_b₀/g) (k_b e_u u + k (e − e_u u)),
        e = (v_b − v_b₀)_xy, e_u = e·u < 0
    step_gain_lateral : None (default: ``step_gain``) or the gain of the velocity
        error's component across the nominal walking direction, e − e_u u
    step_clip : None (default) or the largest |Δ| (m); a longer offset is scaled to it
    step_ramp : τ (s; 0, the default, disables): Δ is scaled by
        clip(1 − (t_td − t)/τ, 0, 1), t_td the corner's next planned touchdown (the next
        nominal sample where it is in the active set; none: the full Δ), so a swing leg
        that lands after the span of interest is not pulled off its nominal early
    """

    solver: str = "daqp"
    friction_directions: int = 4
    force_regularization: float = 1e-8
    planned_gap: float = 0.02
    contact_gap: float = 1e-3
    plan_margin: float = 5e-3
    slack_weight: float | None = 1e4
    fallback: Fallback = Fallback.LQR
    resync_window: float = 0.0
    unplanned: str = "sticking"
    swing_weight: float = 0.0
    swing_gains: tuple = (400.0, 40.0)
    swing_margin: float = 5e-3
    swing_below: float | None = None
    step_weight: float = 0.0
    step_gain: float = 0.0
    step_gain_back: float | None = None
    step_gain_lateral: float | None = None
    step_clip: float | None = None
    step_ramp: float = 0.0
    solver_settings: dict = field(default_factory=dict)

    def __post_init__(self):
        if (not self.swing_weight >= 0 or len(self.swing_gains) != 2
                or not (self.swing_below is None or self.swing_below >= 0)):
            raise DimensionError(f"QPOptions.swing_weight must be ≥ 0, swing_gains a "
                                 f"(k_p, k_d) pair and swing_below None or ≥ 0, got "
                                 f"{self.swing_weight!r}, {self.swing_gains!r}, "
                                 f"{self.swing_below!r}")
        if not (self.step_weight >= 0 and np.isfinite(self.step_gain)):
            raise DimensionError(f"QPOptions.step_weight must be ≥ 0 and step_gain finite, "
                                 f"got {self.step_weight!r}, {self.step_gain!r}")
        if not (all(k is None or np.isfinite(k)
                    for k in (self.step_gain_back, self.step_gain_lateral))
                and (self.step_clip is None or self.step_clip > 0)
                and self.step_ramp >= 0):
            raise DimensionError(f"QPOptions.step_gain_back and step_gain_lateral must be "
                                 f"None or finite, step_clip None or > 0 and step_ramp "
                                 f"≥ 0, got {self.step_gain_back!r}, "
                                 f"{self.step_gain_lateral!r}, {self.step_clip!r}, "
                                 f"{self.step_ramp!r}")
        if self.unplanned not in ("sticking", "released", "best"):
            raise DimensionError(f"QPOptions.unplanned must be 'sticking', 'released' or "
                                 f"'best', got {self.unplanned!r}")


@dataclass
class QPStats:
    """Per-call records of a controller (a workspace, not a result)."""

    t: list = field(default_factory=list)
    solve_time: list = field(default_factory=list)
    total_time: list = field(default_factory=list)
    iterations: list = field(default_factory=list)
    n_contacts: list = field(default_factory=list)
    unplanned: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    relaxed: list = field(default_factory=list)
    clock: list = field(default_factory=list)
    messages: list = field(default_factory=list)

    def arrays(self) -> dict:
        """Per-step statistics as arrays (prefixed ``qp_``) for saving."""
        return {f"qp_{k}": np.asarray(getattr(self, k), float)
                for k in ("t", "solve_time", "total_time", "iterations", "n_contacts",
                          "unplanned", "failed", "relaxed", "clock")}


def _qp_cost(data, z) -> float:
    """½ zᵀHz + fᵀz of the QP data (H, f, …)."""
    return float(0.5 * z @ data[0] @ z + data[1] @ z)


def _solve(backend, data, n_ineq: int) -> QPSolution:
    """backend.solve on (H, f, A, b, lb, ub), the last ``n_ineq`` rows as A z ≥ b."""
    return backend.solve(*data, n_ineq=n_ineq) if n_ineq else backend.solve(*data)


class QPController:
    """u = π(t, q, v) by the QP (5.19) around ``lqr``'s nominal; call it like a function."""

    def __init__(self, system: ContactSystem, lqr: TrackingLQR,
                 options: QPOptions | None = None, **changes):
        self.system = system
        self.lqr = lqr
        self.options = options or QPOptions(**changes)
        self.backend = make_backend(self.options.solver, **self.options.solver_settings)
        self._relaxed_backend = make_backend(self.options.solver,
                                             **self.options.solver_settings)
        self._released_backend = make_backend(self.options.solver,
                                              **self.options.solver_settings)
        self.stats = QPStats()
        self._B = np.asarray(system.B, float).reshape(system.nv, system.nu)
        lim = np.asarray(system.effort_limits, float).reshape(-1)
        self._umax = np.where(np.isfinite(lim), lim, np.inf) if lim.size else np.zeros(0)
        self._last_u = None
        self._offset = 0.0
        self._accepted: set = set()
        self._holding: dict = {}
        self._impacts = self._impact_schedule()
        self._swing = self._swing_profile() if self.options.swing_weight > 0 else None
        self._step = self._step_profile() if self.options.step_weight > 0 else None
        n = system.nv
        if lqr.S.shape[-1] != 2 * n:
            raise DimensionError(f"the LQR has a state of size {lqr.S.shape[-1]}, model "
                                 f"{system.name!r} needs 2·nv = {2 * n}")
        self._D = (np.array([[1.0], [-1.0]]) if system.planar
                   else friction_basis_2d(self.options.friction_directions).T)

    # ------------------------------------------------------------------ phase reset
    def _impact_schedule(self) -> list:
        """(t_i, indices of the contacts that close at t_i) for every planned impact."""
        nom, out = self.lqr.nominal, []
        index = {c.name: c.index for c in self.system.contacts}
        for k in range(nom.n_samples - 1):
            if nom.t[k + 1] == nom.t[k]:
                new = nom.active[k + 1].contact_names() - nom.active[k].contact_names()
                if new:
                    out.append((float(nom.t[k]), [index[n] for n in sorted(new)]))
        return out

    def clock(self, t: float, q, v, phi) -> float:
        """The nominal's time τ for real time t, reset at early or late touchdowns (a
        touchdown: the gap closed and the contact no longer approaching, i.e. after the
        impact)."""
        w = self.options.resync_window
        tau = t + self._offset
        if w <= 0:
            return tau
        for i, (ti, rows) in enumerate(self._impacts):
            if i in self._accepted or abs(tau - ti) > w:
                continue
            near = [r for r in rows if phi[r] <= self.options.contact_gap]
            touching = bool(near) and bool(np.all(self.system.J_n(q)[near] @ v >= -0.05))
            if touching:
                self._accepted.add(i)
                if tau < ti:                        # early: jump to the post-impact mode
                    self._offset += ti - tau
                    tau = ti
            elif tau >= ti:                         # late: hold the pre-impact reference
                started = self._holding.setdefault(i, t)
                if t - started > w:                 # … for at most the window
                    self._accepted.add(i)
                    break
                hold = ti - 1e-9
                self._offset += hold - tau
                tau = hold
            break
        return tau

    # ------------------------------------------------------------------ swing height
    def _blend(self, samples: np.ndarray, t: float, axis: int = 0, at=None) -> np.ndarray:
        """``samples`` (one entry per nominal sample along ``axis``) interpolated at t
        (``at``: the nominal's ``locate(t)``, if already known)."""
        k, w = self.lqr.nominal.locate(t) if at is None else at
        j = min(k + 1, samples.shape[axis] - 1)
        return (1 - w) * np.take(samples, k, axis) + w * np.take(samples, j, axis)

    def _swing_profile(self) -> tuple:
        """(indices of the frictional contacts, [φ₀, φ̇₀, φ̈₀] per nominal sample)."""
        s, lqr = self.system, self.lqr
        nom = lqr.nominal
        frictional = [c for c in s.contacts if c.tangent_rows]
        idx = np.array([c.index for c in frictional], int)
        self._swing_names = [c.name for c in frictional]
        out = np.zeros((3, nom.n_samples, len(idx)))
        for k in range(nom.n_samples):
            q, v = nom.q[k], nom.v[k]
            Jn = s.J_n(q)[idx]
            out[0, k] = s.phi(q)[idx]
            out[1, k] = Jn @ v
            out[2, k] = Jn @ lqr.vdot[k] + s.Jdot_v(q, v)[0][idx]
        return idx, out

    @staticmethod
    def _corner_positions(poses, anchors) -> np.ndarray:
        """World positions (k × 3) of the points ``anchors`` = [(body index, point in the
        body)] at the body poses ``poses`` = system.body_poses(q)."""
        p, R = poses
        return np.array([p[b] + R[b] @ point for b, point in anchors])

    def _step_profile(self) -> tuple:
        """The swing-placement term's data along the nominal: (contact names, tangent
        rows, [p₀, ṗ₀, p̈₀] (3 × samples × corners × 2) of the frictional point contacts,
        [z_b₀, v_b₀ (world, x y)] per sample, contact indices, [(body index, point)] per
        contact, each corner's next planned touchdown time from every sample on (inf:
        none)). A 3D floating base and point contacts are required."""
        s, lqr = self.system, self.lqr
        if s.planar or s.tree.bodies[0].joint.kind is not JointType.FREE:
            raise DimensionError("QPOptions.step_weight needs a 3D floating base (its "
                                 "velocity sets the capture-point offset)")
        frictional = [c for c in s.contacts if c.tangent_rows]
        bad = [c.name for c in frictional if not hasattr(c.constraint, "point")]
        if bad:
            raise DimensionError(f"QPOptions.step_weight needs point contacts, not {bad}")
        names = [c.name for c in frictional]
        rows = np.array([c.tangent_rows for c in frictional], int)
        body = {b.name: i for i, b in enumerate(s.tree.bodies)}
        anchors = [(body[c.constraint.body], c.constraint.point) for c in frictional]
        nom = lqr.nominal
        out = np.zeros((3, nom.n_samples, len(names), 2))
        base = np.zeros((nom.n_samples, 3))
        for k in range(nom.n_samples):
            q, v = nom.q[k], nom.v[k]
            Jt = s.J_t(q)
            poses = s.body_poses(q)
            out[0, k] = self._corner_positions(poses, anchors)[:, :2]
            out[1, k] = (Jt @ v)[rows]
            out[2, k] = (Jt @ lqr.vdot[k] + s.Jdot_v(q, v)[1])[rows]
            base[k] = [poses[0][0, 2], *(poses[1][0] @ v[:3])[:2]]
        index = np.array([c.index for c in frictional], int)
        # each corner's next planned touchdown from every sample on (inf: none)
        touchdown = np.full((nom.n_samples, len(names)), np.inf)
        nxt = np.full(len(names), np.inf)
        for k in range(nom.n_samples - 1, -1, -1):
            planned = nom.active[k].contact_names()
            nxt = np.where([n in planned for n in names], nom.t[k], nxt)
            touchdown[k] = nxt
        return names, rows, out, base, index, anchors, touchdown

    def capture_offset(self, e, vb0, z0: float) -> np.ndarray:
        """The swing-placement term's offset Δ for the base's horizontal velocity error
        ``e`` (world x, y), nominal velocity ``vb0`` and nominal height ``z0``: k e √(z0/g),
        with ``step_gain_back`` on a backward component along the walking direction,
        ``step_gain_lateral`` on the component across it, and ``step_clip`` on |Δ|."""
        o = self.options
        e = np.asarray(e, float)
        gain = o.step_gain * e
        speed = float(np.linalg.norm(vb0))
        if speed > 0 and (o.step_gain_back is not None or o.step_gain_lateral is not None):
            u = np.asarray(vb0, float) / speed
            along = float(e @ u)
            if o.step_gain_back is not None and along < 0:
                gain = gain + (o.step_gain_back - o.step_gain) * along * u
            if o.step_gain_lateral is not None:
                gain = gain + (o.step_gain_lateral - o.step_gain) * (e - along * u)
        delta = gain * np.sqrt(max(z0, 0.0) / self.system.tree.gravity)
        size = float(np.linalg.norm(delta))
        if o.step_clip is not None and size > o.step_clip:
            delta *= o.step_clip / size
        return delta

    def step_rows(self, t: float, q, v, phi, Jt) -> tuple[np.ndarray, np.ndarray]:
        """(tangent rows, p̈_des) of the swing-placement term at (t, q, v): the corners
        with a nominal gap above ``swing_margin`` not planned at t, each pulled to its
        nominal horizontal position moved by the capture-point offset Δ."""
        names, rows, prof, base, index, anchors, touchdown = self._step
        o = self.options
        at = self.lqr.nominal.locate(t)
        p0, dp0, ddp0 = self._blend(prof, t, axis=1, at=at)
        z0, vx0, vy0 = self._blend(base, t, at=at)
        phi0 = self.system.phi(self.lqr.nominal.sample(t)[0])[index]
        planned = self.lqr.nominal.active_at(t).contact_names()
        sel = [i for i, n in enumerate(names) if phi0[i] > o.swing_margin
               and n not in planned]
        if not sel:
            return np.zeros(0, int), np.zeros(0)
        poses = self.system.body_poses(q)
        vb = (poses[1][0] @ v[:3])[:2]
        delta = self.capture_offset(vb - [vx0, vy0], np.array([vx0, vy0]), z0)
        p = self._corner_positions(poses, [anchors[i] for i in sel])[:, :2]
        r = rows[sel]
        kp, kd = o.swing_gains
        delta = np.tile(delta, (len(sel), 1))
        if o.step_ramp > 0:
            t_td = touchdown[at[0] + 1, sel]
            ramp = np.where(np.isfinite(t_td),
                            np.clip(1 - (t_td - t) / o.step_ramp, 0.0, 1.0), 1.0)
            delta *= ramp[:, None]
        des = (ddp0[sel] + kp * (p0[sel] + delta - p)
               + kd * (dp0[sel] - (Jt @ v)[r]))
        return r.reshape(-1), des.reshape(-1)

    def swing_rows(self, t: float, q, v, phi, Jn) -> tuple[np.ndarray, np.ndarray]:
        """(contact rows, φ̈_des) of the swing-height term at (t, q, v): the frictional
        contacts not planned at t whose nominal gap exceeds ``swing_margin`` (also when
        touching: an early touchdown then pays for staying down in the "best" choice)."""
        idx, prof = self._swing
        phi0, dphi0, ddphi0 = self._blend(prof, t, axis=1)
        planned = self.lqr.nominal.active_at(t).contact_names()
        o = self.options
        sel = [i for i in range(len(idx)) if phi0[i] > o.swing_margin
               and self._swing_names[i] not in planned
               and not (o.swing_below is not None
                        and phi[idx[i]] >= phi0[i] - o.swing_below)]
        rows = idx[sel]
        kp, kd = o.swing_gains
        des = (ddphi0[sel] + kp * (phi0[sel] - phi[rows])
               + kd * (dphi0[sel] - Jn[rows] @ v))
        return rows, des

    # ------------------------------------------------------------------ contact set
    def contact_set(self, t: float, q, phi) -> tuple[list, int]:
        """(contacts in the QP as (info, sticking), number of unplanned ones)."""
        o, nom = self.options, self.lqr.nominal
        active = nom.active_at(t)
        planned_names = active.contact_names()
        q0 = nom.sample(t)[0]
        phi0 = None
        chosen, unplanned = [], 0
        for c in self.system.contacts:
            if c.name in planned_names:
                if phi[c.index] <= o.planned_gap:
                    sticking = (c.name in active.names) and c.mu > 0 and bool(c.tangent_rows)
                    chosen.append((c, sticking))
                continue
            if phi[c.index] > o.contact_gap:
                continue
            if phi0 is None:
                phi0 = self.system.phi(q0)
            if phi0[c.index] > o.plan_margin:
                chosen.append((c, c.mu > 0 and bool(c.tangent_rows)))
                unplanned += 1
        return chosen, unplanned

    # ------------------------------------------------------------------ the QP
    def build(self, t: float, q, v, release: bool | None = None):
        """The QP data (H, f, A, b, lb, ub) at (t, q, v), and what it needs afterwards
        (``ctx["n_ineq"]``: the last rows of A that are inequalities A z ≥ b);
        ``release`` (default: ``unplanned == "released"``) frees the unplanned contacts
        (no force, J_n v̇ + J̇_n v ≥ 0)."""
        s, o, n, nu = self.system, self.options, self.system.nv, self.system.nu
        _, _, x0, u0, S, K = self.lqr.at(t)
        xt = state_error(q, v, x0, n)
        H, C, phi, Jn, Jt = s.contact_terms(q, v)
        contacts, unplanned = self.contact_set(t, q, phi)
        jn_v, jt_v = s.Jdot_v(q, v) if contacts else (None, None)
        gens, rows, rhs, ineq, ineq_rhs = [], [], [], [], []
        if release is None:
            release = o.unplanned == "released"
        planned = self.lqr.nominal.active_at(t).contact_names() if release else None
        for c, sticking in contacts:
            n_row = Jn[c.index]
            if planned is not None and c.name not in planned:
                ineq.append(n_row)                  # no force; may separate
                ineq_rhs.append(-jn_v[c.index])
            elif sticking:
                Jc = Jt[list(c.tangent_rows)]
                gens.extend(n_row + c.mu * (d @ Jc) for d in self._D)
                rows.extend([n_row, *Jc])
                rhs.extend([-jn_v[c.index], *(-jt_v[list(c.tangent_rows)])])
            else:
                gens.append(n_row)
                rows.append(n_row)
                rhs.append(-jn_v[c.index])
        n_eq = s.n_bilateral
        Jeq = s.bilateral_J(q) if n_eq else np.zeros((0, n))
        if n_eq:
            rows.extend(Jeq)
            rhs.extend(-s.bilateral_Jdot_v(q, v))
        G = np.array(gens, float).reshape(-1, n).T
        nb = G.shape[1]
        cols = np.hstack([self._B, G, Jeq.T])
        HiM = np.linalg.solve(H, np.hstack([cols, C[:, None]]))
        M, m0 = HiM[:, :-1], -HiM[:, -1]
        Ja = np.array(rows).reshape(-1, n)
        keep = independent_rows(Ja) if len(Ja) else np.zeros(0, int)
        A = Ja[keep] @ M
        b = np.asarray(rhs, float).reshape(-1)[keep] - Ja[keep] @ m0
        n_ineq = len(ineq)
        if n_ineq:                                  # J_n v̇ + J̇_n v ≥ 0, last rows
            Jin = np.array(ineq).reshape(-1, n)
            A = np.vstack([A, Jin @ M])
            b = np.concatenate([b, np.asarray(ineq_rhs, float) - Jin @ m0])
        nz = nu + nb + n_eq
        eps = o.force_regularization
        R = self.lqr.R
        Hq = np.zeros((nz, nz))
        Hq[:nu, :nu] = 2 * R
        Hq[nu:, nu:] = 2 * eps * np.eye(nb + n_eq)
        Sx = (S @ xt)[n:]
        f = 2 * M.T @ Sx
        f[:nu] -= 2 * R @ u0
        # the swing terms w ‖J v̇ + J̇ v − a_des‖² (J_n rows: height, J_t rows: placement),
        # with v̇ = M z + m0
        swing = self.swing_rows(t, q, v, phi, Jn) if self._swing is not None else ((), ())
        step = self.step_rows(t, q, v, phi, Jt) if self._step is not None else ((), ())
        n_swing, n_step = len(swing[0]), len(step[0]) // 2
        for which, J, (rows, des), w in ((0, Jn, swing, o.swing_weight),
                                         (1, Jt, step, o.step_weight)):
            if len(rows):
                if jn_v is None:
                    jn_v, jt_v = s.Jdot_v(q, v)
                a = J[rows] @ M
                r0 = J[rows] @ m0 + (jn_v, jt_v)[which][rows] - des
                Hq += 2 * w * a.T @ a
                f += 2 * w * a.T @ r0
        lb = np.concatenate([-self._umax, np.zeros(nb), np.full(n_eq, -np.inf)])
        ub = np.concatenate([self._umax, np.full(nb, np.inf), np.full(n_eq, np.inf)])
        ctx = dict(u0=u0, K=K, xt=xt, n_contacts=len(contacts),
                   unplanned=unplanned, M=M, m0=m0, nb=nb, n_ineq=n_ineq,
                   n_swing=n_swing, n_step=n_step)
        return (Hq, f, A, b, lb, ub), ctx

    def __call__(self, t: float, q, v) -> np.ndarray:
        s = self.system
        q, v = check_vector("q", q, s.nq), check_vector("v", v, s.nv)
        start = time.perf_counter()
        t_real, t = t, self.clock(t, q, v, s.phi(q)) if self._impacts else t
        data, ctx = self.build(t, q, v)
        sol = _solve(self.backend, data, ctx["n_ineq"])
        if self.options.unplanned == "best" and ctx["unplanned"]:
            data2, ctx2 = self.build(t, q, v, release=True)
            sol2 = _solve(self._released_backend, data2, ctx2["n_ineq"])
            both = sol.solve_time + sol2.solve_time
            if sol2.success and (not sol.success
                                 or _qp_cost(data2, sol2.z) < _qp_cost(data, sol.z)):
                sol, data, ctx = sol2, data2, ctx2
            sol = replace(sol, solve_time=both)
        nu, msg, relaxed = s.nu, "", False
        if not sol.success and self.options.slack_weight is not None:
            relaxed = True
            first = sol
            sol = _solve(self._relaxed_backend, self.relax(*data), ctx["n_ineq"])
            sol = replace(sol, solve_time=sol.solve_time + first.solve_time)
            msg = f"t = {t_real:.4f} s: exact QP failed ({first.status}); relaxed QP used"
        if sol.success:
            u = sol.z[:nu].copy()
            self._last_u = u
        else:
            u = self._fallback(ctx)
            msg = (f"t = {t_real:.4f} s: QP failed ({sol.status}); fallback "
                   f"{self.options.fallback.value}")
        if msg:
            log.warning(msg)
        st = self.stats
        st.t.append(t_real)
        st.clock.append(t)
        st.solve_time.append(sol.solve_time)
        st.total_time.append(time.perf_counter() - start)
        st.iterations.append(sol.iterations)
        st.n_contacts.append(ctx["n_contacts"])
        st.unplanned.append(ctx["unplanned"])
        st.failed.append(not sol.success)
        st.relaxed.append(relaxed)
        if msg:
            st.messages.append(msg)
        return u

    def relax(self, H, f, A, b, lb, ub):
        """The QP with slacks s on the contact rows: A z + s = b (or ≥ b on inequality
        rows), cost + w‖s‖²."""
        me, nz = A.shape[0], len(f)
        w = self.options.slack_weight
        H2 = np.zeros((nz + me, nz + me))
        H2[:nz, :nz] = H
        H2[nz:, nz:] = 2 * w * np.eye(me)
        return (H2, np.concatenate([f, np.zeros(me)]), np.hstack([A, np.eye(me)]), b,
                np.concatenate([lb, np.full(me, -np.inf)]),
                np.concatenate([ub, np.full(me, np.inf)]))

    def _fallback(self, ctx) -> np.ndarray:
        mode = self.options.fallback
        if mode is Fallback.LAST and self._last_u is not None:
            return self._last_u.copy()
        u = ctx["u0"] if mode is Fallback.NOMINAL else ctx["u0"] - ctx["K"] @ ctx["xt"]
        return np.clip(u, -self._umax, self._umax)

    def reset(self) -> None:
        """Forget the statistics, the warm start and the clock's phase resets."""
        self.stats = QPStats()
        self.backend = make_backend(self.options.solver, **self.options.solver_settings)
        self._relaxed_backend = make_backend(self.options.solver,
                                             **self.options.solver_settings)
        self._released_backend = make_backend(self.options.solver,
                                              **self.options.solver_settings)
        self._last_u = None
        self._offset = 0.0
        self._accepted = set()
        self._holding = {}
