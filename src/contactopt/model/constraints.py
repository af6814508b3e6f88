"""Unilateral and bilateral constraints, all behind one interface.

A unilateral constraint gives the gap φ(q) ≥ 0 with its normal row J_N = ∂φ/∂q (taken with
respect to v), tangent rows J_T (0 for joint limits, 1 planar, 2 in 3D) and a friction
coefficient μ (3.1). A bilateral constraint gives φ(q) = 0 with its Jacobian J. Each
evaluates itself against a :class:`KinematicContext`, which knows the bodies' symbolic
poses and the Jacobian of any point moving with a body; the ContactSystem then stacks
them and builds J̇v by differentiation.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import casadi as ca
import numpy as np

from ..errors import ModelError
from .geometry import ellipse_closest_point
from .terrain import FlatTerrain, Terrain
from .tree import WORLD


class KinematicContext(Protocol):
    """What a constraint may ask of the model while building its rows: body poses, point
    Jacobians with respect to v, and joint coordinates (all CasADi SX)."""
    planar: bool
    nv: int

    def body_index(self, name: str, where: str) -> int:
        """Index of body ``name`` in the tree; ``where`` names the asker in errors."""
    def pose(self, body: str, where: str) -> tuple:
        """World rotation and position ``(R, p)`` of ``body``'s frame."""
    def point_jacobian(self, body: str, world_point) -> ca.SX:
        """Jacobian (3 x nv) of a world point moving with ``body``."""
    def joint_coordinate(self, joint: str, where: str) -> tuple:
        """Position and velocity indices ``(q index, v index)`` of a one-degree-of-freedom
        joint."""


@dataclass(frozen=True)
class UnilateralRows:
    phi: ca.SX          # scalar gap
    J_n: ca.SX          # 1 × nv
    J_t: ca.SX          # k × nv, k = 0, 1 or 2
    mu: float


def _where(constraint) -> str:
    kind = "loop closure" if isinstance(constraint, LoopClosure) else "contact"
    return f"{kind} {constraint.name!r}"


def _vec3(value, where):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != 3:
        raise ModelError(f"{where}: expected a 3-vector, got {value!r}")
    return arr


@dataclass(frozen=True)
class PointContact:
    """A point (or a sphere of ``radius``) on ``body`` against the terrain."""

    name: str
    body: str
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mu: float = 1.0
    terrain: Terrain = field(default_factory=FlatTerrain)
    radius: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "point", _vec3(self.point, f"contact {self.name!r}"))
        if self.mu < 0:
            raise ModelError(f"contact {self.name!r}: friction coefficient must be ≥ 0")

    def rows(self, ctx: KinematicContext) -> UnilateralRows:
        """φ (signed distance of the contact sphere to the terrain), J_N, J_T and J̇v for
        (3.3)–(3.5)."""
        R, p = ctx.pose(self.body, _where(self))
        center = p + ca.mtimes(R, ca.SX(self.point))
        phi, n, T = self.terrain.distance(center, ctx.planar)
        surface = center - self.radius * ca.SX(n)
        J = ctx.point_jacobian(self.body, surface)
        return UnilateralRows(phi - self.radius, ca.mtimes(ca.SX(n).T, J),
                              ca.mtimes(ca.SX(T).T, J), self.mu)


@dataclass(frozen=True)
class Ellipse:
    """An ellipse in a body's x–z plane: semi-axes ``a`` (local x) and ``b`` (local z)."""

    a: float
    b: float
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        if not (self.a > 0 and self.b > 0):
            raise ModelError(f"ellipse: semi-axes must be positive, got a={self.a}, b={self.b}")


