"""Independent check of a time-stepping result: the residuals of (3.8)–(3.13) recomputed
from the system's own numeric functions (not the fused step the simulator ran).

Per step k, with q̄ the linearization point and p_k a disturbance impulse:

- momentum (3.8): H(q̄)(v_{k+1} − v_k) − h(B u_k − C(q̄, v_k)) − p_k − J_Nᵀλ_N − J_Tᵀλ_T,
  with the loop closures' (unrecorded) impulses projected out;
- kinematics (3.9): q_{k+1} − q_k − h v_{k+1} (on the sphere for a quaternion);
- Signorini (3.10): w = φ(q_k)/h + J_N v_{k+1} ≥ 0, λ_N ≥ 0, w λ_N = 0;
- Coulomb (3.11)–(3.13): ‖λ_T‖ ≤ μ λ_N, and a sliding planar contact takes
  λ_T = −μ λ_N sgn(J_T v_{k+1}) (maximal dissipation).
"""
from __future__ import annotations

import numpy as np


def step_residuals(system, result, *, slip_tol: float = 1e-7) -> dict:
    """Largest residual of each condition over all steps (impulses in N·s, speeds m/s)."""
    opts = result.options
    h = float(opts["h"])
    predicted = opts.get("linearization") == "predicted"
    pushes = {int(k): np.asarray(p, float) for k, p in opts.get("disturbance_steps", [])}
    worst = dict(momentum=0.0, kinematics=0.0, signorini=0.0, complementarity=0.0,
                 friction_cone=0.0, max_dissipation=0.0)
    for k in range(result.n_steps):
        q, v, v1 = result.q[k], result.v[k], result.v[k + 1]
        qb = system.integrate(q, v, h) if predicted else q
        H, C, _, Jn, Jt = system.contact_terms(qb, v)
        phi = system.phi(q)
        ln, lt = result.lambda_n[k], result.lambda_t[k]
        u = result.u[k] if system.nu else np.zeros(0)
        r = H @ (v1 - v) - h * (system.B @ u - C) - pushes.get(k, 0.0) - Jn.T @ ln
        if lt.size:
            r = r - Jt.T @ lt
        if system.n_bilateral:
            Jb = system.bilateral_J(qb)
            r = r - Jb.T @ np.linalg.lstsq(Jb.T, r, rcond=None)[0]
        worst["momentum"] = max(worst["momentum"], float(np.abs(r).max(initial=0)))
        q1 = system.integrate(q, v1, h)
        worst["kinematics"] = max(worst["kinematics"], float(np.abs(q1 - result.q[k + 1]).max()))
        w = phi / h + Jn @ v1
        worst["signorini"] = max(worst["signorini"], float(np.max(-w, initial=0)),
                                 float(np.max(-ln, initial=0)))
        worst["complementarity"] = max(worst["complementarity"],
                                       float(np.abs(w * ln).max(initial=0)))
        for c in system.contacts:
            if not c.tangent_rows:
                continue
            rows = list(c.tangent_rows)
            lam = lt[rows]
            excess = np.linalg.norm(lam) - c.mu * ln[c.index]
            worst["friction_cone"] = max(worst["friction_cone"], float(excess))
            vt = Jt[rows] @ v1
            if len(rows) == 1 and abs(vt[0]) > slip_tol and ln[c.index] > 0:
                err = abs(lam[0] + c.mu * ln[c.index] * np.sign(vt[0]))
                worst["max_dissipation"] = max(worst["max_dissipation"], float(err))
    return worst
