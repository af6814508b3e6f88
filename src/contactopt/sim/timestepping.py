"""Time-stepping simulation (3.7)–(3.13) of any ContactSystem.

Each step solves the contact LCP of :mod:`contactopt.sim.contact_lcp` for impulses and
advances

    v_{k+1} = v_k + H(q̄)⁻¹ (h (B u_k − C(q̄, v_k)) + J(q̄)ᵀ λ + p_k)       (3.8)
    q_{k+1} = q_k + h v_{k+1}                                             (3.9)

(on the unit sphere for a quaternion base: ``system.integrate``). Friction is the exact
cone in the plane (3.11)–(3.13) and a d-sided polyhedral cone in 3D; joint limits are
frictionless unilateral rows; loop closures are equalities with velocity-level
stabilization; springs and dampers are in C. ``q̄`` is ``q_k`` (``linearization=
"current"``, the default) or ``q_k + h v_k`` (``"predicted"``, the thesis's example).

The step is compiled: the fused CasADi function and Lemke's method run in one native
call (:mod:`contactopt.sim.native`). If Lemke fails, block projected Gauss–Seidel over
the contacts (:mod:`contactopt.sim.fallback`) takes the step and the result marks it;
if that fails too, a SolveError carries the partial result as ``last_iterate``.

The scheme is first order: a block sliding to rest stops within O(h) of the exact time,
and contact constraints hold at velocity level, so gaps drift by O(h²) per step of
curvature, corrected by the φ/h term of (3.10).
"""
from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from ..errors import DimensionError, SolveError, check_vector
from ..model import ContactSystem
from .contact_lcp import StepFunction
from .fallback import block_gauss_seidel
from .lcp import LCPStatus, Lemke
from .native import build_native_step
from .result import SimStatus, SimulationResult

Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class TimeSteppingOptions:
    """Options of the time stepper; unknown keys are refused by the constructor.

    h : time step (s)
    friction_directions : d of the polyhedral cone in 3D (planar models use ±J_T)
    linearization : "current" (q̄ = q_k) or "predicted" (q̄ = q_k + h v_k)
    native : compile the step to C when a compiler exists
    fallback : take a step by block projected Gauss–Seidel when Lemke fails
    lcp_accept : largest complementarity residual accepted from Lemke
    lcp_max_pivots : Lemke's pivot limit (default 10 × the LCP size, at least 50)
    saturate : clip controller outputs to the actuators' effort limits
    active_tolerance : normal impulse above which a constraint counts as active
    """

    h: float = 1e-3
    friction_directions: int = 4
    linearization: str = "current"
    native: bool = True
    fallback: bool = True
    lcp_accept: float = 1e-8
    lcp_max_pivots: int | None = None
    saturate: bool = True
    active_tolerance: float = 1e-12

    def __post_init__(self):
        if not self.h > 0:
            raise DimensionError(f"time step h must be positive, got {self.h}")
        if self.linearization not in ("current", "predicted"):
            raise DimensionError("linearization must be 'current' or 'predicted', got "
                                 f"{self.linearization!r}")


@dataclass(frozen=True)
class Disturbance:
    """A generalized impulse ``impulse`` (nv, N·s or N·m·s) applied at ``time``."""

    time: float
    impulse: np.ndarray


@dataclass(frozen=True)
class StepOutcome:
    q: np.ndarray
    v: np.ndarray
    z: np.ndarray          # LCP unknowns [λ_N, λ_D, γ] (impulses)
    iterations: int
    fallback: bool