@dataclass(frozen=True)
class ShapeContact:
    """A point (or capsule end of ``radius``) on ``body`` against a convex shape on
    ``shape_body`` (planar models): the finger–ellipse contact of 4.2.1."""

    name: str
    body: str
    point: np.ndarray
    shape_body: str
    shape: Ellipse
    mu: float = 1.0
    radius: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "point", _vec3(self.point, f"contact {self.name!r}"))

    def rows(self, ctx: KinematicContext) -> UnilateralRows:
        """φ, J_N, J_T, J̇v of a point or capsule against an ellipse on another body (planar
        only)."""
        if not ctx.planar:
            raise ModelError(f"contact {self.name!r}: ellipse contacts need a planar model")
        R_a, p_a = ctx.pose(self.body, _where(self))
        R_b, p_b = ctx.pose(self.shape_body, _where(self))
        tip = p_a + ca.mtimes(R_a, ca.SX(self.point))
        local = ca.mtimes(R_b.T, tip - p_b) - ca.SX(self.shape.center)
        phi, ex, ez, nx, nz = ellipse_closest_point(local[0], local[2], self.shape.a,
                                                    self.shape.b)
        n = ca.mtimes(R_b, ca.vertcat(nx, 0, nz))
        t = ca.vertcat(n[2], 0, -n[0])
        foot = p_b + ca.mtimes(R_b, ca.SX(self.shape.center) + ca.vertcat(ex, 0, ez))
        J_rel = (ctx.point_jacobian(self.body, tip - self.radius * n)
                 - ctx.point_jacobian(self.shape_body, foot))
        return UnilateralRows(phi - self.radius, ca.mtimes(n.T, J_rel), ca.mtimes(t.T, J_rel),
                              self.mu)


@dataclass(frozen=True)
class JointLimit:
    """``lower ≤ q_j`` or ``q_j ≤ upper`` as a frictionless unilateral constraint (4.7)."""

    name: str
    joint: str
    bound: float
    upper: bool

    @property
    def mu(self) -> float:
        """Joint limits are frictionless: μ = 0."""
        return 0.0

    def rows(self, ctx: KinematicContext) -> UnilateralRows:
        """φ = ±(q_j − bound) ≥ 0 with its constant Jacobian (4.7)."""
        qj, vj = ctx.joint_coordinate(self.joint, f"joint limit {self.name!r}")
        sign = -1.0 if self.upper else 1.0
        J = ca.SX(1, ctx.nv)
        J[0, vj] = sign
        return UnilateralRows(sign * (qj - self.bound), J, ca.SX(0, ctx.nv), 0.0)


_AXIS_ROW = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class LoopClosure:
    """A point of ``body`` held at a point of ``other`` (a body or ``"world"``) along the
    given world axes: a four-bar's closing joint, or a point pinned to a wall (5.1)."""

    name: str
    body: str
    point: np.ndarray
    other: str = WORLD
    other_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axes: tuple[str, ...] = ("x", "z")

    def __post_init__(self):
        object.__setattr__(self, "point", _vec3(self.point, f"loop closure {self.name!r}"))
        object.__setattr__(self, "other_point",
                           _vec3(self.other_point, f"loop closure {self.name!r}"))
        bad = [a for a in self.axes if a not in _AXIS_ROW]
        if bad or not self.axes:
            raise ModelError(f"loop closure {self.name!r}: axes must be among x, y, z")

    def rows(self, ctx: KinematicContext):
        """Bilateral rows: the two points' separation along the constrained axes, its Jacobian
        and J̇v."""
        R, p = ctx.pose(self.body, _where(self))
        pa = p + ca.mtimes(R, ca.SX(self.point))
        J = ctx.point_jacobian(self.body, pa)
        if self.other == WORLD:
            pb = ca.SX(self.other_point)
        else:
            R_o, p_o = ctx.pose(self.other, _where(self))
            pb = p_o + ca.mtimes(R_o, ca.SX(self.other_point))
            J = J - ctx.point_jacobian(self.other, pb)
        rows = [_AXIS_ROW[a] for a in self.axes]
        gap = pa - pb
        return ca.vertcat(*[gap[r] for r in rows]), ca.vertcat(*[J[r, :] for r in rows])


Unilateral = PointContact | ShapeContact | JointLimit
Bilateral = LoopClosure


def friction_basis_2d(d: int) -> np.ndarray:
    """Directions (cos 2πj/d, sin 2πj/d) of the polyhedral friction cone (4.18), 2 × d."""
    if d < 3:
        raise ModelError(f"a polyhedral friction cone needs at least 3 directions, got {d}")
    angles = 2 * np.pi * np.arange(d) / d
    return np.vstack([np.cos(angles), np.sin(angles)])
