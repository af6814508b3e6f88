"""State errors in tangent coordinates for a quaternion floating base (thesis 5.2, 3.1).

With a 3D floating base q has nq = nv + 1 entries (the quaternion) while the state error
the LQR of (5.12) works with must live in a vector space of dimension 2·nv. The chart
used here, about a nominal configuration q₀ (the floating base is the first body of every
tree, so its entries are q[0:7] = (p, quat) and v[0:6] = (body linear, body angular)):

    q₀ ⊕ δ = (p₀ + R(quat₀) δp,  quat₀ ⊗ (δθ/2, 1),  joints₀ + δj),
    q ⊖ q₀ = (R(quat₀)ᵀ (p − p₀),  2 r_v / r_w with r = quat₀⁻¹ ⊗ quat,  joints − joints₀).

The two are exact inverses (the quaternion is the Gibbs/Rodrigues vector, and the model
normalizes quaternions inside its kinematics, so the unnormalized product is a valid
configuration). The chart is invariant to a quaternion's scale and sign, and its
derivative at δ = 0 is N(q₀) of q̇ = N(q) v: a Jacobian taken with respect to v is the
derivative with respect to δ. Models with nq = nv use the plain difference.
"""
from __future__ import annotations

import casadi as ca
import numpy as np


def quat_product(a, b):
    """a ⊗ b for quaternions stored (x, y, z, w) (CasADi or NumPy)."""
    av, aw, bv, bw = a[0:3], a[3], b[0:3], b[3]
    cross = ca.vertcat(av[1] * bv[2] - av[2] * bv[1], av[2] * bv[0] - av[0] * bv[2],
                       av[0] * bv[1] - av[1] * bv[0])
    return ca.vertcat(aw * bv + bw * av + cross, aw * bw - ca.dot(av, bv))


def _rotation(quat):
    from ..model.spatial import quaternion_matrix

    return quaternion_matrix(quat)


def retract_sym(q0, dq):
    """q₀ ⊕ δ (CasADi): ``q0`` has nq = nv + 1 entries, ``dq`` nv."""
    quat0 = q0[3:7]
    p = q0[0:3] + ca.mtimes(_rotation(quat0), dq[0:3])
    quat = quat_product(quat0, ca.vertcat(0.5 * dq[3:6], 1.0))
    return ca.vertcat(p, quat, q0[7:] + dq[6:])


def difference_sym(q, q0):
    """q ⊖ q₀ (CasADi), an nv-vector."""
    quat0 = q0[3:7]
    conj = ca.vertcat(-quat0[0:3], quat0[3])
    r = quat_product(conj, q[3:7])
    dp = ca.mtimes(_rotation(quat0).T, q[0:3] - q0[0:3])
    return ca.vertcat(dp, 2 * r[0:3] / r[3], q[7:] - q0[7:])


_FUNCTIONS: dict = {}


def _functions(nq: int):
    if nq not in _FUNCTIONS:
        q, q0, dq = ca.SX.sym("q", nq), ca.SX.sym("q0", nq), ca.SX.sym("dq", nq - 1)
        _FUNCTIONS[nq] = (ca.Function("retract", [q0, dq], [retract_sym(q0, dq)]),
                          ca.Function("difference", [q, q0], [difference_sym(q, q0)]))
    return _FUNCTIONS[nq]


def retract(q0, dq) -> np.ndarray:
    """q₀ ⊕ δ, the quaternion normalized (NumPy); plain addition when sizes agree."""
    q0, dq = np.asarray(q0, float), np.asarray(dq, float)
    if q0.size == dq.size:
        return q0 + dq
    q = np.asarray(_functions(q0.size)[0](q0, dq)).ravel()
    q[3:7] /= np.linalg.norm(q[3:7])
    return q


def difference(q, q0) -> np.ndarray:
    """q ⊖ q₀ (NumPy); plain subtraction when the model has no quaternion."""
    q, q0 = np.asarray(q, float), np.asarray(q0, float)
    if q.size != q0.size:
        raise ValueError(f"q has {q.size} entries, q0 {q0.size}")
    return np.asarray(_functions(q.size)[1](q, q0)).ravel()


def state_error(q, v, x0, nv: int) -> np.ndarray:
    """x̃ = (q ⊖ q₀, v − v₀) ∈ R^{2 nv} against x₀ = (q₀, v₀)."""
    q, v, x0 = np.asarray(q, float), np.asarray(v, float), np.asarray(x0, float)
    nq = x0.size - nv
    if nq == nv:
        return np.concatenate([q, v]) - x0
    return np.concatenate([difference(q, x0[:nq]), v - x0[nq:]])


def error_kinematics(system):
    """The linearized kinematics of the error, d/dt (q ⊖ q₀(t)) = A_δ δ + A_v ṽ, along a
    nominal moving with q̇₀ = N(q₀) v₀: a CasADi Function (q₀, v₀) ↦ [A_δ, A_v], exact
    (derivatives of the chart at δ = 0, ṽ = 0)."""
    nq, nv = system.nq, system.nv
    q0, v0 = ca.SX.sym("q0", nq), ca.SX.sym("v0", nv)
    dq, dv = ca.SX.sym("dq", nv), ca.SX.sym("dv", nv)
    q, v = retract_sym(q0, dq), v0 + dv
    qs, q0s = ca.SX.sym("qs", nq), ca.SX.sym("q0s", nq)
    diff = difference_sym(qs, q0s)
    Dq = ca.Function("Dq", [qs, q0s], [ca.jacobian(diff, qs), ca.jacobian(diff, q0s)])
    Dq_q, Dq_q0 = Dq(q, q0)
    rate = (ca.mtimes(Dq_q, system.sym.qdot(q, v))
            + ca.mtimes(Dq_q0, system.sym.qdot(q0, v0)))
    Ad = ca.substitute(ca.jacobian(rate, dq), ca.vertcat(dq, dv), ca.DM.zeros(2 * nv))
    Av = ca.substitute(ca.jacobian(rate, dv), ca.vertcat(dq, dv), ca.DM.zeros(2 * nv))
    return ca.Function("error_kinematics", [q0, v0], [Ad, Av])


__all__ = ["difference", "difference_sym", "error_kinematics", "quat_product", "retract",
           "retract_sym", "state_error"]
