"""Differentiable distance from a point to an ellipse (the finger–ellipse contact of 4.2.1).

The closest point on the ellipse ``x²/a² + z²/b² = 1`` is ``e(t) = (a cos t, b sin t)`` at
the root of ``f(t) = (p − e(t))·e'(t)``. Newton's method from the angle of the scaled
point is unrolled a fixed number of times, so the result is an ordinary CasADi expression
with exact derivatives of the unrolled map; at convergence these equal the derivatives of
the true distance (the envelope theorem), which the tests check against finite
differences.
"""
from __future__ import annotations

import casadi as ca

NEWTON_STEPS = 8


def ellipse_closest_point(px, pz, a: float, b: float, steps: int = NEWTON_STEPS):
    """Closest point parameter t, the point e(t), and the signed distance and unit normal.

    Returns ``(phi, ex, ez, nx, nz)``: φ > 0 outside, < 0 inside.
    """
    t = ca.atan2(a * pz, b * px)
    d = a * a - b * b
    for _ in range(steps):
        s, c = ca.sin(t), ca.cos(t)
        f = d * s * c - a * px * s + b * pz * c
        df = d * (c * c - s * s) - a * px * c - b * pz * s
        t = t - f / df
    s, c = ca.sin(t), ca.cos(t)
    ex, ez = a * c, b * s
    nx, nz = b * c, a * s
    norm = ca.sqrt(nx * nx + nz * nz)
    nx, nz = nx / norm, nz / norm
    phi = (px - ex) * nx + (pz - ez) * nz
    return phi, ex, ez, nx, nz
