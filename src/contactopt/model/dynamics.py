"""Symbolic rigid-body dynamics of a kinematic tree: forward kinematics, RNEA and CRBA.

Featherstone's recursive Newton–Euler algorithm gives the inverse dynamics
``H(q) v̇ + C(q, v)`` of (3.1) and the composite-rigid-body algorithm gives ``H(q)``,
both as CasADi SX expressions of symbolic ``q`` and ``v``. These are pure functions of
the tree: nothing is stored.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .spatial import (axis_rotation, cross_force, cross_motion, plucker, quaternion_matrix,
                      spatial_inertia)
from .tree import WORLD, Body, JointType, KinematicTree


@dataclass(frozen=True)
class Indexing:
    """Where each joint's coordinates sit in q and v."""

    q_start: tuple[int, ...]
    v_start: tuple[int, ...]
    nq: int
    nv: int

    @staticmethod
    def of(tree: KinematicTree) -> "Indexing":
        """Start of each body's joint coordinates in q and v, and the totals nq, nv."""
        qs, vs, nq, nv = [], [], 0, 0
        for b in tree.bodies:
            qs.append(nq)
            vs.append(nv)
            nq += b.joint.nq
            nv += b.joint.nv
        return Indexing(tuple(qs), tuple(vs), nq, nv)


def _motion_subspace(body: Body) -> ca.SX:
    """S of the joint (6 × nv of the joint), in the child's frame."""
    j = body.joint
    if j.kind is JointType.REVOLUTE:
        return ca.SX(np.concatenate([j.axis, np.zeros(3)]).reshape(6, 1))
    if j.kind is JointType.PRISMATIC:
        return ca.SX(np.concatenate([np.zeros(3), j.axis]).reshape(6, 1))
    if j.kind is JointType.FREE:  # v = (linear, angular) in the body frame
        return ca.SX(np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]]))
    return ca.SX(6, 0)


def _joint_transform(body: Body, qj: ca.SX):
    """(E, r) of the child frame relative to the parent frame for joint coordinates qj."""
    j = body.joint
    if j.kind is JointType.FREE:
        R = quaternion_matrix(qj[3:7])
        return R.T, qj[0:3]
    E_T, r_T = ca.SX(j.origin_rotation.T), ca.SX(j.origin_xyz)
    if j.kind is JointType.REVOLUTE:
        return ca.mtimes(axis_rotation(j.axis, qj[0]).T, E_T), r_T
    if j.kind is JointType.PRISMATIC:
        return E_T, r_T + ca.mtimes(E_T.T, ca.SX(j.axis) * qj[0])
    return E_T, r_T


@dataclass(frozen=True)
class TreeKinematics:
    """Symbolic kinematics of every body at one configuration q."""

    X_up: tuple            # 6×6 Plücker transform parent → body
    rotation: tuple        # world rotation of each body frame (body axes in world)
    position: tuple        # world position of each body origin
    S: tuple               # motion subspaces
    parent_index: tuple    # index of the parent body, -1 for the world


def kinematics(tree: KinematicTree, index: Indexing, q: ca.SX) -> TreeKinematics:
    """Forward kinematics of every body (symbolic): parent transforms, world poses, motion
    subspaces."""
    names = tree.body_names()
    X_up, Rw, pw, S, parents = [], [], [], [], []
    for i, b in enumerate(tree.bodies):
        qj = q[index.q_start[i]: index.q_start[i] + b.joint.nq]
        E, r = _joint_transform(b, qj)
        p = -1 if b.parent == WORLD else names.index(b.parent)
        R_parent = ca.SX.eye(3) if p < 0 else Rw[p]
        p_parent = ca.SX.zeros(3) if p < 0 else pw[p]
        X_up.append(plucker(E, r))
        Rw.append(ca.mtimes(R_parent, E.T))
        pw.append(p_parent + ca.mtimes(R_parent, r))
        S.append(_motion_subspace(b))
        parents.append(p)
    return TreeKinematics(tuple(X_up), tuple(Rw), tuple(pw), tuple(S), tuple(parents))


def _inertias(tree: KinematicTree) -> list[np.ndarray]:
    return [spatial_inertia(b.mass, b.com, b.inertia) for b in tree.bodies]


def _joint_velocity(index: Indexing, i: int, body: Body, v):
    return v[index.v_start[i]: index.v_start[i] + body.joint.nv]


