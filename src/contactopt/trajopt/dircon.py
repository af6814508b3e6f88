"""DIRCON and hybrid DIRCON (thesis 5.1, (5.3)–(5.4), 5.1.1, 5.1.2) on the shared core.

A :class:`DirconProblem` is a sequence of :class:`Mode` s laid out on the knots of one
:class:`~contactopt.trajopt.program.TrajectoryProgram`: mode j owns ``knots`` consecutive
knots with one uniform step ``h:j``. Per knot: ``q, v, u`` and the acceleration ``vdot``;
per mode: the constraint forces ``lambda:j`` at its knots, the collocation forces
``lambda_c:j`` (λ̄) and velocity corrections ``gamma_c:j`` (γ̄) per interval, the offsets
``offset:j`` of its relative rows; per transition: the impulse ``impulse:j`` (Λ).

Constraint groups (named ``<kind>:<mode>``, built when :meth:`DirconProblem.solve` is
called so that knots the user fixed are not over-constrained):

- ``dynamics`` — H(q_k) v̇_k = B u_k − C(q_k, v_k) + J(q_k)ᵀ λ_k at every knot;
- ``collocation:q`` / ``collocation:v`` — the projected defect (5.3):
  q̇_c = N(q_c)(v_c + J(q_c)ᵀ γ̄) and H(q_c) v̇_c = B u_c − C(q_c, v_c) + J(q_c)ᵀ λ̄,
  with the Hermite–Simpson midpoint and first-order-hold input of 3.3.1;
- ``manifold:position`` / ``:velocity`` / ``:acceleration`` — φ = ψ = α = 0 at knots (5.4);
- ``friction`` — μ²λ_N² ≥ ‖λ_T‖² (5.1.1) or the polyhedral cone, λ_N ≥ 0 by bounds, on
  the knot forces and on the impulses;
- ``guard`` — every inactive unilateral constraint (lifted foot, joint limit) φ ≥ 0;
  with ``transition_guards=False`` none at a mode's first knot after a mode change
  (``jump:q`` makes its q the last knot's, where each row is guarded or on the manifold)
  and, at a mode's last knot, none for the contacts the next mode holds (φ = 0 at its
  first knot): there a guard repeats a row, degenerate (LICQ fails) when it is active;
- ``jump:q`` / ``jump:v`` — (5.10)–(5.11) as H(q⁻)(v⁺ − v⁻) = J⁺(q⁻)ᵀ Λ, the next
  mode's manifold rows at its first knot are the post-impact conditions and touchdown.
  With ``liftoff_continuity=True`` a transition whose next active set is a subset of the
  last one's (a lift-off, or two sub-modes of one active set) has no impulse: Λ is fixed
  at 0 (J⁺ v⁻ = 0 already, so (5.11) forces Λ = 0, v⁺ = v⁻), ``jump:v`` is v⁺ = v⁻, and
  the next mode's velocity rows at its first knot and the impulse's friction rows are left
  out (implied) — in the default transcription those rows are linearly dependent at every
  solution (LICQ fails there);
- ``implied_normal_bounds=False`` drops the bounds λ_N ≥ 0 of contacts whose polyhedral
  friction rows μλ_N ± λ_T ≥ 0 imply them (the same set; three active rows on two
  variables at an unloaded contact otherwise).

``projection`` selects the transcription studied in the dircon-accuracy study:
"dircon" (the above), "acceleration" (only α = 0, at knots and collocation points: drifts)
and "all" (standard collocation plus φ = ψ = 0 at knots: over-constrained, Remark 5.1).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import DimensionError, ModelError, SolveError
from .collocation import collocation_point
from .complementarity import ExactPenalty
from .manifold import ActiveSet
from .program import TrajectoryProgram
from .solve import SolveInterrupted, SolverOptions, solve_program

PROJECTIONS = ("dircon", "acceleration", "all")
# variable kinds ``DirconProblem(scale=...)`` may scale (TrajectoryProgram.add_variables):
# inputs, accelerations, knot and collocation forces, impulses
SCALED = ("u", "vdot", "lambda", "impulse")
FRICTION = ("cone", "polyhedral", "none")


@dataclass(frozen=True)
class Mode:
    """One hybrid mode: the unilateral constraints it holds (``active``; loop closures are
    always held), its number of knots, its duration (fixed, or (lo, hi)) and the rows
    made relative (``None``: every tangent row, so a stance foot's x is free)."""

    name: str
    active: tuple[str, ...] = ()
    knots: int = 10
    duration: float | tuple[float, float] = 1.0
    relative: tuple[str, ...] | None = None

    def bounds(self) -> tuple[float, float]:
        """The mode's duration bounds (lo, hi), validated."""
        lo, hi = ((self.duration, self.duration) if np.isscalar(self.duration)
                  else tuple(map(float, self.duration)))
        if not 0 < lo <= hi:
            raise ModelError(f"mode {self.name!r}: duration bounds {self.duration} must "
                             f"satisfy 0 < lo ≤ hi")
        return float(lo), float(hi)


class DirconProblem:
    """Hybrid DIRCON of ``system`` over ``modes``; see the module docstring. ``scale``
    ({kind: scale}, kinds in SCALED) makes the solver's variables of that kind value /
    scale (e.g. forces in units of body weight); the problem is unchanged."""

    def __init__(self, system, modes, *, projection: str = "dircon", friction: str = "cone",
                 guards: bool = True, friction_directions: int = 4,
                 step_bounds: tuple[float, float] | None = None, name: str | None = None,
                 scale: dict | None = None, liftoff_continuity: bool = False,
                 implied_normal_bounds: bool = True, transition_guards: bool = True):
        if projection not in PROJECTIONS:
            raise ModelError(f"projection must be one of {PROJECTIONS}, got {projection!r}")
        if friction not in FRICTION:
            raise ModelError(f"friction must be one of {FRICTION}, got {friction!r}")
        modes = tuple(modes)
        if not modes:
            raise ModelError("a DIRCON problem needs at least one mode")
        names = [m.name for m in modes]
        if len(set(names)) != len(names):
            raise ModelError(f"mode names must be distinct, got {names}")
        self.system, self.modes, self.projection = system, modes, projection
        self.friction, self.guards, self.friction_directions = friction, guards, \
            friction_directions
        self.sets = [ActiveSet(system, m.active, where=f"mode {m.name!r}") for m in modes]
        self.liftoff_continuity = bool(liftoff_continuity)
        self.implied_normal_bounds = bool(implied_normal_bounds)
        self.transition_guards = bool(transition_guards)
        self.relative = [self._relative_rows(m, a) for m, a in zip(modes, self.sets)]
        self.starts = list(np.cumsum([0] + [m.knots for m in modes])[:-1])
        for m in modes:
            if int(m.knots) < 2:
                raise DimensionError(f"mode {m.name!r} needs at least 2 knots, got {m.knots}")
        self.n_knots = int(sum(m.knots for m in modes))
        self.program = TrajectoryProgram(self.n_knots, name=name or f"dircon {system.name}")
        self._step_bounds = step_bounds
        bad = sorted(set(scale or {}) - set(SCALED))
        if bad:
            raise ModelError(f"scale: unknown variable kinds {bad}; known: {list(SCALED)}")
        self.scale = dict(scale or {})
        self._declare()
        self._built = False
        self._cache: dict = {}

    # ------------------------------------------------------------------ layout
    @staticmethod
    def _relative_rows(mode: Mode, active: ActiveSet) -> list[int]:
        if mode.relative is None:
            return [i for i, r in enumerate(active.rows) if r.kind == "tangent"]
        return [active.index(r) for r in mode.relative]

    def mode_index(self, mode) -> int:
        """Index of a mode given by position or name."""
        if isinstance(mode, (int, np.integer)):
            if not -len(self.modes) <= mode < len(self.modes):
                raise DimensionError(f"mode {mode} is outside 0…{len(self.modes) - 1}")
            return int(mode) % len(self.modes)
        for j, m in enumerate(self.modes):
            if m.name == mode:
                return j
        raise ModelError(f"no mode {mode!r}; modes are {', '.join(m.name for m in self.modes)}")

    def knots(self, mode) -> range:
        """The knots of ``mode`` (name or index) in the program's numbering."""
        j = self.mode_index(mode)
        return range(self.starts[j], self.starts[j] + self.modes[j].knots)

    def mode_of(self, knot: int) -> int:
        """The mode a knot belongs to."""
        return int(np.searchsorted(self.starts, knot, side="right") - 1)

    def _declare(self) -> None:
        s, p = self.system, self.program
        p.add_variables("q", s.nq, guess=s.nominal_q)
        p.add_variables("v", s.nv)
        sc = self.scale.get
        p.add_variables("u", s.nu, scale=sc("u"))
        if s.nu and np.any(np.isfinite(s.effort_limits) & (s.effort_limits > 0)):
            lim = np.where(s.effort_limits > 0, s.effort_limits, np.inf)
            p.set_bounds("u", -lim, lim)
        p.add_variables("vdot", s.nv, scale=sc("vdot"))
        for j, (m, a) in enumerate(zip(self.modes, self.sets)):
            lo, hi = m.bounds()
            hlo, hhi = lo / (m.knots - 1), hi / (m.knots - 1)
            if self._step_bounds is not None:
                hlo, hhi = max(hlo, self._step_bounds[0]), min(hhi, self._step_bounds[1])
            if hlo > hhi:
                raise ModelError(f"mode {m.name!r}: its duration bounds and the step bounds "
                                 f"{self._step_bounds} leave no admissible step")
            p.add_variables(f"h:{j}", 1, "global", lower=hlo, upper=hhi,
                            guess=0.5 * (hlo + hhi))
            ks = self.knots(j)
            p.add_variables(f"lambda:{j}", a.size, ks, scale=sc("lambda"))
            p.add_variables(f"lambda_c:{j}", a.size, ks[:-1], scale=sc("lambda"))
            if self.projection == "dircon":
                p.add_variables(f"gamma_c:{j}", a.size, ks[:-1])
            p.add_variables(f"offset:{j}", len(self.relative[j]), "global")
            implied = set() if self.implied_normal_bounds else self._implied_normals(a)
            normals = [i for i, r in enumerate(a.rows) if r.kind == "normal"
                       and i not in implied]
            if normals:
                low = np.full(a.size, -np.inf)
                low[normals] = 0.0
                p.set_bounds(f"lambda:{j}", low, None)
            if j + 1 < len(self.modes):
                nxt = self.sets[j + 1]
                p.add_variables(f"impulse:{j}", nxt.size, "global", scale=sc("impulse"))
                implied = set() if self.implied_normal_bounds else self._implied_normals(nxt)
                low = np.array([0.0 if r.kind == "normal" and i not in implied
                                else -np.inf for i, r in enumerate(nxt.rows)])
                if self.continuous(j):   # no impulse at a lift-off (module docstring)
                    p.set_bounds(f"impulse:{j}", np.zeros(nxt.size), np.zeros(nxt.size))
                else:
                    p.set_bounds(f"impulse:{j}", low if nxt.size else None, None)

    def continuous(self, j: int) -> bool:
        """Whether the transition after mode j is impulse-free by construction
        (``liftoff_continuity`` and the next active set's rows a subset of mode j's)."""
        return (self.liftoff_continuity and j + 1 < len(self.modes) and
                {r.name for r in self.sets[j + 1].rows} <= {r.name for r in self.sets[j].rows})

    def _implied_normals(self, a: ActiveSet) -> set[int]:
        """Normal rows whose λ_N ≥ 0 the polyhedral friction rows imply (they add to
        2μλ_N ≥ 0 in the plane, to a positive multiple of λ_N in 3D)."""
        if self.friction != "polyhedral":
            return set()
        return {i for _, i, t, mu in a.unilateral_contacts()
                if t and mu > 0 and (len(t) == 1 or self.friction_directions >= 2)}

    # ------------------------------------------------------------------ symbolic terms
    def _dyn_terms(self, q, v, j):
        s, a = self.system, self.sets[j]
        return s.sym.mass_matrix(q), s.sym.bias(q, v), a.jacobian(q)

    def _forcing(self, q, v, u, lam, j):
        """B u − C(q, v) + J(q)ᵀ λ, and H(q): the manipulator equations (3.1)."""
        H, C, J = self._dyn_terms(q, v, j)
        rhs = -C
        if self.system.nu:
            rhs = rhs + ca.mtimes(ca.DM(self.system.B), u)
        if self.sets[j].size:
            rhs = rhs + ca.mtimes(J.T, lam)
        return H, rhs, J

    def _interval(self, k: int) -> dict:
        """Collocation-point quantities of the interval from knot k to k+1 (3.3.1)."""
        if k in self._cache:
            return self._cache[k]
        p, s, j = self.program, self.system, self.mode_of(k)
        h = p.var(f"h:{j}")
        q0, v0, a0, u0 = (p.var(n, k) for n in ("q", "v", "vdot", "u"))
        q1, v1, a1, u1 = (p.var(n, k + 1) for n in ("q", "v", "vdot", "u"))
        qc, qdc = collocation_point(q0, q1, s.sym.qdot(q0, v0), s.sym.qdot(q1, v1), h)
        vc, vdc = collocation_point(v0, v1, a0, a1, h)
        uc = 0.5 * (u0 + u1)
        lam_c = p.var(f"lambda_c:{j}", k)
        H, rhs, J = self._forcing(qc, vc, uc, lam_c, j)
        vq = vc
        if self.projection == "dircon" and self.sets[j].size:
            vq = vc + ca.mtimes(J.T, p.var(f"gamma_c:{j}", k))
        out = {"view": _PointView(q=qc, v=vc, u=uc, vdot=vdc),
               "q": qdc - s.sym.qdot(qc, vq), "v": ca.mtimes(H, vdc) - rhs,
               "alpha": (ca.mtimes(J, vdc) + self.sets[j].jdot_v(qc, vc))
               if self.sets[j].size else ca.SX(0, 1)}
        self._cache[k] = out
        return out

    # ------------------------------------------------------------------ transcription
    def _fixed(self, block: str, k: int) -> bool:
        b = self.program.block(block)
        r = b.row(k)
        return bool(np.all(b.lower[r] == b.upper[r]))

    def _position_rows(self, j: int, k: int) -> list[int]:
        """Position rows of mode j at knot k, less those already implied: non-relative
        rows at a fixed q (constants), or at a mode's first knot a non-relative row also
        held by the previous mode."""
        a = self.sets[j]
        rows = list(range(a.size))
        if self._fixed("q", k):  # the relative rows still define their offsets
            return [i for i in rows if i in self.relative[j]]
        if j and k == self.starts[j]:
            prev = {r.name for i, r in enumerate(self.sets[j - 1].rows)
                    if i not in self.relative[j - 1]}
            rows = [i for i in rows if i in self.relative[j] or a.rows[i].name not in prev]
        return rows

    def _add_mode(self, j: int) -> None:
        p, a, m = self.program, self.sets[j], self.modes[j]
        ks = self.knots(j)
        tag = m.name

        def dynamics(view):
            H, rhs, _ = self._forcing(view.q, view.v, view.u, view[f"lambda:{j}"], j)
            return ca.mtimes(H, view.vdot) - rhs

        p.add_constraint(f"dynamics:{tag}", dynamics, knots=ks)
        p.add_constraint(f"collocation:q:{tag}", lambda view: self._interval(view.knot)["q"],
                         knots=ks[:-1])
        p.add_constraint(f"collocation:v:{tag}", lambda view: self._interval(view.knot)["v"],
                         knots=ks[:-1])
        if self.projection != "dircon" and a.size:
            p.add_constraint(f"collocation:alpha:{tag}",
                             lambda view: self._interval(view.knot)["alpha"], knots=ks[:-1])
        if a.size:
            self._add_manifold(j, ks)
        self._add_friction(j, ks)
        inactive = a.inactive_unilateral()
        if self.guards and inactive:
            free = [k for k in ks if not self._fixed("q", k)]
            ends = {}
            if not self.transition_guards:     # see the module docstring's ``guard``
                if j and ks[0] in free:
                    ends[ks[0]] = []
                if j + 1 < len(self.modes) and ks[-1] in free:
                    held = set(self.sets[j + 1].inactive_unilateral())
                    ends[ks[-1]] = [i for i in inactive if i in held]
            inner = [k for k in free if k not in ends]
            if inner:
                p.add_constraint(f"guard:{tag}",
                                 lambda view: self.system.sym.phi(view.q)[inactive],
                                 lower=0.0, upper=np.inf, knots=inner)
            for k, rows in ends.items():
                if rows:
                    p.add_constraint(f"guard:{tag}:{k}",
                                     lambda view, rows=rows: self.system.sym.phi(view.q)[rows],
                                     lower=0.0, upper=np.inf, knots=[k])

    def _add_manifold(self, j: int, ks) -> None:
        p, a, tag = self.program, self.sets[j], self.modes[j].name
        rel = self.relative[j]
        if self.projection != "acceleration":
            pos = []
            for k in ks:
                rows = self._position_rows(j, k)
                if not rows:
                    continue
                val = a.position(p.var("q", k))
                if rel:
                    val = val - _scatter(p.var(f"offset:{j}"), rel, a.size)
                pos.append(val[rows])
            if pos:
                p.add_constraint(f"manifold:position:{tag}", ca.vertcat(*pos), knots=0)
            # after an impulse-free transition J v = 0 at the first knot is implied by
            # v⁺ = v⁻ and the previous mode's rows (a superset)
            skip = {ks[0]} if j and self.continuous(j - 1) else set()
            vel = [ca.mtimes(a.jacobian(p.var("q", k)), p.var("v", k)) for k in ks
                   if not (self._fixed("q", k) and self._fixed("v", k)) and k not in skip]
            if vel:
                p.add_constraint(f"manifold:velocity:{tag}", ca.vertcat(*vel), knots=0)
        p.add_constraint(f"manifold:acceleration:{tag}",
                         lambda view: ca.mtimes(a.jacobian(view.q), view.vdot)
                         + a.jdot_v(view.q, view.v), knots=ks)

    def _cone(self, lam, a: ActiveSet) -> list:
        rows = []
        for _, i, t, mu in a.unilateral_contacts():
            if not t or self.friction == "none":
                continue
            if self.friction == "cone":
                rows.append(mu ** 2 * lam[i] ** 2 - ca.sumsqr(lam[t]))
            elif len(t) == 1:
                rows += [mu * lam[i] - lam[t[0]], mu * lam[i] + lam[t[0]]]
            else:
                d = self.friction_directions
                scale = mu * np.cos(np.pi / d)  # the inscribed pyramid
                for th in 2 * np.pi * np.arange(d) / d:
                    rows.append(scale * lam[i] - np.cos(th) * lam[t[0]] - np.sin(th) * lam[t[1]])
        return rows

    def _add_friction(self, j: int, ks) -> None:
        p, a, tag = self.program, self.sets[j], self.modes[j].name
        if self._cone(ca.SX.sym("l", a.size), a):
            p.add_constraint(f"friction:{tag}",
                             lambda view: ca.vertcat(*self._cone(view[f"lambda:{j}"], a)),
                             lower=0.0, upper=np.inf, knots=ks)

    def _add_jump(self, j: int) -> None:
        """(5.10)–(5.11) between mode j's last knot and mode j+1's first."""
        p, s = self.program, self.system
        k = self.starts[j + 1] - 1
        q0, v0, v1 = p.var("q", k), p.var("v", k), p.var("v", k + 1)
        tag = f"{self.modes[j].name}->{self.modes[j + 1].name}"
        p.add_constraint(f"jump:q:{tag}", p.var("q", k + 1) - q0, knots=0)
        nxt = self.sets[j + 1]
        if self.continuous(j):   # Λ = 0: v⁺ = v⁻ (module docstring)
            p.add_constraint(f"jump:v:{tag}", v1 - v0, knots=0)
            return
        imp = ca.mtimes(nxt.jacobian(q0).T, p.var(f"impulse:{j}")) if nxt.size else 0
        p.add_constraint(f"jump:v:{tag}", ca.mtimes(s.sym.mass_matrix(q0), v1 - v0) - imp,
                         knots=0)
        cone = self._cone(p.var(f"impulse:{j}"), nxt)
        if cone:
            p.add_constraint(f"friction:impulse:{tag}", ca.vertcat(*cone), lower=0.0,
                             upper=np.inf, knots=0)

    def _check_fixed_states(self) -> None:
        """A fixed q (v) must lie on its mode's manifold: its rows are constants, so an
        off-manifold value would otherwise go unnoticed. Refused before solving."""
        p = self.program
        for j, (m, a) in enumerate(zip(self.modes, self.sets)):
            fixed_rows = [i for i in range(a.size) if i not in self.relative[j]]
            for k in self.knots(j):
                if not (a.size and self._fixed("q", k)):
                    continue
                q = p.block("q").lower[p.block("q").row(k)]
                bad = {a.rows[i].name: g for i, g in zip(fixed_rows, a.position_num(q)
                                                         [fixed_rows]) if abs(g) > 1e-9}
                if self._fixed("v", k):
                    v = p.block("v").lower[p.block("v").row(k)]
                    bad.update({f"{r.name} (velocity)": g for r, g in
                                zip(a.rows, a.jacobian_num(q) @ v) if abs(g) > 1e-9})
                if bad:
                    listed = ", ".join(f"{n} = {g:.3g}" for n, g in bad.items())
                    raise ModelError(f"the state fixed at knot {k} is off the manifold of "
                                     f"mode {m.name!r}: {listed}; move it onto the "
                                     f"constraints or change the mode's active set")

    def build(self) -> TrajectoryProgram:
        """Add the transcription's constraint groups (once); returns the program."""
        if not self._built:
            self._check_fixed_states()
            for j in range(len(self.modes)):
                self._add_mode(j)
                if j + 1 < len(self.modes):
                    self._add_jump(j)
            self._built = True
        return self.program

    # ------------------------------------------------------------------ user API
    def set_state(self, knot: int, q=None, v=None) -> None:
        """Fix q and/or v at a knot (0: initial, −1: final, or a keyframe)."""
        self._not_built("set_state")
        for label, val, n in (("q", q, self.system.nq), ("v", v, self.system.nv)):
            if val is not None:
                arr = np.asarray(val, float).ravel()
                if arr.size != n:
                    raise DimensionError(f"{label} at knot {knot} must have {n} entries, "
                                         f"got {arr.size}")
                self.program.fix(label, arr, knot)

    def set_initial_state(self, q=None, v=None) -> None:
        """Fix q and/or v at the first knot."""
        self.set_state(0, q, v)

    def set_final_state(self, q=None, v=None) -> None:
        """Fix q and/or v at the last knot."""
        self.set_state(self.n_knots - 1, q, v)

    def bound(self, block: str, lower=None, upper=None, knots=None) -> None:
        """Simple bounds on a variable block (fixed values are kept; see
        TrajectoryProgram.set_bounds)."""
        self.program.set_bounds(block, lower, upper, knots)

    def set_total_duration(self, lower: float, upper: float) -> None:
        """lower ≤ Σ_j (N_j − 1) h_j ≤ upper."""
        p = self.program
        total = sum((m.knots - 1) * p.var(f"h:{j}") for j, m in enumerate(self.modes))
        p.add_constraint("duration", total, lower=lower, upper=upper, knots=0)

    def add_running_cost(self, name: str, term, *, quadrature: str = "simpson") -> None:
        """∫ ℓ dt over every mode, ``term(view)`` reading ``view.q``, ``view.v``,
        ``view.u``, ``view.vdot``. Simpson's rule on the Hermite spline (default:
        h/6 (ℓ_k + 4 ℓ_c + ℓ_{k+1}) with ℓ_c at the collocation point and u_c, fourth
        order like the dynamics) or the trapezoid rule (knots only, as in (5.4))."""
        if quadrature not in ("simpson", "trapezoid"):
            raise ModelError(f"quadrature must be 'simpson' or 'trapezoid', got "
                             f"{quadrature!r}")
        p = self.program
        if not callable(term) or isinstance(term, (ca.SX, ca.MX, ca.DM)):
            term = self._placeholder_term(ca.SX(term))
        for j, m in enumerate(self.modes):
            ks = self.knots(j)
            ends = (ks[0], ks[-1])
            w_end, w_mid = (1 / 6, 1 / 3) if quadrature == "simpson" else (0.5, 1.0)
            p.add_cost(f"{name}:{m.name}",
                       lambda view, j=j, ends=ends, a=w_end, b=w_mid:
                       (a if view.knot in ends else b) * p.var(f"h:{j}") * term(view),
                       knots=ks)
            if quadrature == "simpson":
                p.add_cost(f"{name}:{m.name}:midpoints",
                           lambda view, j=j: (2 / 3) * p.var(f"h:{j}")
                           * term(self._interval(view.knot)["view"]), knots=ks[:-1])

    def _placeholder_term(self, expr: ca.SX):
        """A term written in placeholders (``symbol("u")``) as a callable of a view."""
        names = ("q", "v", "u", "vdot")
        syms = [self.program.symbol(n) for n in names]
        other = [k for k, sym in self.program._placeholders.items()
                 if k[0] not in names or k[1] != 0]
        if any(ca.depends_on(expr, self.program._placeholders[k]) for k in other):
            raise ModelError("a running cost may use only q, v, u, vdot at the current "
                             "knot; write a callable of the knot view for anything else")
        return lambda view: ca.substitute([expr], syms, [view[n] for n in names])[0]

    def symbol(self, block: str, offset: int = 0) -> ca.SX:
        """Placeholder of ``q``, ``v``, ``u``, ``vdot``, … at the current knot."""
        return self.program.symbol(block, offset)

    def set_initial_guess(self, **blocks) -> None:
        """Guesses per block, e.g. ``q=(n_knots × nq)``; shapes are checked."""
        for name, arr in blocks.items():
            self.program.set_guess(name, arr)

    def add_final_cost(self, name: str, term) -> None:
        """A cost term evaluated at the last knot only."""
        self.program.add_cost(name, term, knots=self.n_knots - 1)

    def add_periodicity(self, name: str = "periodic", *, q_map=None, v_map=None,
                        q_rows=None, v_rows=None, first: int = 0, last: int = -1) -> None:
        """q_last = S_q q_first, v_last = S_v v_first on the selected rows (a left/right
        map for a half-gait; drop the forward coordinate from ``q_rows`` to let it move)."""
        self.program.add_periodicity(f"{name}:q", "q", symmetry=q_map, rows=q_rows,
                                     first=first, last=last)
        self.program.add_periodicity(f"{name}:v", "v", symmetry=v_map, rows=v_rows,
                                     first=first, last=last)

    def offset(self, mode) -> ca.SX:
        """The offsets c of ``mode``'s relative rows (e.g. the stance foot's x)."""
        return self.program.var(f"offset:{self.mode_index(mode)}")

    def seed(self, rng: np.random.Generator | None = None, *, q=None, noise: float = 0.0,
             durations=None) -> None:
        """The thesis's initial guess (5.5): a constant pose, white-noise inputs."""
        p = self.program
        p.set_guess("q", self.system.nominal_q if q is None else q)
        if self.system.nu and noise:
            rng = rng or np.random.default_rng(0)
            p.set_guess("u", noise * rng.standard_normal((self.n_knots, self.system.nu)))
        for j, m in enumerate(self.modes):
            T = (durations[j] if durations is not None else np.mean(m.bounds()))
            b = p.block(f"h:{j}")
            b.guess[:] = np.clip(T / (m.knots - 1), b.lower, b.upper)

    def _not_built(self, what: str) -> None:
        if self._built:
            raise ModelError(f"{what}: the transcription is built already (after solve); "
                             f"build a new problem to change fixed states")

    # ------------------------------------------------------------------ solve
    def solve(self, options=None):
        """Build and solve; returns a :class:`~contactopt.trajopt.dircon_result.
        DirconResult`. A failure raises SolveError carrying the result (the last iterate,
        residuals by constraint group) unless ``raise_on_failure=False``."""
        from .dircon_result import DirconResult

        opts = dict(options.__dict__) if isinstance(options, SolverOptions) else \
            dict(options or {})
        raise_on_failure = opts.pop("raise_on_failure", True)
        opts.setdefault("strategy", ExactPenalty(schedule=(0.0,)))
        try:
            raw = solve_program(self.build(), SolverOptions.from_dict(
                {**opts, "raise_on_failure": False}))
        except SolveInterrupted as stop:    # Ctrl-C: the last iterate as a DirconResult
            stop.last_iterate = DirconResult.from_program(stop.last_iterate, self)
            raise
        result = DirconResult.from_program(raw, self)
        if not result.success and raise_on_failure:
            raise SolveError(f"DIRCON solve of {self.system.name!r} over modes "
                             f"{[m.name for m in self.modes]} failed: {raw.message}",
                             status=raw.status, last_iterate=result, problem=self)
        return result


class _PointView:
    """The collocation point's q, v, u, v̇ for running-cost terms (Simpson's rule)."""

    def __init__(self, **values):
        self.__dict__.update(values)
        self.knot = None

    def __getitem__(self, name):
        return self.__dict__[name]


def _scatter(values: ca.SX, rows: list[int], size: int) -> ca.SX:
    """A size-vector with ``values`` at ``rows`` and zeros elsewhere."""
    out = ca.SX.zeros(size)
    for i, r in enumerate(rows):
        out[r] = values[i]
    return out
