"""Re-simulation of a trajectory's inputs, step by step, without the NLP solver.

From the trajectory's first state, each step applies the optimized input u_k over the
optimized h_k and solves the fully implicit contact step — the same backward-Euler law
(4.2)–(4.6) the transcription imposes — as a fixed point of time-stepping LCPs
(3.7)–(3.13) solved by Lemke's method (``contactopt.sim.lcp``). The unknowns are the
normal and friction-direction impulses and the sliding speed γ; in 3D the polyhedral cone
(4.18)–(4.19) replaces (3.11)–(3.13). The state is compared with the trajectory at every
knot: the difference is the trajectory's own residuals amplified by the open-loop
dynamics, so a large value means the plan is not what the model does with its inputs.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import SolveError


class ImplicitStepper:
    """The backward-Euler contact step (4.2)–(4.6) solved by Josephy–Newton: each pass
    linearizes the step equations at the current estimate and solves the resulting
    time-stepping LCP (3.7)–(3.13) by pivoting; at convergence every term is evaluated at
    the end of the step, exactly as in the transcription, but no NLP solver is involved."""

    def __init__(self, system, layout):
        self.system, self.layout = system, layout
        s, L = system, layout
        q1, v1 = ca.SX.sym("q1", s.nq), ca.SX.sym("v1", s.nv)
        q0, v0 = ca.SX.sym("q0", s.nq), ca.SX.sym("v0", s.nv)
        u, h = ca.SX.sym("u", s.nu), ca.SX.sym("h")
        lam_n, lam_d = ca.SX.sym("ln", s.n_contacts), ca.SX.sym("ld", L.n_directions)
        H, C, phi, J_n, J_t = s.sym.contact_terms(q1, v1)
        rows = [ca.mtimes(ca.DM(f.D), J_t[list(f.tangent_rows), :]) for f in L.friction]
        J_d = ca.vertcat(*rows) if rows else ca.SX(0, s.nv)
        force = ca.mtimes(ca.DM(s.B), u) + ca.mtimes(J_n.T, lam_n) + ca.mtimes(J_d.T, lam_d)
        F = ca.vertcat(q1 - q0 - h * s.sym.qdot(q1, v1),
                       ca.mtimes(H, v1 - v0) + h * (C - force))
        x, z = ca.vertcat(q1, v1), ca.vertcat(lam_n, lam_d)
        c = ca.vertcat(phi, ca.mtimes(J_d, v1))
        self.f = ca.Function("step", [x, z, q0, v0, u, h],
                             [F, ca.jacobian(F, x), ca.jacobian(F, z), c, ca.jacobian(c, x)])

    def _contact_lcp(self, K, k0, z, E, mu, h):
        """Normal and friction impulses of one linearized pass: LCP (3.10)–(3.13) over
        λ_N (all contacts) and λ_D, γ of the contacts that may touch."""
        m, nd = mu.shape[1], E.shape[0]
        keep = _touching_friction(k0, z, mu, m)
        rows = [r for j in keep for r in range(nd) if E[r, j]]
        idx = np.r_[np.arange(m), m + np.array(rows, dtype=int)]
        scale = np.r_[np.full(m, 1 / h ** 2), np.full(len(rows), 1 / h)]
        Ks = scale[:, None] * K[np.ix_(idx, idx)]
        ks = scale * k0[idx]
        Es = E[np.ix_(rows, keep)]
        nr, nk = len(rows), len(keep)
        n = m + nr + nk
        M = np.zeros((n, n))
        M[:m + nr, :m + nr] = Ks
        M[m:m + nr, m + nr:] = Es / h
        M[m + nr:, :m] = mu[keep]
        M[m + nr:, m:m + nr] = -Es.T
        sol = _solve_lcp(M, np.r_[ks, np.zeros(nk)])
        out = np.zeros(m + nd)
        out[idx] = sol[:m + nr]
        return out

    def step(self, q, v, u, h, **kw):
        """(q⁺, v⁺, normal forces) from (q, v) under u over h. Newton starts from the
        explicit prediction (q + h v, v), or from (q, v) if that linearization has no
        LCP solution (a far-off linearization of a curved contact can have none)."""
        try:
            return self._newton(q, v, u, h, np.r_[self.system.integrate(q, v, h), v], **kw)
        except SolveError:
            return self._newton(q, v, u, h, np.r_[q, v], **kw)

    def _newton(self, q, v, u, h, x, *, max_iter: int = 50, tol: float = 1e-12):
        s, L = self.system, self.layout
        m, nd, nf = s.n_contacts, L.n_directions, len(L.friction)
        z = np.zeros(m + nd)
        E = np.zeros((nd, nf))
        mu = np.zeros((nf, m))
        for j, f in enumerate(L.friction):
            E[f.rows[0]:f.rows[1], j] = 1.0
            mu[j, f.index] = f.mu
        for _ in range(max_iter):
            F, A, G, c, Cx = (np.asarray(a) for a in self.f(x, z, q, v, u, h))
            F, c = F.ravel(), c.ravel()
            x0 = x - np.linalg.solve(A, F - G @ z)      # x(z) = x0 + P z
            P = -np.linalg.solve(A, G)
            if m == 0:
                x_new, z_new = x0, z
            else:
                z_new = self._contact_lcp(Cx @ P, c + Cx @ (x0 - x), z, E, mu, h)
                x_new = x0 + P @ z_new
            change = float(np.max(np.abs(x_new - x), initial=0.0))
            x, z = x_new, z_new
            if change < tol * (1.0 + float(np.max(np.abs(x)))):
                return x[:s.nq], x[s.nq:], z[:m]
        raise SolveError(f"the implicit step did not converge in {max_iter} Newton passes "
                         f"(last change {change:.2e})", status="no_convergence",
                         last_iterate=(x, z))


def _touching_friction(k0, z, mu, m):
    """Friction rows only for contacts that may touch: a separated contact's sliding speed
    γ is arbitrary, a degenerate column that pivoting cannot handle on a linearized
    (non-copositive) M. Returns the kept friction-contact indices."""
    gap = k0[:m]
    touching = {i for i in range(m) if gap[i] <= 1e-9 or z[i] > 0}
    return [j for j in range(mu.shape[0]) if int(np.argmax(mu[j])) in touching
            and mu[j].max() > 0]


def _solve_lcp(M, q) -> np.ndarray:
    """Lemke (native, then NumPy); for a small LCP, enumeration of bases as a last resort."""
    from ..sim.lcp import enumerate_solutions, lemke

    error = None
    for backend in ("auto", "numpy"):
        try:
            return lemke(M, q, backend=backend, accept=1e-6).z
        except SolveError as err:
            error = err
    if q.size <= 12:
        found = enumerate_solutions(M, q)
        if found:
            return min(found, key=lambda z: float(np.sum(z)))
    raise error


def resimulate(system, layout, traj) -> tuple[float | None, str]:
    """Max state error ‖(q, v)_sim − (q, v)_traj‖∞ over the knots, and a note."""
    if system.n_bilateral:
        return None, ("re-simulation skipped: the LCP stepper here has no loop closures; "
                      "residuals were recomputed only")
    try:
        import contactopt.sim.lcp  # noqa: F401
    except ImportError:
        return None, "re-simulation skipped: contactopt.sim.lcp is unavailable"
    stepper = ImplicitStepper(system, layout)
    q, v = traj.q[0].copy(), traj.v[0].copy()
    err = 0.0
    for k in range(traj.N):
        try:
            q, v, _ = stepper.step(q, v, traj.u[k], float(traj.h[k]))
        except (SolveError, np.linalg.LinAlgError) as exc:
            return None, f"re-simulation failed at step {k + 1}: {exc}"
        err = max(err, float(np.max(np.abs(np.r_[q - traj.q[k + 1], v - traj.v[k + 1]]))))
    return err, (f"inputs re-simulated by implicit LCP steps (4.2)–(4.6) over "
                 f"{traj.N} steps")
