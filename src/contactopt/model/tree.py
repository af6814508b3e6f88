"""Kinematic trees of rigid bodies: the immutable description a ContactSystem is built on.

A tree is a base (fixed, planar floating or 3D floating) and bodies, each attached to its
parent (another body or ``"world"``) by one joint: revolute, prismatic or fixed. Planar
models move in the world x–z plane, rotating about +y, with gravity along −z.

How nq ≠ nv is handled (thesis 3.1, "this may not always be the case (e.g. with the
quaternion formulation)"): a 3D floating base stores its orientation as a quaternion, so
``q`` has 7 base entries ``(x, y, z, qx, qy, qz, qw)`` and ``v`` has 6, the body-frame
linear and angular velocity (the convention of Pinocchio's free-flyer). ``q̇ = N(q) v``
is given by :meth:`ContactSystem.qdot`, and every Jacobian is taken with respect to
``v``. A planar floating base is three ordinary joints (x, z, pitch), so nq = nv there.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..errors import ModelError

WORLD = "world"


class JointType(Enum):
    """Kinds of joint: revolute, prismatic, fixed, and free (the 3D floating base)."""
    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"
    FIXED = "fixed"
    FREE = "free"  # the 3D floating base: 7 positions (quaternion), 6 velocities


class Base(Enum):
    """How the tree is attached to the world: fixed, planar (x, z, pitch) or floating 3D."""
    FIXED = "fixed"
    PLANAR = "planar"
    FLOATING = "3d"


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _axis(value, where: str) -> np.ndarray:
    if isinstance(value, str):
        if value.lstrip("-") not in _AXES:
            raise ModelError(f"{where}: axis {value!r} is not one of x, y, z, -x, -y, -z")
        a = np.array(_AXES[value.lstrip("-")]) * (-1.0 if value.startswith("-") else 1.0)
    else:
        a = np.asarray(value, dtype=float).reshape(-1)
    if a.size != 3 or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise ModelError(f"{where}: joint axis must be a nonzero 3-vector, got {value!r}")
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class Joint:
    """The joint that attaches a body to its parent.

    ``origin_xyz`` and ``origin_rotation`` place the joint frame in the parent's frame;
    the child's frame is the joint frame moved by the joint. ``stiffness`` and
    ``damping`` add a passive torque ``-k (q - rest) - b v`` (it enters C of (3.1)).
    ``gear`` is the actuator's transmission: 0 for a passive joint.
    """

    name: str
    kind: JointType
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    origin_xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    origin_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    lower: float = -np.inf
    upper: float = np.inf
    effort: float = np.inf
    damping: float = 0.0
    stiffness: float = 0.0
    rest: float = 0.0
    gear: float = 0.0

    @property
    def nq(self) -> int:
        """Configuration coordinates of this joint (7 for free, 0 for fixed, else 1)."""
        return {JointType.FIXED: 0, JointType.FREE: 7}.get(self.kind, 1)

    @property
    def nv(self) -> int:
        """Velocity coordinates of this joint (6 for free, 0 for fixed, else 1)."""
        return {JointType.FIXED: 0, JointType.FREE: 6}.get(self.kind, 1)


def revolute(name: str, axis="y", *, xyz=(0, 0, 0), rotation=None, **kw) -> Joint:
    """A revolute joint about ``axis`` (a letter, or a 3-vector in the joint frame)."""
    return _joint(name, JointType.REVOLUTE, axis, xyz, rotation, kw)


def prismatic(name: str, axis="x", *, xyz=(0, 0, 0), rotation=None, **kw) -> Joint:
    """A prismatic joint along ``axis``."""
    return _joint(name, JointType.PRISMATIC, axis, xyz, rotation, kw)


def fixed(name: str, *, xyz=(0, 0, 0), rotation=None) -> Joint:
    """A rigid attachment (no degree of freedom)."""
    return _joint(name, JointType.FIXED, "z", xyz, rotation, {})


def _joint(name, kind, axis, xyz, rotation, kw) -> Joint:
    where = f"joint {name!r}"
    xyz = np.asarray(xyz, dtype=float).reshape(-1)
    if xyz.size != 3 or not np.all(np.isfinite(xyz)):
        raise ModelError(f"{where}: origin must be a finite 3-vector, got {xyz!r}")
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
        raise ModelError(f"{where}: origin rotation must be a 3×3 rotation matrix")
    joint = Joint(name=name, kind=kind, axis=_axis(axis, where), origin_xyz=xyz,
                  origin_rotation=R, **kw)
    if joint.lower > joint.upper:
        raise ModelError(f"{where}: lower limit {joint.lower} exceeds upper {joint.upper}")
    if joint.damping < 0 or joint.stiffness < 0:
        raise ModelError(f"{where}: damping and stiffness must be nonnegative")
    return joint


@dataclass(frozen=True)
class Body:
    """A rigid body: mass, centre of mass (body frame) and rotational inertia about it.

    ``shape`` is for drawing only: ``("segment", (x0, y0, z0), (x1, y1, z1))``,
    ``("box", size)``, ``("circle", radius)`` or ``("ellipse", a, b)`` in the body frame.
    """

    name: str
    parent: str
    joint: Joint
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    shapes: tuple = ()


def _inertia_matrix(value, where: str) -> np.ndarray:
    I = np.asarray(value, dtype=float)
    if I.ndim == 0:  # planar: a scalar is the inertia about y; keep the others positive
        I = np.diag([float(I), float(I), float(I)])
    elif I.shape == (3,):
        I = np.diag(I)
    if I.shape != (3, 3) or not np.all(np.isfinite(I)):
        raise ModelError(f"{where}: inertia must be a scalar, 3 diagonal entries or 3×3")
    if not np.allclose(I, I.T, atol=1e-12):
        raise ModelError(f"{where}: inertia matrix is not symmetric")
    if np.linalg.eigvalsh(I).min() < -1e-12:
        raise ModelError(f"{where}: inertia matrix is not positive semidefinite")
    return I


class KinematicTree:
    """A builder: add bodies parent-first, then hand the tree to :class:`ContactSystem`.

    >>> tree = KinematicTree(base="fixed")
    >>> tree.add_body("link", parent="world", joint=revolute("q1", "y"),
    ...               mass=1.0, com=(0, 0, -0.5), inertia=0.1)
    """

    def __init__(self, base: Base | str = Base.FIXED, *, gravity: float = 9.81,
                 name: str = "robot"):
        try:
            self.base = Base(base)
        except ValueError:
            raise ModelError(f"base {base!r} is not one of 'fixed', 'planar', '3d'") from None
        self.gravity = float(gravity)
        self.name = name
        self.bodies: list[Body] = []
        self._root_done = self.base is Base.FIXED

    def body_names(self) -> list[str]:
        """Body names in tree order."""
        return [b.name for b in self.bodies]

    def add_body(self, name: str, *, parent: str, joint: Joint, mass: float,
                 com=(0.0, 0.0, 0.0), inertia=0.0, shapes=()) -> Body:
        """Attach a body; the first body of a floating tree is the floating base itself."""
        where = f"body {name!r}"
        if not isinstance(name, str) or not name or name == WORLD:
            raise ModelError(f"{where}: a body needs a nonempty name other than 'world'")
        if name in self.body_names():
            raise ModelError(f"{where}: a body of this name exists already")
        if parent != WORLD and parent not in self.body_names():
            raise ModelError(f"{where}: parent {parent!r} does not exist (add parents first; "
                             "a parent added later would form a cycle)")
        if not np.isfinite(mass) or mass < 0:
            raise ModelError(f"{where}: mass must be nonnegative and finite, got {mass}")
        com = np.asarray(com, dtype=float).reshape(-1)
        if com.size != 3:
            raise ModelError(f"{where}: centre of mass must be a 3-vector")
        if joint.kind is JointType.FREE:
            raise ModelError(f"{where}: free joints come only from base='3d'")
        if joint.name in {b.joint.name for b in self.bodies}:
            raise ModelError(f"{where}: joint name {joint.name!r} is used already")
        body = Body(name, parent, joint, float(mass), com, _inertia_matrix(inertia, where),
                    tuple(shapes))
        self.bodies.append(body)
        return body

    def add_floating_base(self, name: str, *, mass: float, com=(0.0, 0.0, 0.0),
                          inertia=0.0, shapes=()) -> Body:
        """The floating base body: planar (x, z, pitch) or 3D (position + quaternion)."""
        if self.base is Base.FIXED:
            raise ModelError(f"body {name!r}: a fixed-base tree has no floating base")
        if self.bodies:
            raise ModelError(f"body {name!r}: the floating base must be the first body")
        if not np.isfinite(mass) or mass <= 0:
            raise ModelError(f"body {name!r}: a floating base needs a positive mass")
        if self.base is Base.FLOATING:
            joint = Joint(name=f"{name}_free", kind=JointType.FREE)
            body = Body(name, WORLD, joint, float(mass), np.asarray(com, float),
                        _inertia_matrix(inertia, f"body {name!r}"), tuple(shapes))
            self.bodies.append(body)
            return body
        # planar: x and z slides on massless carriers, then pitch about y
        self.add_body(f"{name}_x", parent=WORLD, joint=prismatic(f"{name}_x", "x"), mass=0.0)
        self.add_body(f"{name}_z", parent=f"{name}_x", joint=prismatic(f"{name}_z", "z"),
                      mass=0.0)
        return self.add_body(name, parent=f"{name}_z", joint=revolute(f"{name}_pitch", "y"),
                             mass=mass, com=com, inertia=inertia, shapes=shapes)

    def validate(self) -> None:
        """Raise ModelError unless the tree can have a positive definite mass matrix."""
        if not self.bodies:
            raise ModelError(f"model {self.name!r} has no bodies")
        if self.base is not Base.FIXED and not (
                self.bodies[0].joint.kind is JointType.FREE or
                self.bodies[0].name.endswith("_x")):
            raise ModelError(f"model {self.name!r}: call add_floating_base first")
        if not any(b.joint.nv for b in self.bodies):
            raise ModelError(f"model {self.name!r} has no degrees of freedom (every joint "
                             "is fixed)")
        # every moving joint must carry some inertia downstream of it
        children: dict[str, list[Body]] = {}
        for b in self.bodies:
            children.setdefault(b.parent, []).append(b)

        def carries_mass(body: Body) -> bool:
            return body.mass > 0 or any(carries_mass(c) for c in children.get(body.name, []))

        for b in self.bodies:
            if b.joint.nv and not carries_mass(b):
                raise ModelError(f"joint {b.joint.name!r}: no mass moves with it, so the "
                                 "mass matrix would be singular; give body "
                                 f"{b.name!r} or a descendant a positive mass")
