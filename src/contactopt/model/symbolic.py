"""Every symbolic quantity of a ContactSystem, built once from its description.

The expressions are CasADi SX in the symbols ``q`` (nq), ``v`` (nv) and ``u`` (nu);
:class:`SymbolicModel` wraps each in a ``casadi.Function`` that can be called on SX or MX
(to build optimization graphs) or on numbers. Naming follows (3.1):
``H(q) v̇ + C(q, v) = B u + J_N(q)ᵀ λ_N + J_T(q)ᵀ λ_T``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError
from .dynamics import (Indexing, TreeKinematics, crba, kinematics, passive_torque,
                       potential_energy, qdot, rnea)
from .spatial import skew
from .tree import WORLD, JointType, KinematicTree


class _Context:
    """The KinematicContext the constraints evaluate against (see constraints.py)."""

    def __init__(self, tree: KinematicTree, index: Indexing, kin: TreeKinematics, q, v,
                 planar: bool):
        self.tree, self.index, self.kin, self.q, self.v = tree, index, kin, q, v
        self.planar, self.nv = planar, index.nv
        self._names = tree.body_names()
        self._jacobians: dict[int, tuple] = {}
        self._world_velocity = _world_velocities(tree, index, kin, v)

    def body_index(self, name: str, where: str) -> int:
        if name not in self._names:
            raise ModelError(f"{where}: body {name!r} does not exist; bodies are "
                             f"{', '.join(self._names)}")
        return self._names.index(name)

    def pose(self, body: str, where: str = "constraint"):
        i = self.body_index(body, where)
        return self.kin.rotation[i], self.kin.position[i]

    def point_jacobian(self, body: str, world_point) -> ca.SX:
        """3 × nv Jacobian of the world velocity of the point of ``body`` at world_point."""
        i = self.body_index(body, "constraint")
        if i not in self._jacobians:
            omega, v_origin = self._world_velocity[i]
            self._jacobians[i] = (ca.jacobian(v_origin, self.v), ca.jacobian(omega, self.v))
        J_lin, J_ang = self._jacobians[i]
        r = world_point - self.kin.position[i]
        return J_lin - ca.mtimes(skew(r), J_ang)

    def joint_coordinate(self, joint: str, where: str):
        for i, b in enumerate(self.tree.bodies):
            if b.joint.name == joint:
                if b.joint.nv != 1:
                    raise ModelError(f"{where}: joint {joint!r} is not a 1-DOF joint")
                return self.q[self.index.q_start[i]], self.index.v_start[i]
        raise ModelError(f"{where}: joint {joint!r} does not exist")


def _world_velocities(tree, index, kin, v):
    """(ω, v_origin) of each body in world coordinates, by the RNEA forward pass."""
    out, body_vel = [], []
    for i, b in enumerate(tree.bodies):
        p = kin.parent_index[i]
        vj = v[index.v_start[i]: index.v_start[i] + b.joint.nv]
        vel = ca.mtimes(kin.X_up[i], ca.SX.zeros(6) if p < 0 else body_vel[p])
        if b.joint.nv:
            vel = vel + ca.mtimes(kin.S[i], vj)
        body_vel.append(vel)
        R = kin.rotation[i]
        out.append((ca.mtimes(R, vel[:3]), ca.mtimes(R, vel[3:])))
    return out


@dataclass(frozen=True)
class SymbolicModel:
    """The CasADi Functions of one system. All take and return column vectors/matrices."""

    q: ca.SX
    v: ca.SX
    u: ca.SX
    mass_matrix: ca.Function       # q -> H
    bias: ca.Function              # q, v -> C (Coriolis, gravity, springs, dampers)
    phi: ca.Function               # q -> φ (m)
    J_n: ca.Function               # q -> J_N (m × nv)
    J_t: ca.Function               # q -> J_T (k × nv)
    Jdot_v_n: ca.Function          # q, v -> J̇_N v
    Jdot_v_t: ca.Function          # q, v -> J̇_T v
    bilateral_phi: ca.Function     # q -> φ_eq
    bilateral_J: ca.Function       # q -> J_eq
    bilateral_Jdot_v: ca.Function  # q, v -> J̇_eq v
    qdot: ca.Function              # q, v -> q̇ = N(q) v
    kinetic_energy: ca.Function    # q, v -> ½ vᵀ H v
    potential_energy: ca.Function  # q -> U
    body_poses: ca.Function        # q -> (3 × nb positions, 3 × 3nb rotations)
    contact_terms: ca.Function     # q, v -> H, C, φ, J_N, J_T  (one fused call)


def _stack(rows, nv):
    return ca.vertcat(*rows) if rows else ca.SX(0, nv)


def build_symbolic(tree: KinematicTree, index: Indexing, unilateral, bilateral,
                   planar: bool) -> SymbolicModel:
    """Build every symbolic expression and CasADi Function of a model once (H, C, φ, J, J̇v,
    energies, q̇)."""
    q, v = ca.SX.sym("q", index.nq), ca.SX.sym("v", index.nv)
    nu = sum(1 for b in tree.bodies if b.joint.nv == 1 and b.joint.gear)
    u = ca.SX.sym("u", nu)
    kin = kinematics(tree, index, q)
    ctx = _Context(tree, index, kin, q, v, planar)
    H = crba(tree, index, kin)
    C = rnea(tree, index, kin, v, ca.SX.zeros(index.nv)) + passive_torque(tree, index, q, v)
    rows = [c.rows(ctx) for c in unilateral]
    phi = _stack([r.phi for r in rows], 1) if rows else ca.SX(0, 1)
    J_n = _stack([r.J_n for r in rows], index.nv)
    J_t = _stack([r.J_t for r in rows if r.J_t.shape[0]], index.nv)
    bil = [c.rows(ctx) for c in bilateral]
    phi_eq = ca.vertcat(*[b[0] for b in bil]) if bil else ca.SX(0, 1)
    J_eq = _stack([b[1] for b in bil], index.nv)
    qd = qdot(tree, index, q, v)

    def jdot_v(J):
        return ca.jtimes(ca.mtimes(J, v), q, qd) if J.shape[0] else ca.SX(0, 1)

    positions = ca.horzcat(*kin.position)
    rotations = ca.horzcat(*kin.rotation)
    f = ca.Function
    return SymbolicModel(
        q=q, v=v, u=u,
        mass_matrix=f("mass_matrix", [q], [H], ["q"], ["H"]),
        bias=f("bias", [q, v], [C], ["q", "v"], ["C"]),
        phi=f("phi", [q], [phi], ["q"], ["phi"]),
        J_n=f("J_n", [q], [J_n], ["q"], ["J_n"]),
        J_t=f("J_t", [q], [J_t], ["q"], ["J_t"]),
        Jdot_v_n=f("Jdot_v_n", [q, v], [jdot_v(J_n)], ["q", "v"], ["Jdot_v_n"]),
        Jdot_v_t=f("Jdot_v_t", [q, v], [jdot_v(J_t)], ["q", "v"], ["Jdot_v_t"]),
        bilateral_phi=f("bilateral_phi", [q], [phi_eq], ["q"], ["phi_eq"]),
        bilateral_J=f("bilateral_J", [q], [J_eq], ["q"], ["J_eq"]),
        bilateral_Jdot_v=f("bilateral_Jdot_v", [q, v], [jdot_v(J_eq)], ["q", "v"],
                           ["Jdot_v_eq"]),
        qdot=f("qdot", [q, v], [qd], ["q", "v"], ["qdot"]),
        kinetic_energy=f("kinetic_energy", [q, v], [0.5 * ca.bilin(H, v, v)], ["q", "v"],
                         ["T"]),
        potential_energy=f("potential_energy", [q], [potential_energy(tree, kin, index, q)],
                           ["q"], ["U"]),
        body_poses=f("body_poses", [q], [positions, rotations], ["q"], ["p", "R"]),
        contact_terms=f("contact_terms", [q, v], [H, C, phi, J_n, J_t], ["q", "v"],
                        ["H", "C", "phi", "J_n", "J_t"]),
    )


def actuation_matrix(tree: KinematicTree, index: Indexing) -> tuple[np.ndarray, list, np.ndarray]:
    """B (nv × nu), actuator names and effort limits, from the joints' gears."""
    cols, names, limits = [], [], []
    for i, b in enumerate(tree.bodies):
        if b.joint.nv == 1 and b.joint.gear:
            col = np.zeros(index.nv)
            col[index.v_start[i]] = b.joint.gear
            cols.append(col)
            names.append(b.joint.name)
            limits.append(b.joint.effort)
    B = np.column_stack(cols) if cols else np.zeros((index.nv, 0))
    return B, names, np.array(limits, dtype=float)


def coordinate_names(tree: KinematicTree) -> tuple[list[str], list[str]]:
    """Names of the entries of q and v, in tree order (a free joint gives x, y, z, qx, qy, qz,
    qw)."""
    qn, vn = [], []
    for b in tree.bodies:
        j = b.joint
        if j.kind is JointType.FREE:
            qn += [f"{b.name}_{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
            vn += [f"{b.name}_{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
        elif j.nq:
            qn.append(j.name)
            vn.append(j.name)
    return qn, vn


def neutral_configuration(tree: KinematicTree, index: Indexing) -> np.ndarray:
    """q with every joint at zero and every quaternion the identity."""
    q = np.zeros(index.nq)
    for i, b in enumerate(tree.bodies):
        if b.joint.kind is JointType.FREE:
            q[index.q_start[i] + 6] = 1.0
    return q


__all__ = ["SymbolicModel", "build_symbolic", "actuation_matrix", "coordinate_names",
           "neutral_configuration", "WORLD"]
