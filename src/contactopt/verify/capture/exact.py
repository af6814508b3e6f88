"""The LIPM's exact N-step capture regions in closed form (Koolen et al. 2012; MODELS.md).

With ω = √(g/z̄), a state is N-step capturable iff its instantaneous capture point
x + ẋ/ω lies within d_N of the stance foot, with d_0 = r_foot and
d_N = (r_step + d_{N−1} − r_foot) e^{−ωT} + r_foot: the capture point diverges from the
centre of pressure as e^{ωt}, the best policy holds the CoP at the foot's edge for the
step time T and then steps as far as r_step.
"""
from __future__ import annotations

import math


def capture_distances(params, steps: int) -> list[float]:
    """[d_0, …, d_steps] for LIPM parameters ``params``."""
    w = math.sqrt(params.gravity / params.height)
    d = [params.r_foot]
    for _ in range(steps):
        d.append((params.r_step + d[-1] - params.r_foot) * math.exp(-w * params.period)
                 + params.r_foot)
    return d


def exact_row(params, steps: int):
    """Row function for :func:`~.slices.reference_rows`: at velocity ẋ, the positions x
    with |x + ẋ/ω| ≤ d_N."""
    w = math.sqrt(params.gravity / params.height)
    d = capture_distances(params, steps)[-1]

    def row(xd: float):
        return [(-d - xd / w, d - xd / w)]

    return row


def exact_area(params, steps: int, x_max: float = 1.0, xd_max: float = 3.0) -> float:
    """Area of {|x + ẋ/ω| ≤ d_N} within |x| ≤ x_max, |ẋ| ≤ xd_max, in closed form
    (the integral over ẋ of a clipped interval length, piecewise linear: Simpson per
    piece is exact)."""
    w = math.sqrt(params.gravity / params.height)
    d = capture_distances(params, steps)[-1]

    def width(v):
        lo, hi = max(-d - v / w, -x_max), min(d - v / w, x_max)
        return max(hi - lo, 0.0)

    knots = sorted({-xd_max, xd_max} | {k for k in (w * (d - x_max), w * (d + x_max),
                                                    w * (-d - x_max), w * (-d + x_max))
                                        if -xd_max < k < xd_max})
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:]):
        total += (b - a) / 6.0 * (width(a) + 4 * width(0.5 * (a + b)) + width(b))
    return total