def rnea(tree: KinematicTree, index: Indexing, kin: TreeKinematics, v, a,
         gravity: float | None = None) -> ca.SX:
    """Inverse dynamics τ = H(q) a + C(q, v) without springs or dampers (RNEA)."""
    g = tree.gravity if gravity is None else gravity
    a_world = ca.SX([0, 0, 0, 0, 0, g])  # the base accelerates upward: gravity (Featherstone)
    inertias = _inertias(tree)
    n = len(tree.bodies)
    vel, acc, force = [None] * n, [None] * n, [None] * n
    for i, b in enumerate(tree.bodies):
        p = kin.parent_index[i]
        qd = _joint_velocity(index, i, b, v)
        qdd = _joint_velocity(index, i, b, a)
        vJ = ca.mtimes(kin.S[i], qd) if b.joint.nv else ca.SX.zeros(6)
        aJ = ca.mtimes(kin.S[i], qdd) if b.joint.nv else ca.SX.zeros(6)
        v_parent = ca.SX.zeros(6) if p < 0 else vel[p]
        a_parent = a_world if p < 0 else acc[p]
        vel[i] = ca.mtimes(kin.X_up[i], v_parent) + vJ
        acc[i] = ca.mtimes(kin.X_up[i], a_parent) + aJ + ca.mtimes(cross_motion(vel[i]), vJ)
        Iv = ca.mtimes(ca.SX(inertias[i]), vel[i])
        force[i] = ca.mtimes(ca.SX(inertias[i]), acc[i]) + ca.mtimes(cross_force(vel[i]), Iv)
    tau = ca.SX.zeros(index.nv)
    for i in reversed(range(n)):
        b = tree.bodies[i]
        if b.joint.nv:
            s = index.v_start[i]
            tau[s:s + b.joint.nv] = ca.mtimes(kin.S[i].T, force[i])
        p = kin.parent_index[i]
        if p >= 0:
            force[p] = force[p] + ca.mtimes(kin.X_up[i].T, force[i])
    return tau


def crba(tree: KinematicTree, index: Indexing, kin: TreeKinematics) -> ca.SX:
    """The mass matrix H(q) by the composite-rigid-body algorithm."""
    n = len(tree.bodies)
    Ic = [ca.SX(I) for I in _inertias(tree)]
    for i in reversed(range(n)):
        p = kin.parent_index[i]
        if p >= 0:
            Ic[p] = Ic[p] + ca.mtimes([kin.X_up[i].T, Ic[i], kin.X_up[i]])
    H = ca.SX.zeros(index.nv, index.nv)
    for i in range(n):
        b = tree.bodies[i]
        if not b.joint.nv:
            continue
        F = ca.mtimes(Ic[i], kin.S[i])
        si = index.v_start[i]
        H[si:si + b.joint.nv, si:si + b.joint.nv] = ca.mtimes(kin.S[i].T, F)
        j = i
        while kin.parent_index[j] >= 0:
            F = ca.mtimes(kin.X_up[j].T, F)
            j = kin.parent_index[j]
            bj = tree.bodies[j]
            if bj.joint.nv:
                sj = index.v_start[j]
                block = ca.mtimes(F.T, kin.S[j])
                H[si:si + b.joint.nv, sj:sj + bj.joint.nv] = block
                H[sj:sj + bj.joint.nv, si:si + b.joint.nv] = block.T
    return H


def passive_torque(tree: KinematicTree, index: Indexing, q, v) -> ca.SX:
    """Joint spring and damper torques k (q − rest) + b v, as they enter C of (3.1)."""
    tau = ca.SX.zeros(index.nv)
    for i, b in enumerate(tree.bodies):
        j = b.joint
        if j.nv == 1 and (j.stiffness or j.damping):
            qi, vi = q[index.q_start[i]], v[index.v_start[i]]
            tau[index.v_start[i]] = j.stiffness * (qi - j.rest) + j.damping * vi
    return tau


def qdot(tree: KinematicTree, index: Indexing, q, v) -> ca.SX:
    """q̇ = N(q) v: identity except for the quaternion of a 3D floating base."""
    parts = []
    for i, b in enumerate(tree.bodies):
        qj = q[index.q_start[i]: index.q_start[i] + b.joint.nq]
        vj = _joint_velocity(index, i, b, v)
        if b.joint.kind is JointType.FREE:
            R = quaternion_matrix(qj[3:7])
            x, y, z, w = qj[3], qj[4], qj[5], qj[6]
            wx, wy, wz = vj[3], vj[4], vj[5]
            # d/dt quat = ½ quat ⊗ (ω, 0), ω in the body frame
            dq = 0.5 * ca.vertcat(w * wx + y * wz - z * wy,
                                  w * wy + z * wx - x * wz,
                                  w * wz + x * wy - y * wx,
                                  -x * wx - y * wy - z * wz)
            parts += [ca.mtimes(R, vj[0:3]), dq]
        elif b.joint.nq:
            parts.append(vj)
    return ca.vertcat(*parts) if parts else ca.SX(0, 1)


def potential_energy(tree: KinematicTree, kin: TreeKinematics, index: Indexing, q) -> ca.SX:
    """Gravity and joint-spring potential energy."""
    U = ca.SX(0)
    for i, b in enumerate(tree.bodies):
        if b.mass:
            com_world = kin.position[i] + ca.mtimes(kin.rotation[i], ca.SX(b.com))
            U += b.mass * tree.gravity * com_world[2]
        j = b.joint
        if j.nq == 1 and j.stiffness:
            U += 0.5 * j.stiffness * (q[index.q_start[i]] - j.rest) ** 2
    return U
