"""Event-driven (hybrid) simulation of a ContactSystem with a given impact law.

Friction is planar (one tangent row per contact); 3D frictional contacts are refused.

Between events the system flows in a fixed contact mode: each closed contact either
sticks (J_N v̇ + J̇_N v = 0 and J_T v̇ + J̇_T v = 0) or slides (J_N v̇ + J̇_N v = 0 with
λ_T = −μ σ λ_N, σ = sgn J_T v), as in 3.1; loop closures always hold. The mode's
accelerations and forces come from one KKT solve, and the flow is integrated by an
adaptive Runge–Kutta method (scipy's DOP853) with event detection on

- φ_i = 0 for open contacts (an impact: the impact law gives v₊, 3.2),
- λ_N,i = 0 for closed contacts (lift-off),
- μ λ_N,i ∓ λ_T,i = 0 for sticking contacts (slip onset),
- J_T,i v = 0 for sliding contacts (they stick or reverse).

At every event the next mode is found by the acceleration-level complementarity
problem of 3.1 (sticking contacts with the exact planar cone, sliding ones with their
friction folded into the normal column), solved by Lemke's method; the velocity is
projected onto the closed contacts' constraints to remove integration drift.
Zeno sequences stop at ``max_events`` with status EVENT_LIMIT.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import DimensionError, ModelError, SolveError, check_vector
from ..model import ContactSystem
from .impact import ImpactOutcome, RouthLaw, _inverse_inertia
from .lcp import Lemke
from .result import SimStatus, SimulationResult

ImpactLaw = Callable[[ContactSystem, np.ndarray, np.ndarray, list], ImpactOutcome]


@dataclass(frozen=True)
class HybridOptions:
    """rtol, atol: integrator tolerances; gap_tol, vel_tol: what counts as closed;
    max_events: Zeno guard; output_dt: spacing of the recorded knots (s)."""

    rtol: float = 1e-10
    atol: float = 1e-12
    gap_tol: float = 1e-8
    vel_tol: float = 1e-7
    max_events: int = 10_000
    output_dt: float = 1e-2


@dataclass(frozen=True)
class Mode:
    """Closed contacts and, per contact, 0 (sticking; frictionless contacts and joint
    limits only hold their normal row) or σ = ±1 (sliding direction)."""

    closed: tuple[int, ...] = ()
    slide: tuple[int, ...] = ()


class HybridSimulator:
    """Event-driven simulation; ``law`` is an impact law (default: Routh's method)."""

    def __init__(self, system: ContactSystem, law: ImpactLaw | None = None,
                 options: HybridOptions | None = None, **changes):
        spatial = [c.name for c in system.contacts if len(c.tangent_rows) > 1 and c.mu > 0]
        if spatial:
            raise ModelError("hybrid simulation supports planar friction (sliding in 3D "
                             "needs a nonlinear friction law); contacts "
                             f"{', '.join(spatial)} have 3D friction: use time stepping")
        self.system = system
        self.law = law or RouthLaw()
        base = options or HybridOptions()
        self.options = HybridOptions(**{**asdict(base), **changes})
        self._lemke = Lemke()
        self._trow = [c.tangent_rows[0] if c.tangent_rows else -1 for c in system.contacts]
        self._mu = system.mu

    # ---------------------------------------------------------------- flow
    def _terms(self, q, v):
        s = self.system
        H, C, phi, Jn, Jt = s.contact_terms(q, v)
        dn, dt = s.Jdot_v(q, v)
        return H, C, phi, Jn, Jt, dn, dt

    def _tangent(self, Jt, dt, i):
        r = self._trow[i]
        return (Jt[r], dt[r]) if r >= 0 else (np.zeros(Jt.shape[1]), 0.0)

    def _sticks(self, i, sg) -> bool:
        return sg == 0 and self._mu[i] > 0 and self._trow[i] >= 0

    def accelerations(self, q, v, u, mode: Mode):
        """v̇ and the closed contacts' (λ_N, λ_T) in ``mode`` (one KKT solve)."""
        s = self.system
        H, C, _, Jn, Jt, dn, dt = self._terms(q, v)
        rows_A, rows_G, rhs = [], [], []
        for i, sg in zip(mode.closed, mode.slide):
            t, tdot = self._tangent(Jt, dt, i)
            if self._sticks(i, sg):
                rows_A += [Jn[i], t]
                rows_G += [Jn[i], t]
                rhs += [-dn[i], -tdot]
            else:
                rows_A.append(Jn[i])
                rows_G.append(Jn[i] - self._mu[i] * sg * t)
                rhs.append(-dn[i])
        if s.n_bilateral:
            Jb = s.bilateral_J(q)
            rows_A += list(Jb)
            rows_G += list(Jb)
            rhs += list(-s.bilateral_Jdot_v(q, v))
        f = s.B @ u - C
        if not rows_A:
            return np.linalg.solve(H, f), np.zeros(0)
        A, G = np.array(rows_A), np.array(rows_G)
        k = A.shape[0]
        K = np.block([[H, -G.T], [A, np.zeros((k, k))]])
        sol = np.linalg.lstsq(K, np.concatenate([f, rhs]), rcond=None)[0]
        return sol[:s.nv], sol[s.nv:]

    def _forces(self, mode, lam):
        """(λ_N, λ_T) per closed contact from the KKT multipliers."""
        out, j = [], 0
        for i, sg in zip(mode.closed, mode.slide):
            if self._sticks(i, sg):
                out.append((lam[j], lam[j + 1]))
                j += 2
            else:
                out.append((lam[j], -self._mu[i] * sg * lam[j]))
                j += 1
        return out

    # ---------------------------------------------------------------- modes
    def find_mode(self, q, v, u) -> Mode:
        """The contact mode at (q, v): the acceleration-level LCP of 3.1 over the
        contacts that are closed (φ ≈ 0 and J_N v ≈ 0)."""
        s, o = self.system, self.options
        H, C, phi, Jn, Jt, dn, dt = self._terms(q, v)
        cand = [i for i in range(s.n_contacts)
                if phi[i] <= o.gap_tol and abs(Jn[i] @ v) <= o.vel_tol]
        if not cand:
            return Mode()
        Pi = _inverse_inertia(s, q)        # H⁻¹, constrained by the loop closures
        a_free = Pi @ (s.B @ u - C)
        if s.n_bilateral:                  # ... and their J̇_eq v term
            Jb = s.bilateral_J(q)
            HJ = np.linalg.solve(H, Jb.T)
            a_free -= HJ @ np.linalg.pinv(Jb @ HJ) @ s.bilateral_Jdot_v(q, v)
        cols, rows, offs = [], [], []
        for i in cand:
            t, tdot = self._tangent(Jt, dt, i)
            vt = t @ v
            if self._mu[i] > 0 and abs(vt) > o.vel_tol:
                cols.append(Jn[i] - self._mu[i] * np.sign(vt) * t)
            else:
                cols.append(Jn[i])
            rows.append(Jn[i])
            offs.append(dn[i])
        k = len(cand)
        stick = [j for j, i in enumerate(cand) if self._mu[i] > 0 and self._trow[i] >= 0
                 and abs(self._tangent(Jt, dt, i)[0] @ v) <= o.vel_tol]
        for j in stick:
            t, tdot = self._tangent(Jt, dt, cand[j])
            for sgn in (1.0, -1.0):
                cols.append(sgn * t)
                rows.append(sgn * t)
                offs.append(sgn * tdot)
        nd, nf = 2 * len(stick), len(stick)
        Gc, Ar = np.array(cols).T, np.array(rows)
        n = k + nd + nf
        M = np.zeros((n, n))
        M[:k + nd, :k + nd] = Ar @ Pi @ Gc
        for f, j in enumerate(stick):
            M[k + 2 * f:k + 2 * f + 2, k + nd + f] = 1.0
            M[k + nd + f, k + 2 * f:k + 2 * f + 2] = -1.0
            M[k + nd + f, j] = self._mu[cand[j]]
        b = np.concatenate([Ar @ a_free + np.array(offs), np.zeros(nf)])
        sol = self._lemke.solve(M, b, check=False)
        if not sol.success:
            raise SolveError("hybrid simulation: no consistent contact forces exist in "
                             "this state (Painlevé's paradox?); the acceleration LCP "
                             f"ended {sol.status.value}", status=sol.status, last_iterate=sol.z,
                             problem=(M, b))
        z = sol.z
        closed, slide = [], []
        for j, i in enumerate(cand):
            if z[j] <= 1e-12:
                continue                            # separates (or grazes): open
            closed.append(i)
            if j in stick:
                f = stick.index(j)
                slipping = z[k + nd + f] > 1e-12    # γ > 0: tangential acceleration ≠ 0
                slide.append(0 if not slipping else int(np.sign(z[k + 2 * f + 1]
                                                                - z[k + 2 * f]) or 1))
            else:
                t = self._tangent(Jt, dt, i)[0]
                slide.append(int(np.sign(t @ v)) if self._mu[i] > 0 else 0)
        return Mode(tuple(closed), tuple(slide))

    # ---------------------------------------------------------------- driver
    def simulate(self, q0, v0, duration: float, *, controller=None,
                 t0: float = 0.0) -> SimulationResult:
        """Event-driven simulation from (q0, v0) for ``duration`` seconds, impacts resolved by
        the impact law."""
        s, o = self.system, self.options
        s.check_state(q0, v0)
        q, v = check_vector("q0", q0, s.nq).copy(), check_vector("v0", v0, s.nv).copy()
        if duration <= 0:
            raise DimensionError(f"duration must be positive, got {duration}")
        phi0 = s.phi(q)
        if phi0.size and phi0.min() < -o.gap_tol:
            i = int(np.argmin(phi0))
            raise ModelError(f"the initial state penetrates {s.contacts[i].name!r} by "
                             f"{-phi0[i]:.3g} (φ ≥ −{o.gap_tol:g} is needed for event-driven "
                             "simulation); lift the system or start from a feasible state")
        ctrl = controller or (lambda t, q, v: np.zeros(s.nu))
        t, t_end = t0, t0 + duration
        T, Q, V, U, LN, LT, ACT = [t], [q.copy()], [v.copy()], [], [], [], []
        events: list[dict] = []
        mode = self.find_mode(q, v, ctrl(t, q, v))
        status, message = SimStatus.COMPLETED, ""
        while t < t_end - 1e-12:
            if len(events) >= o.max_events:
                status, message = SimStatus.EVENT_LIMIT, f"stopped after {o.max_events} events"
                break
            q, v = self._project(q, v, mode)
            seg, tags = self._flow(t, t_end, q, v, mode, ctrl)
            for tk, yk in zip(seg.t[1:], seg.y.T[1:]):
                T.append(tk)
                Q.append(yk[:s.nq])
                V.append(yk[s.nq:])
                U.append(ctrl(tk, yk[:s.nq], yk[s.nq:]))
                LN.append(np.zeros(s.n_contacts))
                LT.append(np.zeros(s.n_tangent))
                ACT.append(np.isin(np.arange(s.n_contacts), mode.closed))
            t, y = seg.t[-1], seg.y[:, -1]
            q, v = y[:s.nq].copy(), y[s.nq:].copy()
            if seg.status != 1:                        # reached t_end
                break
            kind, i = tags[next(j for j, te in enumerate(seg.t_events) if len(te))]
            event = {"t": float(t), "kind": kind, "contact": s.contacts[i].name}
            if kind == "impact":
                # every contact at φ = 0 that approaches impacts with it (𝒥 of 3.2.2)
                phi, vn = s.phi(q), s.J_n(q) @ v
                touching = {j for j in range(s.n_contacts)
                            if phi[j] <= o.gap_tol and vn[j] < o.vel_tol}
                closing = sorted(set(mode.closed) | {i} | touching)
                out = self.law(s, q, v, closing)
                v = out.v_plus
                LN[-1], LT[-1] = out.impulse_n, out.impulse_t
                V[-1] = v.copy()
                event.update(impulse_n=out.impulse_n.tolist(), resolution=out.resolution)
            mode = self.find_mode(q, v, ctrl(t, q, v))
            event["closed"] = [s.contacts[c].name for c in mode.closed]
            events.append(event)
        return SimulationResult(
            t=np.array(T), q=np.array(Q), v=np.array(V), u=_rows(U, s.nu),
            lambda_n=_rows(LN, s.n_contacts), lambda_t=_rows(LT, s.n_tangent),
            active=_rows(ACT, s.n_contacts).astype(bool),
            lcp_iterations=np.zeros(len(T) - 1, np.int32),
            fallback=np.zeros(len(T) - 1, bool), status=status, message=message,
            system=s.name, contact_names=tuple(c.name for c in s.contacts),
            method="hybrid", options={**asdict(o), "law": type(self.law).__name__},
            events=tuple(events))

    def _project(self, q, v, mode):
        """Remove drift: v projected onto J_c v = 0 of the closed contacts (metric H)."""
        rows = []
        _, _, _, Jn, Jt, _, _ = self._terms(q, v)
        for i, sg in zip(mode.closed, mode.slide):
            rows.append(Jn[i])
            if self._sticks(i, sg):
                rows.append(Jt[self._trow[i]])
        if not rows:
            return q, v
        A = np.array(rows)
        Pi = _inverse_inertia(self.system, q)
        return q, v - Pi @ A.T @ np.linalg.lstsq(A @ Pi @ A.T, A @ v, rcond=None)[0]

    def _event_functions(self, mode, ctrl):
        s, nq = self.system, self.system.nq
        funcs, tags = [], []
        closed = set(mode.closed)
        for i in range(s.n_contacts):
            if i in closed:
                continue
            funcs.append(lambda t, y, i=i: s.phi(y[:nq])[i])
            tags.append(("impact", i))
        for j, (i, sg) in enumerate(zip(mode.closed, mode.slide)):
            def force(t, y, j=j, comp=0, sign=1.0):
                _, lam = self.accelerations(y[:nq], y[nq:], ctrl(t, y[:nq], y[nq:]), mode)
                fn, ft = self._forces(mode, lam)[j]
                return fn if comp == 0 else self._mu[mode.closed[j]] * fn - sign * ft
            funcs.append(force)
            tags.append(("liftoff", i))
            if self._sticks(i, sg):
                for sign in (1.0, -1.0):
                    funcs.append(lambda t, y, j=j, sign=sign: force(t, y, j, 1, sign))
                    tags.append(("slip", i))
            elif sg != 0 and self._mu[i] > 0:
                r = self._trow[i]
                funcs.append(lambda t, y, r=r: s.J_t(y[:nq])[r] @ y[nq:])
                tags.append(("stick", i))
        for f in funcs:
            f.terminal, f.direction = True, -1.0
        for f, (kind, _) in zip(funcs, tags):
            if kind == "stick":
                f.direction = 0.0
        return funcs, tags

    def _flow(self, t, t_end, q, v, mode, ctrl):
        s, o = self.system, self.options
        nq = s.nq

        def rhs(tt, y):
            qq, vv = y[:nq], y[nq:]
            a, _ = self.accelerations(qq, vv, ctrl(tt, qq, vv), mode)
            return np.concatenate([s.qdot(qq, vv), a])

        funcs, tags = self._event_functions(mode, ctrl)
        grid = np.arange(t, t_end, o.output_dt)[1:]
        # ignore events at the very start (the contact that just changed)
        guarded = [_after(f, t + 1e-9) for f in funcs]
        seg = solve_ivp(rhs, (t, t_end), np.concatenate([q, v]), method="DOP853",
                        rtol=o.rtol, atol=o.atol, events=guarded or None, dense_output=True)
        if not seg.success:
            raise SolveError(f"hybrid simulation: the integrator failed at t = {seg.t[-1]:.6g}"
                             f": {seg.message}", status=seg.status)
        t_stop = seg.t[-1]
        ts = np.concatenate([grid[grid < t_stop], [t_stop]])
        seg.y = np.column_stack([np.concatenate([q, v])] + [seg.sol(tk) for tk in ts])
        seg.t = np.concatenate([[t], ts])
        return seg, tags


def _rows(items, width) -> np.ndarray:
    return np.array(items, float).reshape(len(items), width)


def _after(f, t_min):
    """An event function inactive before t_min (positive there), same flags as f."""
    def g(t, y):
        return f(t, y) if t >= t_min else 1.0
    g.terminal, g.direction = f.terminal, f.direction
    return g


def simulate_hybrid(system: ContactSystem, q0, v0, duration: float, *,
                    law: ImpactLaw | None = None, controller=None, **options
                    ) -> SimulationResult:
    """Event-driven simulation: ``HybridSimulator(system, law, **options).simulate(...)``."""
    return HybridSimulator(system, law, **options).simulate(q0, v0, duration,
                                                            controller=controller)
