"""Independent checks of a DIRCON result (no CasADi graph of the transcription, no solver).

- Residuals recomputed from the model's numeric functions: the manipulator equations at
  knots (3.1), the projected collocation defect (5.3) (or the plain defect (3.16) when a
  mode holds nothing), φ = ψ = α = 0 at knots (5.4), friction cones (5.1.1), guards,
  jumps (5.10)–(5.11), touchdown (the next mode's new contacts closed at a mode's end).
- Drift off the manifold: max |φ| at the knots, and separately along the cubic splines
  (DIRCON holds the knots exactly; between them the spline is O(h⁴) off, (5.5)).
- True integration error: DOP853 (rtol 1e-11) under the constrained dynamics
  ``[H −Jᵀ; J 0] [v̇; λ] = [Bu − C; −J̇v]`` with the first-order-hold input (least
  squares, so rank-deficient J is fine): one step from every knot to the next (the local
  error of Theorem 5.2, meaningful for unstable gaits too) and each mode from its first
  knot (the open-loop error, which an unstable system amplifies).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .collocation import collocation_point, hermite
from .manifold import ActiveSet


@dataclass(frozen=True)
class DirconCheck:
    residuals: dict
    dynamics_residual: float
    manifold_violation: float        # max |φ − c| at the knots (drift)
    spline_violation: float          # max |φ − c| along the cubic splines between knots
    integration_error: float | None  # max over intervals of the one-step error (local)
    open_loop_error: float | None    # max over knots, each mode integrated from its start
    integrated_drift: float | None   # max |φ| along the integrated trajectory
    final_error: float | None        # open-loop ‖x_integrated − x‖∞ at the last knot
    tol: float
    worst_interval: tuple | None = None  # (mode name, interval in the mode, one-step error)

    @property
    def passed(self) -> bool:
        """True when every recomputed residual is within tolerance."""
        return max(self.residuals.values(), default=0.0) <= self.tol

    def metrics(self) -> dict:
        """The numbers a study reports from the check, by their metric names."""
        return {"dynamics_residual": self.dynamics_residual,
                "max_manifold_violation": self.manifold_violation,
                "spline_manifold_violation": self.spline_violation,
                "integration_error": self.integration_error,
                "open_loop_integration_error": self.open_loop_error,
                "integrated_manifold_drift": self.integrated_drift,
                "worst_interval": list(self.worst_interval) if self.worst_interval else None,
                "residuals": self.residuals}


def _amax(x) -> float:
    x = np.asarray(x, float)
    return float(np.max(np.abs(x))) if x.size else 0.0


def _rhs(system, a: ActiveSet, q, v, u, lam):
    H, C = system.mass_matrix(q), system.bias(q, v)
    f = system.B @ u - C
    if a.size:
        f = f + a.jacobian_num(q).T @ lam
    return H, f


def _scatter(offset, rows, size):
    out = np.zeros(size)
    out[rows] = offset
    return out


def constrained_acceleration(system, a: ActiveSet, q, v, u):
    """v̇ and λ of the index-1 constrained dynamics (5.1)–(5.2), least squares."""
    H, C = system.mass_matrix(q), system.bias(q, v)
    rhs = system.B @ u - C
    if not a.size:
        return np.linalg.solve(H, rhs), np.zeros(0)
    J = a.jacobian_num(q)
    m = J.shape[0]
    K = np.block([[H, -J.T], [J, np.zeros((m, m))]])
    sol = np.linalg.lstsq(K, np.r_[rhs, -a.jdot_v_num(q, v)], rcond=None)[0]
    return sol[:system.nv], sol[system.nv:]


def check_result(result, system, *, tol: float = 1e-6, integrate: bool = True) -> DirconCheck:
    """Recompute a DIRCON result's residuals from its values and integrate each mode's
    constrained dynamics with DOP853 to measure the true integration error and drift."""
    from .dircon import DirconProblem

    problem = DirconProblem(system, result.modes, projection=result.projection,
                            friction=result.friction, guards=result.guards,
                            friction_directions=result.friction_directions)
    res: dict[str, float] = {}

    def put(key, value):
        res[key] = max(res.get(key, 0.0), float(value))

    drift = spline = 0.0
    for j, piece in enumerate(result.pieces):
        a, rel = problem.sets[j], problem.relative[j]
        c = _scatter(piece.offset, rel, a.size)
        inactive = a.inactive_unilateral()
        for i, k in enumerate(piece.knots):
            q, v, u = result.q[k], result.v[k], result.u[k]
            H, f = _rhs(system, a, q, v, u, piece.lam[i])
            put("dynamics", _amax(H @ result.vdot[k] - f))
            if a.size:
                if result.projection != "acceleration":
                    put("manifold:position", _amax(a.position_num(q) - c))
                    put("manifold:velocity", _amax(a.jacobian_num(q) @ v))
                put("manifold:acceleration", _amax(a.jacobian_num(q) @ result.vdot[k]
                                                   + a.jdot_v_num(q, v)))
                drift = max(drift, _amax(a.position_num(q) - c))
            if inactive and problem.guards:
                put("guard", max(0.0, -float(np.min(system.phi(q)[inactive]))))
            put("friction", _cone_violation(problem, a, piece.lam[i]))
            if i + 1 < len(piece.knots):
                spline = max(spline, _interval(result, system, problem, j, piece, i, k, c,
                                               put))
    for j, imp in enumerate(result.impulses):
        k = result.pieces[j].knots[-1]
        nxt = problem.sets[j + 1]
        put("jump:q", _amax(result.q[k + 1] - result.q[k]))
        J = nxt.jacobian_num(result.q[k])
        put("jump:v", _amax(system.mass_matrix(result.q[k]) @ (result.v[k + 1] - result.v[k])
                            - (J.T @ imp if nxt.size else 0.0)))
        put("friction", _cone_violation(problem, nxt, imp))
        new = [c.index for c in system.contacts
               if c.name in nxt.active and c.name not in problem.sets[j].active]
        if new:  # touchdown: the contacts the next mode makes are closed at this knot
            put("guard:touchdown", _amax(system.phi(result.q[k])[new]))
    local = err = idrift = final = worst = None
    if integrate:
        local, err, idrift, final, worst = _integrate(result, system, problem)
    return DirconCheck(res, res.get("dynamics", 0.0), drift, max(spline, drift), local, err,
                       idrift, final, tol, worst)


def _interval(result, system, problem, j, piece, i, k, c, put) -> float:
    """Collocation defect of interval k → k+1 and the spline's drift off the manifold."""
    a, h = problem.sets[j], piece.h
    q0, q1, v0, v1 = result.q[k], result.q[k + 1], result.v[k], result.v[k + 1]
    a0, a1 = result.vdot[k], result.vdot[k + 1]
    qd0, qd1 = system.qdot(q0, v0), system.qdot(q1, v1)
    qc, qdc = collocation_point(q0, q1, qd0, qd1, h)
    vc, vdc = collocation_point(v0, v1, a0, a1, h)
    uc = 0.5 * (result.u[k] + result.u[k + 1])
    H, f = _rhs(system, a, qc, vc, uc, piece.lam_c[i])
    vq = vc + (a.jacobian_num(qc).T @ piece.gamma_c[i] if a.size else 0.0)
    put("collocation:q", _amax(qdc - system.qdot(qc, vq)))
    put("collocation:v", _amax(H @ vdc - f))
    if not a.size:
        return 0.0
    s = np.linspace(0.0, 1.0, 7)[1:-1]
    qs = hermite(s, q0, q1, qd0, qd1, h)[0]
    return max(_amax(a.position_num(x) - c) for x in qs)


