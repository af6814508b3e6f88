"""Residuals of a contact-implicit trajectory recomputed from the model's numeric
functions (NumPy, no CasADi graph of the transcription): the independent half of
``ContactImplicitResult.check()``.

Every number is a max absolute violation: backward-Euler dynamics (4.2) (kinematic and
momentum rows), complementarity (4.3)–(4.7) and (4.18)–(4.19) as natural residuals
``|min(G, H)|``, non-penetration at the first knot, loop closures, nonnegative forces.
"""
from __future__ import annotations

import numpy as np


def trajectory_residuals(system, layout, traj) -> dict[str, float]:
    """``{group: max violation}`` for the trajectory ``traj`` of ``system``."""
    from .trajectory import complementarity_rows

    res = {"dynamics:kinematics": 0.0, "dynamics:momentum": 0.0}
    comp: dict[str, float] = {}
    for k in range(1, traj.N + 1):
        q0, v0, q1, v1 = traj.q[k - 1], traj.v[k - 1], traj.q[k], traj.v[k]
        h = traj.h[k - 1]
        kin = q1 - q0 - h * system.qdot(q1, v1)
        H, C = system.mass_matrix(q1), system.bias(q1, v1)
        force = system.B @ traj.u[k - 1]
        if system.n_contacts:
            force = force + system.J_n(q1).T @ traj.lambda_n[k - 1]
        if layout.n_directions:
            force = force + layout.friction_jacobian(system.J_t(q1), system.nv).T @ \
                traj.lambda_d[k - 1]
        if system.n_bilateral:
            force = force + system.bilateral_J(q1).T @ traj.lambda_eq[k - 1]
        mom = H @ (v1 - v0) + h * (C - force)
        res["dynamics:kinematics"] = max(res["dynamics:kinematics"], _amax(kin))
        res["dynamics:momentum"] = max(res["dynamics:momentum"], _amax(mom))
        if system.n_contacts:
            rows = complementarity_rows(system, layout, q1, v1, traj.lambda_n[k - 1],
                                        traj.lambda_d[k - 1], traj.gamma[k - 1])
            for name, value in rows.items():
                comp[name] = max(comp.get(name, 0.0), value)
    for name, value in comp.items():
        res[f"complementarity:{name}"] = value
    if system.n_contacts:
        res["nonpenetration:initial"] = max(0.0, -float(np.min(system.phi(traj.q[0]))))
        res["forces:nonnegative"] = max(0.0, -float(np.min(np.r_[traj.lambda_n.ravel(),
                                                                  traj.lambda_d.ravel(),
                                                                  traj.gamma.ravel(), 0.0])))
    if system.n_bilateral:
        res["bilateral"] = max(_amax(system.bilateral_phi(q)) for q in traj.q)
    return res


def _amax(x) -> float:
    x = np.asarray(x, float)
    return float(np.max(np.abs(x))) if x.size else 0.0
