"""Terrains a point contacts: flat ground, an inclined plane, piecewise-flat steps and gaps.

Each terrain gives, for a world point ``p`` (symbolic), the signed distance ``φ`` above it,
the unit normal ``n`` and the tangent directions (the columns of ``T``: 1 for planar
models, in the x–z plane; 2 for 3D models).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError


def _tangents(n: np.ndarray, planar: bool) -> np.ndarray:
    """Tangent basis of a surface normal: (n_z, 0, −n_x) in the plane; else two columns."""
    t1 = np.array([n[2], 0.0, -n[0]])
    t1 /= np.linalg.norm(t1)
    if planar:
        return t1.reshape(3, 1)
    return np.column_stack([t1, np.cross(n, t1)])


@dataclass(frozen=True)
class FlatTerrain:
    """Horizontal ground at ``height``."""

    height: float = 0.0

    def distance(self, p, planar: bool):
        """Signed distance of point p above the ground, the normal and the tangent basis."""
        n = np.array([0.0, 0.0, 1.0])
        return p[2] - self.height, n, _tangents(n, planar)

    def height_at(self, x: np.ndarray) -> np.ndarray:
        """Ground height under each x (for drawing)."""
        return np.full_like(np.asarray(x, float), self.height)


@dataclass(frozen=True)
class InclinedPlane:
    """A plane through ``(0, 0, height)`` descending along +x at ``angle`` (radians)."""

    angle: float
    height: float = 0.0

    def __post_init__(self):
        if not abs(self.angle) < np.pi / 2:
            raise ModelError(f"inclined plane: angle {self.angle} must be within ±π/2")

    def distance(self, p, planar: bool):
        """Signed distance of point p to the plane, its normal and tangent basis."""
        n = np.array([np.sin(self.angle), 0.0, np.cos(self.angle)])
        return ca.dot(ca.SX(n), p - ca.SX([0, 0, self.height])), n, _tangents(n, planar)

    def height_at(self, x: np.ndarray) -> np.ndarray:
        """Plane height under each x (for drawing)."""
        return self.height - np.tan(self.angle) * np.asarray(x, float)


@dataclass(frozen=True)
class PiecewiseFlat:
    """Flat segments ``(x_start, x_end, height)`` along x; outside them, a gap.

    φ is the height above the segment under the point (normal vertical); over a gap it
    is the height above ``gap_depth``. φ jumps at a step's edge, so an optimizer sees a
    discontinuity there: keep contact points off edges (e.g. with keyframes).
    """

    segments: tuple[tuple[float, float, float], ...]
    gap_depth: float = -10.0

    def __post_init__(self):
        last = -np.inf
        for k, (x0, x1, _h) in enumerate(sorted(self.segments)):
            if not x0 < x1:
                raise ModelError(f"terrain segment {k}: x_start {x0} must be below x_end {x1}")
            if x0 < last:
                raise ModelError(f"terrain segment {k} overlaps the previous one")
            last = x1

    def distance(self, p, planar: bool):
        """Height above the segment under p (gaps at ``gap_depth``), the normal and tangents.
        Height above the segment under p (gaps at ``gap_depth``), the normal and tangents."""
        h = ca.SX(self.gap_depth)
        for x0, x1, height in self.segments:
            inside = ca.logic_and(p[0] >= x0, p[0] < x1)
            h = ca.if_else(inside, height, h)
        n = np.array([0.0, 0.0, 1.0])
        return p[2] - h, n, _tangents(n, planar)

    def height_at(self, x: np.ndarray) -> np.ndarray:
        """Terrain height under each x (for drawing)."""
        x = np.asarray(x, float)
        h = np.full_like(x, self.gap_depth)
        for x0, x1, height in self.segments:
            h = np.where((x >= x0) & (x < x1), height, h)
        return h


def step_terrain(step_x: float, step_height: float, *, extent: float = 100.0) -> PiecewiseFlat:
    """Ground at 0 for x < step_x, at ``step_height`` beyond (the climbing step of 5.4.2)."""
    return PiecewiseFlat(((-extent, step_x, 0.0), (step_x, extent, step_height)))


Terrain = FlatTerrain | InclinedPlane | PiecewiseFlat
