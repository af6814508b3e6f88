"""Write a KinematicTree as URDF: for Pinocchio (the test oracle) and for other tools.

A planar floating base is written as its three joints (x slide, z slide, pitch) on
massless links, so a fixed-base URDF reader reproduces the same nq = nv model; a 3D
floating base is written as the root link, for the reader to attach a free-flyer.
"""
from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from .tree import WORLD, Base, JointType, KinematicTree


def rotation_to_rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw of a rotation matrix (inverse of ``rpy_matrix``)."""
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    if abs(abs(R[2, 0]) - 1.0) < 1e-12:  # gimbal lock: put everything in yaw
        return np.array([0.0, pitch, np.arctan2(-R[0, 1], R[1, 1])])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])


def _vec(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in x)


def _link(name: str, mass: float, com, inertia) -> str:
    if mass <= 0:
        return f"  <link name={quoteattr(name)}/>\n"
    I = inertia
    return (f"  <link name={quoteattr(name)}>\n    <inertial>\n"
            f"      <origin xyz=\"{_vec(com)}\" rpy=\"0 0 0\"/>\n"
            f"      <mass value=\"{mass:.17g}\"/>\n"
            f"      <inertia ixx=\"{I[0, 0]:.17g}\" ixy=\"{I[0, 1]:.17g}\" "
            f"ixz=\"{I[0, 2]:.17g}\" iyy=\"{I[1, 1]:.17g}\" iyz=\"{I[1, 2]:.17g}\" "
            f"izz=\"{I[2, 2]:.17g}\"/>\n    </inertial>\n  </link>\n")


def to_urdf(tree: KinematicTree) -> str:
    """The tree as a URDF string. The world becomes a link named ``world``."""
    parts = [f"<robot name={quoteattr(tree.name)}>\n"]
    root = WORLD
    if tree.base is Base.FLOATING:
        base = tree.bodies[0]
        root = base.name
        parts.append(_link(base.name, base.mass, base.com, base.inertia))
    else:
        parts.append(_link(WORLD, 0.0, None, None))
    for b in tree.bodies:
        j = b.joint
        if j.kind is JointType.FREE:
            continue
        parts.append(_link(b.name, b.mass, b.com, b.inertia))
        # unbounded revolute joints stay "revolute" with wide limits: a "continuous"
        # joint would be read as (cos, sin) by Pinocchio, changing nq
        kind = {JointType.REVOLUTE: "revolute", JointType.PRISMATIC: "prismatic",
                JointType.FIXED: "fixed"}[j.kind]
        lim = (j.lower if np.isfinite(j.lower) else -1e3, j.upper if np.isfinite(j.upper) else 1e3)
        parent = root if b.parent == WORLD else b.parent
        body = [f"  <joint name={quoteattr(j.name)} type=\"{kind}\">",
                f"    <parent link={quoteattr(parent)}/>", f"    <child link={quoteattr(b.name)}/>",
                f"    <origin xyz=\"{_vec(j.origin_xyz)}\" "
                f"rpy=\"{_vec(rotation_to_rpy(j.origin_rotation))}\"/>"]
        if kind != "fixed":
            body.append(f"    <axis xyz=\"{_vec(j.axis)}\"/>")
            effort = j.effort if np.isfinite(j.effort) else 1e6
            body.append(f"    <limit lower=\"{lim[0]:.17g}\" upper=\"{lim[1]:.17g}\" "
                        f"effort=\"{effort:.17g}\" velocity=\"100\"/>")
            if j.damping:
                body.append(f"    <dynamics damping=\"{j.damping:.17g}\"/>")
        body.append("  </joint>\n")
        parts.append("\n".join(body))
    parts.append("</robot>\n")
    return "".join(parts)