class TimeStepper:
    """The time stepper of one system: build once (compiles), step many times."""

    def __init__(self, system: ContactSystem, options: TimeSteppingOptions | None = None,
                 **changes):
        self.system = system
        self.options = options or TimeSteppingOptions(**changes)
        if options is not None and changes:
            self.options = TimeSteppingOptions(**{**asdict(options), **changes})
        self.step_function = StepFunction(system, self.options.friction_directions)
        L = self.layout = self.step_function.layout
        self._native = (build_native_step(self.step_function.function, L.n, L.nc,
                                          system.nv, L.m, L.d if L.nf else 0)
                        if self.options.native else None)
        self._max_iter = self.options.lcp_max_pivots or max(50, 10 * L.n)
        self._lemke = Lemke(accept=self.options.lcp_accept, max_iter=self._max_iter)
        self._local = Lemke()      # the fallback's per-contact solves (small, default limits)
        self._mu = system.mu
        self._effort = np.asarray(system.effort_limits, float)
        self._quaternion = system.has_quaternion
        self._u_shape = (system.nu,)
        self._clip = self.options.saturate and bool(np.isfinite(self._effort).any())

    @property
    def backend(self) -> str:
        """Which step implementation runs: the fused native kernel or CasADi plus Lemke."""
        return "native" if self._native is not None else f"casadi+{self._lemke.method}"

    def step(self, q, v, u=None, impulse=None) -> StepOutcome:
        """One step of (3.7)–(3.13) from (q, v) with input u and an optional impulse."""
        s = self.system
        q, v = check_vector("q", q, s.nq), check_vector("v", v, s.nv)
        u = np.zeros(s.nu) if u is None else check_vector("u", u, s.nu)
        p = None if impulse is None else check_vector("impulse", impulse, s.nv)
        return self._step(q, v, u, p)

    def _step(self, q, v, u, p) -> StepOutcome:
        s, h, sf = self.system, self.options.h, self.step_function
        q_bar = q if self.options.linearization == "current" else s.integrate(q, v, h)
        x = sf.pack(q_bar, q, v, u, h, 1.0 / h, p)
        fell_back = False
        if self._native is not None:
            code, iters, res = self._native(x, self._max_iter, 1e-12)
            if code == 0 and res <= self.options.lcp_accept:
                z, v_next = self._native.z[:self.layout.n].copy(), self._native.vnext.copy()
                return StepOutcome(self._advance(q, v_next), v_next, z, iters, False)
            M, b, vf, A = sf.split(self._native.buf)
        else:
            M, b, vf, A = sf.split(np.asarray(sf.function(x)).ravel())
            z = self._separated(b)
            if z is not None:
                v_next = vf + A @ z[:self.layout.nc]
                return StepOutcome(self._advance(q, v_next), v_next, z, 0, False)
        # retry with another covering vector, then fall back
        sol = self._lemke.solve(M, b, 1.0 + np.arange(len(b)) / max(len(b), 1), check=False)
        if sol.status is LCPStatus.SOLVED:
            z, iters = sol.z, sol.iterations
        elif self.options.fallback:
            z = block_gauss_seidel(M, b, self.layout, solver=self._local)
            iters, fell_back = sol.iterations, True
        else:
            raise SolveError(f"Lemke's method failed on the step LCP ({sol.status.value}, "
                             f"residual {sol.residual:.2e}) and the fallback is off",
                             status=sol.status, last_iterate=sol.z, problem=(M.copy(), b.copy()))
        v_next = vf + A @ z[:self.layout.nc]
        return StepOutcome(self._advance(q, v_next), v_next, z, iters, fell_back)

    def _separated(self, b):
        """z = [0, 0, γ] when no normal row closes (b_N ≥ 0), as the native step does."""
        L = self.layout
        if np.any(b[:L.m] < 0):
            return None
        z = np.zeros(L.n)
        if L.nf:
            z[L.m + L.nd:] = np.maximum((-b[L.m:L.m + L.nd]).reshape(L.nf, L.d).max(axis=1),
                                        0.0)
        return z

    def _advance(self, q, v_next):
        if self._quaternion:
            return self.system.integrate(q, v_next, self.options.h)
        return q + self.options.h * v_next

    def _control(self, controller, t, q, v):
        u = np.asarray(controller(t, q, v), dtype=float)
        if u.shape != self._u_shape:
            u = check_vector("controller output u", u, self.system.nu)
        if self._clip:
            u = np.minimum(np.maximum(u, -self._effort), self._effort)
        return u

    def simulate(self, q0, v0, duration: float, *, controller: Controller | None = None,
                 disturbances=(), t0: float = 0.0) -> SimulationResult:
        """Simulate for ``duration`` seconds; returns every knot and step.

        ``controller(t, q, v) -> u`` is called once per step (zero input without one).
        ``disturbances`` is a sequence of :class:`Disturbance`, each applied in the step
        whose interval [t_k, t_k + h) contains its time.
        """
        s, h, L = self.system, self.options.h, self.layout
        s.check_state(q0, v0)
        N = int(round(duration / h))
        if N < 1:
            raise DimensionError(f"duration {duration} is shorter than one step h = {h}")
        t = t0 + h * np.arange(N + 1)
        Q, V = np.zeros((N + 1, s.nq)), np.zeros((N + 1, s.nv))
        U, Z = np.zeros((N, s.nu)), np.zeros((N, L.n))
        iters, fb = np.zeros(N, dtype=np.int32), np.zeros(N, dtype=bool)
        Q[0], V[0] = check_vector("q0", q0, s.nq), check_vector("v0", v0, s.nv)
        pushes = _schedule(disturbances, t0, h, N, s.nv)
        u0 = np.zeros(s.nu)
        run = self._bind_native(Q, V, Z, iters, u0)
        x_u = self.step_function.input_slice("u")
        k = 0
        while k < N:
            q, v = Q[k], V[k]
            u = u0 if controller is None else self._control(controller, t[k], q, v)
            if run is not None and k not in pushes:
                # uncontrolled: up to the next push in one call; controlled: one step
                if controller is None:
                    stop = min([N] + [j for j in pushes if j > k])
                else:
                    stop = k + 1
                    U[k] = u
                    self.step_function.x[x_u] = u
                taken = run(k, stop)[1]
                if taken > k:
                    k = taken
                    continue
            try:
                out = self._step(q, v, u, pushes.get(k))
            except SolveError as err:
                partial = self._result(t[:k + 1], Q[:k + 1], V[:k + 1], U[:k], Z[:k],
                                       iters[:k], fb[:k], SimStatus.FAILED, str(err), pushes)
                raise SolveError(f"time step {k} (t = {t[k]:.6g} s) failed: {err}",
                                 status=err.status, last_iterate=partial,
                                 problem=err.problem) from err
            U[k], Z[k], iters[k], fb[k] = u, out.z, out.iterations, out.fallback
            Q[k + 1], V[k + 1] = out.q, out.v
            if run is not None:      # the Python step repacked x: restore u = u0, p = 0
                self.step_function.pack(Q[k + 1], Q[k + 1], V[k + 1], u0,
                                        self.options.h, 1.0 / self.options.h, None)
            if not np.isfinite(out.v.sum()):
                partial = self._result(t[:k + 2], Q[:k + 2], V[:k + 2], U[:k + 1],
                                       Z[:k + 1], iters[:k + 1], fb[:k + 1],
                                       SimStatus.FAILED, "non-finite velocity", pushes)
                raise SolveError(f"time step {k}: the velocity became non-finite (is the "
                                 "mass matrix singular or h too large for the springs?)",
                                 status="nonfinite", last_iterate=partial)
            k += 1
        return self._result(t, Q, V, U, Z, iters, fb, SimStatus.COMPLETED, "", pushes)

    def _bind_native(self, Q, V, Z, iters, u0):
        """``run(k0, k1)`` taking steps natively (see NativeStep.bind), or None when the
        step must go through Python (no compiler, quaternion base, predicted q̄)."""
        if (self._native is None or self._quaternion
                or self.options.linearization != "current"):
            return None
        x = self.step_function.pack(Q[0], Q[0], V[0], u0, self.options.h,
                                    1.0 / self.options.h, None)
        return self._native.bind(x, self.system.nq, self.system.nu, Q, V, Z, iters,
                                 self._max_iter, 1e-12, self.options.lcp_accept)

    def _result(self, t, Q, V, U, Z, iters, fb, status, message, pushes
                ) -> SimulationResult:
        L, s = self.layout, self.system
        lam_n = Z[:, :L.m] if len(Z) else np.zeros((0, L.m))
        lam_t = np.zeros((len(Z), L.n_tangent))
        if len(Z) and L.nf:
            lam_d = Z[:, L.m:L.m + L.nd].reshape(len(Z), L.nf, L.d)
            for c, rows in enumerate(L.tangent_rows):
                lam_t[:, list(rows)] = lam_d[:, c] @ L.D.T
        active = lam_n > self.options.active_tolerance
        opts = {**asdict(self.options), "backend": self.backend,
                "disturbance_steps": [[k, p.tolist()] for k, p in sorted(pushes.items())]}
        return SimulationResult(t=t.copy(), q=Q.copy(), v=V.copy(), u=U.copy(),
                                lambda_n=lam_n.copy(), lambda_t=lam_t, active=active,
                                lcp_iterations=iters.copy(), fallback=fb.copy(),
                                status=status, message=message, system=s.name,
                                contact_names=tuple(c.name for c in s.contacts),
                                method="time-stepping", options=opts)


def _schedule(disturbances, t0, h, N, nv) -> dict[int, np.ndarray]:
    pushes: dict[int, np.ndarray] = {}
    for dist in disturbances:
        k = int(np.floor((dist.time - t0) / h + 1e-9))
        p = check_vector("disturbance impulse", dist.impulse, nv)
        if 0 <= k < N:
            pushes[k] = pushes.get(k, 0.0) + p
        else:
            warnings.warn(f"disturbance at t = {dist.time:g} s lies outside the simulated "
                          f"interval [{t0:g}, {t0 + N * h:g}) s and is not applied",
                          stacklevel=3)
    return pushes


def simulate(system: ContactSystem, q0, v0, duration: float, *, h: float = 1e-3,
             controller: Controller | None = None, disturbances=(), **options
             ) -> SimulationResult:
    """Time-stepping simulation (3.7)–(3.13): ``TimeStepper(system, h=h).simulate(...)``."""
    stepper = TimeStepper(system, TimeSteppingOptions(h=h, **options))
    return stepper.simulate(q0, v0, duration, controller=controller,
                            disturbances=disturbances)
