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

from dataclasses import dataclass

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
        out, gamma = np.zeros(m + nd), np.zeros(mu.shape[0])
        out[idx] = sol[:m + nr]
        gamma[keep] = sol[m + nr:]
        return out, gamma

    def step(self, q, v, u, h, hint=None, hint_forces=None, hint_gamma=None, *,
             near: float = 1e-6, **kw):
        """(q⁺, v⁺, normal forces, took_hint) from (q, v) under u over h.

        Newton starts from the explicit prediction (q + h v, v), else from (q, v). The
        implicit step can have several solutions (large h·v, curved contacts); if the one
        found is farther than ``near`` from ``hint`` (the plan's next state), Newton is
        run again from the hint (and its forces) and, if that converges too, its solution
        is taken and ``took_hint`` is true: the plan follows another, equally valid, branch.
        """
        found, error = None, None
        for x0 in (np.r_[self.system.integrate(q, v, h), v], np.r_[q, v]):
            try:
                found = self._newton(q, v, u, h, x0, **kw)
                break
            except (SolveError, np.linalg.LinAlgError) as err:
                error = err
        if hint is None:
            if found is None:
                raise error
            return (*found, False)
        hint = np.asarray(hint, float)
        if found is not None and np.max(np.abs(np.r_[found[0], found[1]] - hint)) <= near:
            return (*found, False)
        try:
            return (*self._newton(q, v, u, h, hint, hint_forces, hint_gamma, **kw), True)
        except (SolveError, np.linalg.LinAlgError):
            if found is None:
                raise error from None
            return (*found, False)

    @staticmethod
    def _residual(F, c, z, gamma, E, mu) -> float:
        """Max violation of the step (4.2)–(4.6) at (x, z, γ): dynamics and natural
        complementarity residuals."""
        m = mu.shape[1]
        lam_n, lam_d = z[:m], z[m:]
        parts = [np.abs(F), np.abs(np.minimum(c[:m], lam_n)),
                 np.abs(np.minimum(mu @ lam_n - E.T @ lam_d, gamma)),
                 np.abs(np.minimum(E @ gamma + c[m:], lam_d))]
        return max(float(np.max(p, initial=0.0)) for p in parts)

    def _newton(self, q, v, u, h, x, z=None, gamma=None, *, max_iter: int = 100,
                tol: float = 1e-12, accept: float = 1e-6):
        s, L = self.system, self.layout
        m, nd, nf = s.n_contacts, L.n_directions, len(L.friction)
        z = np.zeros(m + nd) if z is None else np.asarray(z, float)
        E = np.zeros((nd, nf))
        mu = np.zeros((nf, m))
        for j, f in enumerate(L.friction):
            E[f.rows[0]:f.rows[1], j] = 1.0
            mu[j, f.index] = f.mu
        started = gamma is not None
        gamma = np.zeros(nf) if gamma is None else np.asarray(gamma, float)
        for i in range(max_iter):
            F, A, G, c, Cx = (np.asarray(a) for a in self.f(x, z, q, v, u, h))
            F, c = F.ravel(), c.ravel()
            if (i or started) and self._residual(F, c, z, gamma, E, mu) <= accept:
                return x[:s.nq], x[s.nq:], z[:m]
            x0 = x - np.linalg.solve(A, F - G @ z)      # x(z) = x0 + P z
            P = -np.linalg.solve(A, G)
            if m == 0:
                x_new, z_new = x0, z
            else:
                z_new, gamma = self._contact_lcp(Cx @ P, c + Cx @ (x0 - x), z, E, mu, h)
                x_new = x0 + P @ z_new
            change = float(np.max(np.abs(x_new - x), initial=0.0))
            t = 1.0 if i < 10 else 0.5          # damped passes if the active set cycles
            x, z = x + t * (x_new - x), z + t * (z_new - z)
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


@dataclass(frozen=True)
class Resimulation:
    """What re-simulating the inputs found.

    step_error : max over k of the state error of one re-simulated step from the plan's
        knot k to k + 1 (the plan's inputs, its step h_k; Newton from the prediction,
        then from the plan's next state if the implicit step has several solutions)
    rollout_error : max state error of the open-loop rollout from the first knot, each
        step's Newton also tried from the plan's next state (None if a step of it had no
        solution or did not converge)
    """

    step_error: float | None
    rollout_error: float | None
    note: str


def resimulate(system, layout, traj) -> Resimulation:
    """Re-simulate ``traj``'s inputs step by step and open loop (see :class:`Resimulation`)."""
    if system.n_bilateral:
        return Resimulation(None, None, "re-simulation skipped: the implicit stepper has "
                            "no loop closures; residuals were recomputed only")
    stepper = ImplicitStepper(system, layout)
    step_err, branches, failed = 0.0, [], []
    for k in range(traj.N):
        args = (traj.q[k], traj.v[k], traj.u[k], float(traj.h[k]))
        hint = np.r_[traj.q[k + 1], traj.v[k + 1]]
        try:
            q, v, _, other = stepper.step(*args, hint=hint,
                                          hint_forces=np.r_[traj.lambda_n[k], traj.lambda_d[k]],
                                          hint_gamma=traj.gamma[k])
        except (SolveError, np.linalg.LinAlgError):
            failed.append(k + 1)
            continue
        branches += [k + 1] if other else []
        step_err = max(step_err, float(np.max(np.abs(np.r_[q, v] - hint))))
    rollout, why = _rollout(stepper, traj)
    note = f"inputs re-simulated by implicit LCP steps (4.2)–(4.6) over {traj.N} steps"
    if branches:
        note += (f"; at steps {branches} the implicit step also has a solution nearer the "
                 f"explicit prediction (the plan's branch was followed)")
    if failed:
        note += f"; the step from knots {[k - 1 for k in failed]} did not converge"
    note += f"; open-loop rollout: {why}"
    return Resimulation(None if failed else step_err, rollout, note)


def _rollout(stepper, traj) -> tuple[float | None, str]:
    q, v = traj.q[0].copy(), traj.v[0].copy()
    err = 0.0
    for k in range(traj.N):
        try:
            q, v, _, _ = stepper.step(q, v, traj.u[k], float(traj.h[k]),
                                      hint=np.r_[traj.q[k + 1], traj.v[k + 1]],
                                      hint_forces=np.r_[traj.lambda_n[k], traj.lambda_d[k]],
                                      hint_gamma=traj.gamma[k])
        except (SolveError, np.linalg.LinAlgError) as exc:
            return None, f"stopped at step {k + 1} ({str(exc).split(':')[0]})"
        err = max(err, float(np.max(np.abs(np.r_[q - traj.q[k + 1], v - traj.v[k + 1]]))))
    return err, f"max state error {err:.2e}"
