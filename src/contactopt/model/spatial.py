"""Spatial algebra (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2) over CasADi SX.

Motion vectors are ``(ω, v)`` (angular first) and force vectors ``(n, f)``, both in the
coordinates of a body frame. A Plücker transform from frame A to frame B is given by the
rotation ``E`` (A coordinates to B coordinates) and the position ``r`` of B's origin in A
coordinates, ``X = [[E, 0], [-E r×, E]]``. Every function works on SX and on NumPy input.
"""
from __future__ import annotations

import casadi as ca
import numpy as np


def skew(w):
    """The 3×3 cross-product matrix ``w×``."""
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]),
                      ca.horzcat(w[2], 0, -w[0]),
                      ca.horzcat(-w[1], w[0], 0))


def axis_rotation(axis: np.ndarray, angle):
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    c, s = ca.cos(angle), ca.sin(angle)
    # Exact zeros of K and K² stay structural zeros, so planar models keep sparse graphs.
    return ca.SX(np.eye(3)) + s * ca.SX(K) + (1 - c) * ca.SX(K @ K)


def rpy_matrix(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll), numeric."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def quaternion_matrix(quat):
    """Rotation matrix of the quaternion ``(x, y, z, w)`` (Pinocchio's storage order).

    The quaternion need not be unit: it is normalized here, so the dynamics are defined on
    all of R⁴ \\ {0} and an integrator's small drift off the unit sphere is harmless.
    """
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    n2 = x * x + y * y + z * z + w * w
    s = 2 / n2
    return ca.vertcat(
        ca.horzcat(1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)),
        ca.horzcat(s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)),
        ca.horzcat(s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)))


def plucker(E, r):
    """The 6×6 motion transform ``[[E, 0], [-E r×, E]]``."""
    E = ca.SX(E) if not isinstance(E, ca.SX) else E
    return ca.blockcat([[E, ca.SX(3, 3)], [-ca.mtimes(E, skew(r)), E]])


def cross_motion(m):
    """The 6×6 matrix of ``m×`` acting on motion vectors."""
    wx, vx = skew(m[:3]), skew(m[3:])
    return ca.blockcat([[wx, ca.SX(3, 3)], [vx, wx]])


def cross_force(m):
    """The 6×6 matrix of ``m×*`` acting on force vectors: ``-(m×)ᵀ``."""
    wx, vx = skew(m[:3]), skew(m[3:])
    return ca.blockcat([[wx, vx], [ca.SX(3, 3), wx]])


def spatial_inertia(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """Spatial inertia at the body origin of a body with the given centre of mass (numeric)."""
    c = np.asarray(com, dtype=float)
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    top = np.asarray(inertia_com, dtype=float) + mass * cx @ cx.T
    return np.block([[top, mass * cx], [mass * cx.T, mass * np.eye(3)]])
