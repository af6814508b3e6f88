"""Hermite–Simpson direct collocation (thesis 3.3.1, (3.14)–(3.17)).

Between knots k and k+1 a cubic Hermite spline matches the states and their derivatives
(3.14)–(3.15); its midpoint, the collocation point, is

    x_c = ½ (x_k + x_{k+1}) + h/8 (ẋ_k − ẋ_{k+1}),
    ẋ_c = 3/(2h) (x_{k+1} − x_k) − ¼ (ẋ_k + ẋ_{k+1}),

and the defect (3.16) asks ẋ_c to equal the dynamics at x_c with the first-order-hold input
u_c = ½ (u_k + u_{k+1}). The formulas here work on CasADi symbols and on NumPy arrays
alike; :func:`hermite` evaluates the spline anywhere in the interval (the result's cubic
interpolation for tracking).

:class:`DirectCollocation` is the smooth case of :class:`~contactopt.trajopt.dircon.
DirconProblem`: one mode, no active constraints, so no forces and no velocity
corrections — exactly (3.17) (a test checks the reduction). A system with loop closures
is refused here: use DIRCON, which holds the manifold (5.3)–(5.4).
"""
from __future__ import annotations

import numpy as np

from ..errors import ModelError


def collocation_point(x0, x1, xd0, xd1, h):
    """(x_c, ẋ_c) of the Hermite spline between two knots, as in 3.3.1."""
    xc = 0.5 * (x0 + x1) + h / 8.0 * (xd0 - xd1)
    xdc = 1.5 / h * (x1 - x0) - 0.25 * (xd0 + xd1)
    return xc, xdc


def hermite(s, x0, x1, xd0, xd1, h):
    """The cubic Hermite spline (3.14)–(3.15) at normalized time s ∈ [0, 1] (NumPy);
    returns (x, ẋ). ``s`` may be an array: the result then has one row per s."""
    s = np.atleast_1d(np.asarray(s, float))[:, None]
    h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
    h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
    x = h00 * x0 + h10 * h * xd0 + h01 * x1 + h11 * h * xd1
    d00, d10 = 6 * s ** 2 - 6 * s, 3 * s ** 2 - 4 * s + 1
    d01, d11 = -6 * s ** 2 + 6 * s, 3 * s ** 2 - 2 * s
    xd = (d00 * x0 + d01 * x1) / h + d10 * xd0 + d11 * xd1
    return x, xd


class DirectCollocation:
    """Direct collocation (3.17) of a smooth ``system`` on ``n_knots`` knots.

    ``duration`` is the final time T (fixed) or (lo, hi) bounds (free final time, one
    uniform step h = T/(N−1)). Every method of the underlying
    :class:`~contactopt.trajopt.dircon.DirconProblem` is available through attribute
    access (``set_initial_state``, ``add_running_cost``, ``program``, ``solve``, …).
    """

    def __init__(self, system, n_knots: int, *, duration=1.0, name: str = "collocation"):
        from .dircon import DirconProblem, Mode

        if system.n_bilateral:
            raise ModelError(f"model {system.name!r} has loop closures "
                             f"({', '.join(b.name for b in system.bilateral)}); plain "
                             f"collocation would drift off them: use DirconProblem")
        self.problem = DirconProblem(system, [Mode(name, (), n_knots, duration)],
                                     guards=False)

    def __getattr__(self, name):
        if name == "problem":
            raise AttributeError(name)
        return getattr(self.problem, name)
