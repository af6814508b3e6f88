"""Re-simulation of a trajectory's inputs by the time-stepping LCP (3.7)–(3.13).

From the trajectory's first state, each step applies the optimized input u_k over the
optimized h_k and solves the contact LCP with Lemke's method (``contactopt.sim.lcp``), the
terms evaluated at the explicit prediction ``q̄ = q + h v`` (3.8). The unknowns are the
normal and friction-direction impulses and the sliding speed γ; in 3D the polyhedral cone
(4.18)–(4.19) replaces (3.11)–(3.13). The state is compared with the trajectory at every
knot: for systems linear in q (a block, a ball, a joint) the discretizations agree
exactly; otherwise the error is the integration-scheme difference, O(h) over the horizon,
plus any instability of the open-loop inputs.
"""
from __future__ import annotations

import numpy as np

from ..errors import SolveError


def lcp_step(system, layout, q, v, u, h):
    """One time step (3.7)–(3.13): returns (q⁺, v⁺, normal impulses)."""
    qb = system.integrate(q, v, h)
    H, C, phi_b, J_n, J_t = system.contact_terms(qb, v)
    Hi = np.linalg.inv(H)
    v_free = v + h * Hi @ (system.B @ u - C)
    m = system.n_contacts
    if m == 0:
        return system.integrate(q, v_free, h), v_free, np.zeros(0)
    phi = system.phi(q)  # (3.10) with φ(q_k) + h J_N v_{k+1}
    J_d = layout.friction_jacobian(J_t, system.nv)
    nd, nf = J_d.shape[0], len(layout.friction)
    J = np.vstack([J_n, J_d])
    W = J @ Hi @ J.T
    E = np.zeros((nd, nf))
    mu = np.zeros((nf, m))
    for j, f in enumerate(layout.friction):
        E[f.rows[0]:f.rows[1], j] = 1.0
        mu[j, f.index] = f.mu
    M = np.zeros((m + nd + nf, m + nd + nf))
    M[:m, :m + nd] = h * W[:m]
    M[m:m + nd, :m + nd] = W[m:]
    M[m:m + nd, m + nd:] = E
    M[m + nd:, :m] = mu
    M[m + nd:, m:m + nd] = -E.T
    qv = np.r_[phi + h * J_n @ v_free, J_d @ v_free, np.zeros(nf)]
    from ..sim.lcp import lemke

    sol = lemke(M, qv)
    impulse = sol.z[:m + nd]
    v_next = v_free + Hi @ J.T @ impulse
    return system.integrate(q, v_next, h), v_next, impulse[:m]


def resimulate(system, layout, traj) -> tuple[float | None, str]:
    """Max state error ‖(q, v)_sim − (q, v)_traj‖∞ over the knots, and a note."""
    if system.n_bilateral:
        return None, ("re-simulation skipped: the LCP stepper here has no loop closures; "
                      "residuals were recomputed only")
    try:
        import contactopt.sim.lcp  # noqa: F401
    except ImportError:
        return None, "re-simulation skipped: contactopt.sim.lcp is unavailable"
    q, v = traj.q[0].copy(), traj.v[0].copy()
    err = 0.0
    for k in range(traj.N):
        try:
            q, v, _ = lcp_step(system, layout, q, v, traj.u[k], float(traj.h[k]))
        except (SolveError, np.linalg.LinAlgError) as exc:
            return None, f"re-simulation failed at step {k + 1}: {exc}"
        err = max(err, float(np.max(np.abs(np.r_[q - traj.q[k + 1], v - traj.v[k + 1]]))))
    return err, (f"inputs re-simulated by the time-stepping LCP (3.7)–(3.13) over "
                 f"{traj.N} steps")
