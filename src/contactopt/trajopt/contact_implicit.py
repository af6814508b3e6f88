"""Contact-implicit trajectory optimization (thesis chapter 4) of any ContactSystem.

Knots ``k = 0 … N`` carry ``q_k, v_k``; knots ``1 … N`` carry the inputs ``u_k``, the
normal impulses-as-forces ``λ_N,k``, the friction components ``λ_D,k`` of the polyhedral
cone (4.18)–(4.19) (planar: ``λ_T+``, ``λ_T−``), the sliding-speed slacks ``γ_k``,
bilateral forces and the step ``h_k`` from knot k−1 to k. The program (4.1) holds

- backward-Euler dynamics (4.2): ``q_k − q_{k−1} − h_k N(q_k) v_k = 0`` and
  ``H_k (v_k − v_{k−1}) + h_k (C_k − B u_k − J_N,kᵀ λ_N,k − J_D,kᵀ λ_D,k
  − J_eq,kᵀ λ_eq,k) = 0``;
- complementarity (4.3)–(4.6) per contact, (4.18)–(4.19) in 3D, and joint limits (4.7)
  through the same normal-row code (they are frictionless unilateral rows of the model);
- ``φ(q_0) ≥ 0`` and the loop closures ``φ_eq(q_k) = 0`` at every knot.

Time steps are fixed, one free uniform ``h``, or per step with the pairwise
constraints (4.20). Costs: running ``Σ h_k ℓ(x_k, u_k)`` (ℓ evaluated at the end of each
step, where backward Euler puts the input), final ``ℓ_f(x_N)``, the minimum-travel
constraint (4.24), the half-gait symmetry (4.23) and the mechanical cost of transport
(4.22) (:mod:`contactopt.trajopt.costs`). Nothing is solved until :meth:`solve`.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..errors import DimensionError, ModelError, SolveError
from ..model import ContactSystem
from .program import KnotSpec, Term, TrajectoryProgram
from .solve import SolverOptions, solve_program
from .trajectory import ContactImplicitResult, Layout

TIME_STEPS = ("fixed", "uniform", "per_step")


class ContactImplicitProblem:
    """The contact-implicit program (4.1)–(4.7) of ``system`` over ``n_steps`` steps.

    Parameters
    ----------
    system : the ContactSystem
    n_steps : N, the number of time steps (N + 1 knots)
    duration : total time T (fixed or uniform steps: ``h = T/N``), or (lo, hi) bounds
    time_steps : "fixed", "uniform" (one free h) or "per_step" (h_k with (4.20))
    friction_directions : d of the polyhedral cone (4.18) for 3D contacts
    pair_segment : with per-step h, pose (4.20) separately within consecutive segments
        of this many steps (e.g. the two halves of a stride built from a half gait,
        whose own last pair is free); default ``None``: over the whole horizon
    """

    def __init__(self, system: ContactSystem, n_steps: int, *, duration=1.0,
                 time_steps: str = "fixed", friction_directions: int = 4,
                 step_bounds: tuple[float, float] | None = None,
                 pair_segment: int | None = None):
        if time_steps not in TIME_STEPS:
            raise ModelError(f"time_steps must be one of {TIME_STEPS}, got {time_steps!r}")
        if int(n_steps) < 1:
            raise DimensionError(f"n_steps must be at least 1, got {n_steps}")
        self.system, self.N, self.time_steps = system, int(n_steps), time_steps
        if pair_segment is not None and not 1 <= int(pair_segment) <= self.N:
            raise ModelError(f"pair_segment must be between 1 and n_steps = {self.N}, "
                             f"got {pair_segment}")
        self.pair_segment = self.N if pair_segment is None else int(pair_segment)
        lo, hi = (duration, duration) if np.isscalar(duration) else map(float, duration)
        if time_steps == "fixed" and lo != hi:
            raise ModelError("fixed time steps need one duration, not bounds; use "
                             "time_steps='uniform' or 'per_step' for a free duration")
        self.duration_bounds = (float(lo), float(hi))
        self.layout = Layout.of(system, friction_directions)
        self.program = TrajectoryProgram(self.N + 1, name=f"contact-implicit {system.name}")
        self._declare_variables(step_bounds)
        self._terms: dict[int, tuple] = {}
        self._add_dynamics()
        self._add_contact()
        self._add_time_constraints()

    # ------------------------------------------------------------------ variables
    def _declare_variables(self, step_bounds) -> None:
        s, L, p, N = self.system, self.layout, self.program, self.N
        steps = range(1, N + 1)
        p.add_variables("q", s.nq, guess=s.nominal_q)
        p.add_variables("v", s.nv)
        p.add_variables("u", s.nu, steps)
        if s.nu and np.any(np.isfinite(s.effort_limits) & (s.effort_limits > 0)):
            lim = np.where(s.effort_limits > 0, s.effort_limits, np.inf)
            p.set_bounds("u", -lim, lim)
        p.add_variables("lambda_n", s.n_contacts, steps, lower=0.0)
        p.add_variables("lambda_d", L.n_directions, steps, lower=0.0)
        p.add_variables("gamma", len(L.friction), steps, lower=0.0)
        p.add_variables("lambda_eq", s.n_bilateral, steps)
        T0 = self.duration_bounds[1] if np.isfinite(self.duration_bounds[1]) else 1.0
        h0 = T0 / N
        if self.time_steps == "per_step":
            lo, hi = step_bounds or (0.2 * self.duration_bounds[0] / N, 5.0 * h0)
            p.add_variables("h", 1, steps, lower=lo, upper=hi, guess=h0)
        else:
            lo, hi = (self.duration_bounds[0] / N, self.duration_bounds[1] / N)
            p.add_variables("h", 1, "global", lower=lo, upper=hi, guess=h0)

    def terms(self, k: int) -> tuple:
        """Symbolic H, C, φ, J_N, J_T at knot k (built once per knot)."""
        if k not in self._terms:
            q, v = self.program.var("q", k), self.program.var("v", k)
            self._terms[k] = self.system.sym.contact_terms(q, v)
        return self._terms[k]

    def friction_jacobian(self, k: int) -> ca.SX:
        """J_D at knot k: the cone directions D_i mapped to joint space (4.18)–(4.19)."""
        J_t = self.terms(k)[4]
        rows = [ca.mtimes(ca.DM(f.D), J_t[list(f.tangent_rows), :]) for f in self.layout.friction]
        return ca.vertcat(*rows) if rows else ca.SX(0, self.system.nv)

    # ------------------------------------------------------------------ constraints
    def _add_dynamics(self) -> None:
        s, p = self.system, self.program
        B = ca.DM(s.B)

        def kinematics(view):
            k1 = view.knot + 1
            q1, v1 = p.var("q", k1), p.var("v", k1)
            return q1 - view.q - p.var("h", k1) * s.sym.qdot(q1, v1)

        def momentum(view):
            k1 = view.knot + 1
            H, C, _, J_n, _ = self.terms(k1)
            force = ca.mtimes(B, p.var("u", k1)) if s.nu else 0
            force = force + ca.mtimes(J_n.T, p.var("lambda_n", k1)) if s.n_contacts else force
            if self.layout.n_directions:
                force = force + ca.mtimes(self.friction_jacobian(k1).T, p.var("lambda_d", k1))
            if s.n_bilateral:
                J_eq = s.sym.bilateral_J(p.var("q", k1))
                force = force + ca.mtimes(J_eq.T, p.var("lambda_eq", k1))
            return (ca.mtimes(H, p.var("v", k1) - view.v)
                    + p.var("h", k1) * (C - force))

        steps = range(self.N)
        p.add_constraint("dynamics:kinematics", kinematics, knots=steps)
        p.add_constraint("dynamics:momentum", momentum, knots=steps)
        if s.n_bilateral:
            p.add_constraint("bilateral", lambda view: s.sym.bilateral_phi(view.q))

    def _add_contact(self) -> None:
        s, p, L = self.system, self.program, self.layout
        if not s.n_contacts:
            return
        steps = range(1, self.N + 1)
        p.add_constraint("nonpenetration:initial", lambda view: self.terms(0)[2],
                         lower=0.0, upper=np.inf, knots=0)
        p.add_complementarity("complementarity:normal", lambda view: self.terms(view.knot)[2],
                              lambda view: view.lambda_n, knots=steps)
        if not L.friction:
            return

        def cone(view):
            lam_n, lam_d = view.lambda_n, view.lambda_d
            return ca.vertcat(*[f.mu * lam_n[f.index] - ca.sum1(lam_d[f.rows[0]:f.rows[1]])
                                for f in L.friction])

        def sliding(view):
            Jv = ca.mtimes(self.friction_jacobian(view.knot), view.v)
            g = view.gamma
            return ca.vertcat(*[g[j] + Jv[f.rows[0]:f.rows[1]] for j, f in enumerate(L.friction)])

        p.add_complementarity("complementarity:friction_cone", cone, lambda v: v.gamma,
                              knots=steps)
        p.add_complementarity("complementarity:sliding", sliding, lambda v: v.lambda_d,
                              knots=steps)

    def _add_time_constraints(self) -> None:
        p, N = self.program, self.N
        if self.time_steps != "per_step":
            return
        h = [p.var("h", k) for k in range(1, N + 1)]
        total = ca.sum1(ca.vertcat(*h))
        lo, hi = self.duration_bounds
        p.add_constraint("duration", total, lower=lo, upper=hi, knots=0)
        # (4.20): h_{2j−1} + h_{2j} = h_{2j+1} + h_{2j+2}, j = 1 … floor((n−3)/2),
        # with h_k (1-based) the step into knot k, i.e. h[k − 1] here, within each
        # segment of n = pair_segment steps (the last one possibly shorter)
        pairs = []
        for o in range(0, N, self.pair_segment):
            n = min(self.pair_segment, N - o)
            pairs += [h[o + 2 * j - 2] + h[o + 2 * j - 1] - h[o + 2 * j] - h[o + 2 * j + 1]
                      for j in range(1, (n - 3) // 2 + 1)]
        if pairs:
            p.add_constraint("time_steps:pairwise", ca.vertcat(*pairs), knots=0)

    # ------------------------------------------------------------------ contacts by name
    def contact_index(self, name: str) -> int:
        """The row of unilateral constraint ``name`` (a clear error if the model lacks it)."""
        for c in self.system.contacts:
            if c.name == name:
                return c.index
        raise ModelError(f"model {self.system.name!r} has no contact {name!r}; its "
                         f"unilateral constraints are "
                         f"{', '.join(c.name for c in self.system.contacts) or '(none)'}")

    def require_contact(self, name: str, knots: KnotSpec) -> None:
        """φ = 0 for contact ``name`` at ``knots`` (a keyframe such as a grasp)."""
        i = self.contact_index(name)
        self.program.add_constraint(f"keyframe:contact:{name}",
                                    lambda view: self.terms(view.knot)[2][i], knots=knots)

    def bound_normal_force(self, name: str, upper: float, knots: KnotSpec = None) -> None:
        """λ_N of contact ``name`` at most ``upper`` (0 forbids the contact)."""
        i = self.contact_index(name)
        ks = self.program.knots(range(1, self.N + 1) if knots is None else knots)
        b = self.program.block("lambda_n")
        for k in ks:
            if not b.has(k):
                raise DimensionError(f"contact forces live on knots 1…{self.N}, not {k}")
            b.upper[b.row(k), i] = upper

    # ------------------------------------------------------------------ states
    def set_state(self, knot: int, q=None, v=None) -> None:
        """Fix q and/or v at a knot: initial (0), final (−1) or a keyframe."""
        s = self.system
        if q is not None:
            self.program.fix("q", _vec("q", q, s.nq, knot), knot)
        if v is not None:
            self.program.fix("v", _vec("v", v, s.nv, knot), knot)

    def set_initial_state(self, q=None, v=None) -> None:
        """Fix q and/or v at the first knot."""
        self.set_state(0, q, v)

    def set_final_state(self, q=None, v=None) -> None:
        """Fix q and/or v at the last knot."""
        self.set_state(self.N, q, v)

    def bound(self, block: str, lower=None, upper=None, knots: KnotSpec = None) -> None:
        """Simple bounds on a variable block (fixed values are kept; see
        TrajectoryProgram.set_bounds)."""
        self.program.set_bounds(block, lower, upper, knots)

    def symbol(self, block: str, offset: int = 0) -> ca.SX:
        """Placeholder of ``q``, ``v``, ``u``, ``lambda_n``, … at the current knot."""
        return self.program.symbol(block, offset)

    # ------------------------------------------------------------------ costs
    def add_running_cost(self, name: str, term: Term) -> None:
        """``Σ_k h_k ℓ(x_k, u_k)`` over the steps k = 1 … N (4.1)."""
        p = self.program
        if callable(term) and not isinstance(term, ca.SX):
            p.add_cost(name, lambda view: view.h * term(view), knots=range(1, self.N + 1))
        else:
            p.add_cost(name, p.symbol("h") * ca.SX(term), knots=range(1, self.N + 1))

    def add_final_cost(self, name: str, term: Term) -> None:
        """A cost term evaluated at the last knot only."""
        self.program.add_cost(name, term, knots=self.N)

    def add_min_travel(self, coordinate: str, distance: float) -> None:
        """``q_N[i] ≥ q_0[i] + d_min`` (4.24) for the named coordinate."""
        i = _coordinate(self.system, coordinate)
        p = self.program
        p.add_constraint("min_travel", p.var("q", self.N)[i] - p.var("q", 0)[i],
                         lower=distance, upper=np.inf, knots=0)

    def add_periodicity(self, *, q_map=None, v_map=None, q_rows=None, v_rows=None) -> None:
        """``q_N = S_q q_0`` and ``v_N = S_v v_0`` on the selected rows (symmetry (4.23))."""
        self.program.add_periodicity("periodic:q", "q", symmetry=q_map, rows=q_rows)
        self.program.add_periodicity("periodic:v", "v", symmetry=v_map, rows=v_rows)

    # ------------------------------------------------------------------ guesses
    def set_initial_guess(self, guess=None, **blocks) -> None:
        """Warm start from an earlier result (any N: resampled in time) or from arrays
        per block (``q=(N+1)×nq``, ``u=N×nu``, …); shapes are checked here."""
        if isinstance(guess, ContactImplicitResult):
            blocks = {**guess.resampled(self.N), **blocks}
        elif guess is not None:
            raise DimensionError(f"a guess must be a ContactImplicitResult or keyword arrays, "
                                 f"got {type(guess).__name__}")
        for name, arr in blocks.items():
            b = self.program.block(name)
            arr = np.asarray(arr, float)
            if arr.ndim == 1 and b.size == 1:
                arr = arr[:, None]
            if (name == "h" and isinstance(guess, ContactImplicitResult)
                    and arr.shape != (b.copies, 1)):
                arr = np.full((b.copies, 1), float(np.mean(arr)))  # uniform ↔ per step
            if arr.shape != (b.copies, b.size):
                raise DimensionError(f"initial guess for {name!r} must have shape "
                                     f"{(b.copies, b.size)}, got {arr.shape}")
            b.guess[:] = arr

    # ------------------------------------------------------------------ solve
    def solve(self, options: SolverOptions | dict | None = None) -> ContactImplicitResult:
        """Solve over the complementarity strategy's schedule (relaxation ε → 0 default)."""
        options = SolverOptions.from_dict(options)
        raw = solve_program(self.program, dataclasses.replace(options, raise_on_failure=False))
        result = ContactImplicitResult.from_program(raw, self.system, self.layout, self.N)
        if not result.success and options.raise_on_failure:
            raise SolveError(f"contact-implicit solve of {self.system.name!r} failed: "
                             f"{raw.message}", status=raw.status, last_iterate=result,
                             problem=self)
        return result


def _vec(label, value, n, knot):
    arr = np.asarray(value, float).ravel()
    if arr.size != n:
        raise DimensionError(f"{label} at knot {knot} must have {n} entries, got {arr.size}")
    return arr


def _coordinate(system, name) -> int:
    if name not in system.q_names:
        raise ModelError(f"model {system.name!r} has no coordinate {name!r}; its "
                         f"coordinates are {', '.join(system.q_names)}")
    return system.q_names.index(name)
