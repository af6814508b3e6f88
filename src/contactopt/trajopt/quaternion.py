"""Quaternion floating bases in the transcriptions (thesis 3.1: nq ≠ nv).

A 3D floating base stores its orientation as a quaternion (Pinocchio's free-flyer), so
``q`` has one entry more than ``v`` and ``q̇ = N(q) v`` (:meth:`ContactSystem.qdot`). The
collocation defect (5.3) is written on q̇ = N(q_c)(v_c + Jᵀγ̄) and needs nothing else: the
model normalizes the quaternion inside its kinematics, so the dynamics are defined on
R⁴ \\ {0}, and ½ quat ⊗ ω keeps the norm constant in continuous time. What the
transcription lacks is the norm itself: scaling a quaternion changes no kinematics, so its
norm is a free direction of the program (a zero-curvature null space for the solver). The
helpers here pin it where it is free — the knots that start a trajectory; the collocation
defects carry it to the other knots up to the scheme's O(h⁵) local error, which
:func:`quaternion_norm_error` measures. Periodicity and terminal conditions must then omit
one quaternion component (``qw``): the other three fix it up to sign.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..model.tree import JointType


def quaternion_rows(system) -> list[list[int]]:
    """q indices (x, y, z, w) of every free joint's quaternion (empty without one)."""
    out = []
    for i, b in enumerate(system.tree.bodies):
        if b.joint.kind is JointType.FREE:
            s = system.index.q_start[i] + 3
            out.append(list(range(s, s + 4)))
    return out


def add_unit_quaternion(problem, knots=(0,), name: str = "unit_quaternion") -> None:
    """‖quat‖² = 1 at ``knots`` of a DIRCON (or any TrajectoryProgram-based) problem."""
    rows = quaternion_rows(problem.system)
    if not rows:
        return
    program = problem.program

    def term(view):
        q = view.q
        return ca.vertcat(*[ca.sumsqr(q[r]) - 1.0 for r in rows])

    program.add_constraint(name, term, knots=list(knots))


def quaternion_norm_error(system, Q) -> float:
    """max over samples and free joints of |‖quat‖ − 1|."""
    Q = np.atleast_2d(np.asarray(Q, float))
    rows = quaternion_rows(system)
    if not rows:
        return 0.0
    return float(max(np.abs(np.linalg.norm(Q[:, r], axis=1) - 1.0).max() for r in rows))


__all__ = ["add_unit_quaternion", "quaternion_norm_error", "quaternion_rows"]