def _cone_violation(problem, a: ActiveSet, lam) -> float:
    """λ_N ≥ 0 and the friction model of the problem: ‖λ_T‖ ≤ μ λ_N (the cone, and the
    planar polyhedral cone, which is exact) or the inscribed pyramid's rows in 3D."""
    worst = 0.0
    for _, i, t, mu in a.unilateral_contacts():
        worst = max(worst, -lam[i])
        if not t or problem.friction == "none":
            continue
        if problem.friction == "cone" or len(t) == 1:
            worst = max(worst, float(np.linalg.norm(lam[t]) - mu * lam[i]))
        else:
            d = problem.friction_directions
            th = 2 * np.pi * np.arange(d) / d
            rows = np.cos(th) * lam[t[0]] + np.sin(th) * lam[t[1]] \
                - mu * np.cos(np.pi / d) * lam[i]
            worst = max(worst, float(np.max(rows)))
    return max(worst, 0.0)


def _integrate(result, system, problem) -> tuple[float, float, float, float, tuple]:
    """The max one-step error; each mode re-integrated from its first knot: the max state
    error at knots, max |φ| along the integrated motion, the error at the final knot; and
    where the worst one-step error sits (mode name, interval, error)."""
    local, err, drift, final, worst = 0.0, 0.0, 0.0, 0.0, None
    nq = system.nq
    for j, piece in enumerate(result.pieces):
        a, rel = problem.sets[j], problem.relative[j]
        c = _scatter(piece.offset, rel, a.size)
        ks = list(piece.knots)
        t_k = result.t[ks]

        def u_of(t):
            s = np.clip((t - t_k[0]) / piece.h, 0, len(ks) - 1 - 1e-12)
            i = int(np.floor(s))
            w = s - i
            return (1 - w) * result.u[ks[i]] + w * result.u[ks[min(i + 1, len(ks) - 1)]]

        def f(t, x):
            q, v = x[:nq], x[nq:]
            vd, _ = constrained_acceleration(system, a, q, v, u_of(t))
            return np.r_[system.qdot(q, v), vd]

        X = np.c_[result.q[ks], result.v[ks]]
        for i in range(len(ks) - 1):
            one = solve_ivp(f, (t_k[i], t_k[i + 1]), X[i], method="DOP853", rtol=1e-11,
                            atol=1e-11)
            e = _amax(one.y[:, -1] - X[i + 1]) if one.success else np.inf
            if worst is None or e > worst[2]:
                worst = (piece.name, i, e)
            local = max(local, e)
        sol = solve_ivp(f, (t_k[0], t_k[-1]), X[0], method="DOP853", t_eval=t_k,
                        rtol=1e-11, atol=1e-11)
        if not sol.success or sol.y.shape[1] != len(ks):
            return local, float("inf"), float("inf"), float("inf"), worst
        err = max(err, _amax(sol.y.T - X))
        final = _amax(sol.y[:, -1] - X[-1])
        if a.size:
            drift = max(drift, max(_amax(a.position_num(x[:nq]) - c) for x in sol.y.T))
    return local, err, drift, final, worst
