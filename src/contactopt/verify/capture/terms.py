"""Polynomial building blocks shared by the inner and outer programs of 7.3.

Lie derivatives along f and the input columns g_i, the ball R² − zᵀz of 7.3.1.1, the time
interval Tt − t², the safe set −ζ_i ≥ 0, integrals over ellipsoids (the volume proxy of
(I) and (O1)), compositions with the reset map, and coefficient vectors on fixed bases
(the state that the bilinear alternation checkpoints).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ...sos import Poly, variable
from ...sos.monomials import monomial_basis, row_lookup, unique_rows
from .model import STEP_VAR, TIME_VAR, CaptureModel


def ball(vars: Sequence[str], radius: float, over: Sequence[str] | None = None) -> Poly:
    """R² − Σ v² over ``vars`` (written over ``over``)."""
    over = tuple(over or vars)
    total = Poly.constant(float(radius) ** 2, over)
    for v in vars:
        total = total - variable(v, over) ** 2
    return total


def time_interval(period: float, over: Sequence[str]) -> Poly:
    """T t − t², nonnegative on [0, T]."""
    t = variable(TIME_VAR, tuple(over))
    return float(period) * t - t * t


def lie(V: Poly, field: Sequence[Poly], states: Sequence[str]) -> Poly:
    """∂V/∂x · field."""
    total = Poly.constant(0.0, V.vars)
    for v, fi in zip(states, field):
        total = total + V.diff(v) * fi
    return total


def reset_composition(V: Poly, model: CaptureModel) -> Poly:
    """V(r(x, s, Λ)) over the states and (s, Λ): the goal linkage of (7.7) and (7.8)."""
    xs = model.states
    full = model.reset[0].vars
    Vx = V.with_vars(xs)
    tmp = {v: variable("__" + v, tuple("__" + w for w in xs)) for v in xs}
    renamed = Vx.subs(tmp)
    out = renamed.subs({"__" + v: r for v, r in zip(xs, model.reset)})
    keep = tuple(v for v in full if v in out.vars and out.degree_in(v) > 0)
    order = tuple(xs) + tuple(v for v in full if v not in xs and v in keep)
    return out.with_vars(order)


def ellipsoid_integral(V: Poly, states: Sequence[str], frame: np.ndarray | None,
                       radius: float) -> Poly:
    """∫ V over {M ζ : ‖ζ‖ ≤ 1} (M = ``frame``), or over B_R when ``frame`` is None.

    Linear in the coefficients of V; V may have decision-variable coefficients."""
    states = tuple(states)
    Vx = V.with_vars(states)
    if frame is None:
        return Vx.integrate_ball(radius)
    M = np.asarray(frame, dtype=float)
    zeta = tuple("__e" + str(k) for k in range(len(states)))
    sub = {}
    for i, v in enumerate(states):
        row = Poly.constant(0.0, zeta)
        for k, name in enumerate(zeta):
            if M[i, k] != 0.0:
                row = row + float(M[i, k]) * variable(name, zeta)
        sub[v] = row
    tmp = {v: variable("__x" + v, tuple("__x" + w for w in states)) for v in states}
    mapped = Vx.subs(tmp).subs({"__x" + v: sub[v] for v in states})
    return mapped.with_vars(zeta).integrate_ball(1.0) * abs(float(np.linalg.det(M)))


def tv_basis(n: int, x_degree: int, t_degree: int, x_min: int = 0) -> np.ndarray:
    """Monomials z^α t^k with x_min ≤ |α| ≤ x_degree and k ≤ t_degree (columns: z then t):
    "quadratic in both state and time (with quartic cross terms)" of 7.3.1.3."""
    zb = monomial_basis(n, x_degree, x_min)
    rows = [np.hstack([zb, np.full((zb.shape[0], 1), k, dtype=np.int64)])
            for k in range(t_degree + 1)]
    return np.vstack(rows)


def coefficients_on(p: Poly, basis: np.ndarray) -> np.ndarray:
    """The coefficients of the numeric polynomial ``p`` on the monomial ``basis`` (rows of
    exponents over p.vars); raises when p has a monomial outside the basis."""
    table, inverse = unique_rows(np.asarray(basis, dtype=np.int64))
    out_sorted = np.zeros(table.shape[0])
    pos = row_lookup(table, p.exps)
    if np.any(pos < 0):
        extra = p.exps[pos < 0][0]
        raise ValueError(f"monomial {extra.tolist()} is not in the basis")
    out_sorted[pos] = p.const
    return out_sorted[inverse]


def on_basis(vars: Sequence[str], basis: np.ndarray, coeffs) -> Poly:
    """The polynomial with the given coefficients on a monomial basis (rows of exponents)."""
    return Poly(tuple(vars), np.asarray(basis, dtype=np.int64), np.asarray(coeffs, dtype=float))


def safe_set(model: CaptureModel, over: Sequence[str]) -> list[Poly]:
    """−ζ_i ≥ 0: the complements of the unsafe sets, written over ``over``."""
    return [(-z).with_vars(tuple(over)) for z in model.unsafe]


def step_vars(model: CaptureModel) -> tuple:
    """The reset map's step-location variables (those that are not states)."""
    return tuple(v for v in model.reset[0].vars if v not in model.states)


__all__ = ["ball", "time_interval", "lie", "reset_composition", "ellipsoid_integral",
           "tv_basis", "coefficients_on", "on_basis", "safe_set", "step_vars", "STEP_VAR"]
