"""Areas of basins on a 2-D slice of state space, row by row and exactly per row.

A slice fixes every state but two (``axes``) and covers a box. For each row (a value of
the second axis) the set {x : V(x, row) < level} (or ≥) is a union of intervals found
from the real roots of a univariate polynomial, so the area is exact up to the row
quadrature (midpoint rule, smooth integrand). Unions of basins (the N-step basin is the
union of the stepping set and the (N−1)-step basin) are unions of intervals per row.

:func:`boundary_gap` is the largest distance along the first axis between the boundary
of one set and that of a reference (e.g. the exact LIPM region), over the rows.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ...sos import Poly
from .basin import Basin

Intervals = list  # list of (lo, hi)


@dataclass(frozen=True)
class Slice:
    """A 2-D slice: ``axes`` (two state indices), their box, the fixed other states."""

    axes: tuple
    lower: tuple
    upper: tuple
    fixed: dict = field(default_factory=dict)   # state index -> physical value
    rows: int = 1500

    def row_values(self) -> np.ndarray:
        """Centres of the slice's rows along its second axis."""
        lo, hi = self.lower[1], self.upper[1]
        h = (hi - lo) / self.rows
        return lo + h * (np.arange(self.rows) + 0.5)

    @property
    def row_height(self) -> float:
        """Height of one row of the slice's grid."""
        return (self.upper[1] - self.lower[1]) / self.rows

    def points(self, a, b, n_states: int) -> np.ndarray:
        """Physical states with the slice coordinates (a, b) and the fixed values."""
        a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
        x = np.zeros((a.size, n_states))
        for k, v in self.fixed.items():
            x[:, k] = v
        x[:, self.axes[0]] = a.ravel()
        x[:, self.axes[1]] = b.ravel()
        return x


def _row_coefficients(poly: Poly, basin: Basin, sl: Slice, rows: np.ndarray) -> np.ndarray:
    """Per row, the coefficients (highest power first, level subtracted) of the univariate
    polynomial in the first axis (normalized) that ``poly`` becomes on that row: one
    vectorized evaluation of every monomial's other factors over all rows."""
    i, j = sl.axes
    sc, names = basin.scale, basin.states
    p = poly.with_vars(tuple(names))          # the states only (t already substituted)
    exps, const = p.exps, np.asarray(p.const, dtype=float)
    factor = np.ones((rows.size, const.size)) * const[None, :]
    for k, v in sl.fixed.items():
        factor *= (v / sc[k]) ** exps[None, :, k]
    factor *= (rows[:, None] / sc[j]) ** exps[None, :, j]
    deg = int(exps[:, i].max()) if const.size else 0
    coeffs = np.zeros((rows.size, deg + 1))
    np.add.at(coeffs.T, deg - exps[:, i], factor.T)
    coeffs[:, -1] -= basin.level - basin.tolerance     # outer: V ≥ −δ (Basin.tolerance)
    return coeffs


def _row_intervals(coeffs: np.ndarray, basin: Basin, sl: Slice) -> Intervals:
    """Intervals of the first axis (physical) where the row with univariate polynomial
    ``coeffs`` (:func:`_row_coefficients`) belongs to ``basin``."""
    i = sl.axes[0]
    sc = basin.scale
    lo, hi = sl.lower[0] / sc[i], sl.upper[0] / sc[i]
    cuts = [lo, hi]
    if coeffs.size > 1 and np.any(coeffs[:-1]):
        roots = np.roots(np.trim_zeros(coeffs, "f"))
        cuts += [r.real for r in roots if abs(r.imag) < 1e-9 and lo < r.real < hi]
    cuts = np.sort(np.asarray(cuts))
    mids = 0.5 * (cuts[:-1] + cuts[1:])
    vals = np.polyval(coeffs, mids)
    inside = vals < 0 if basin.kind == "inner" else vals >= 0
    return [(a * sc[i], b * sc[i]) for a, b, ok in zip(cuts[:-1], cuts[1:], inside) if ok]


def _ball_clip(basin: Basin, sl: Slice, row: float, iv: Intervals) -> Intervals:
    if basin.kind != "outer":
        return iv
    i, j = sl.axes
    sc = basin.scale
    rest = sum((v / sc[k]) ** 2 for k, v in sl.fixed.items()) + (row / sc[j]) ** 2
    half = basin.radius ** 2 - rest
    if half <= 0:
        return []
    w = np.sqrt(half) * sc[i]
    return [(max(a, -w), min(b, w)) for a, b in iv if min(b, w) > max(a, -w)]


def union(*sets: Intervals) -> Intervals:
    """Union of sets of intervals, as sorted disjoint intervals."""
    pieces = sorted(p for s in sets for p in s)
    out: list = []
    for a, b in pieces:
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def measure(iv: Intervals) -> float:
    """Total length of disjoint intervals."""
    return float(sum(b - a for a, b in iv))


def basin_rows(basins: Sequence[Basin], sl: Slice) -> list:
    """Per row, the union of the basins' intervals (the union of several basins)."""
    values = sl.row_values()
    coeffs = [_row_coefficients(b.at_start(), b, sl, values) for b in basins]
    out = []
    for r, row in enumerate(values):
        sets = [_ball_clip(b, sl, row, _row_intervals(c[r], b, sl))
                for b, c in zip(basins, coeffs)]
        out.append(union(*sets))
    return out


def reference_rows(interval: Callable[[float], Intervals], sl: Slice) -> list:
    """Per row, the intervals of a reference region given as row -> intervals."""
    lo, hi = sl.lower[0], sl.upper[0]
    rows = []
    for row in sl.row_values():
        iv = [(max(a, lo), min(b, hi)) for a, b in interval(row)]
        rows.append([p for p in iv if p[1] > p[0]])
    return rows


def area(rows: list, sl: Slice) -> float:
    """Area of a region given as intervals per row of the slice."""
    return float(sum(measure(r) for r in rows) * sl.row_height)


def boundary_gap(rows: list, reference: list) -> float:
    """Largest distance (first axis) between corresponding interval ends of two row sets;
    rows where one set is empty and the other is not count their full width."""
    gap = 0.0
    for a, b in zip(rows, reference):
        if not a and not b:
            continue
        if not a or not b:
            gap = max(gap, measure(a or b))
            continue
        ends_a = np.array([p for iv in a for p in iv])
        ends_b = np.array([p for iv in b for p in iv])
        d1 = np.max(np.min(np.abs(ends_a[:, None] - ends_b[None, :]), axis=1))
        d2 = np.max(np.min(np.abs(ends_b[:, None] - ends_a[None, :]), axis=1))
        gap = max(gap, float(d1), float(d2))
    return gap
