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
from ...sos.handles import SosKind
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


def checked_sos_poly(prog, vars: Sequence[str], half: np.ndarray, name: str,
                     kind: SosKind = SosKind.SOS, slack: Poly | None = None) -> Poly:
    """An S-procedure multiplier σ = m(x)ᵀ Q m(x) (3.25)–(3.26) with m(x) = ``half`` (rows
    of exponents), made as a free polynomial tied to its Gram matrix by an SOS constraint
    of the program, so that the certificate's independent check (``SosResult.check``)
    recomputes Q ⪰ 0 and the identity — also after saving and loading. Unlike the
    engine's ``new_sos_poly`` (whose Gram blocks ``check()`` also covers) it takes a
    ``slack``: the engine's ``slack=`` of that constraint (e.g. a fixed back-off −ε,
    Q − εI ⪰ 0), which the certificates' last attempts need."""
    half = np.asarray(half, dtype=np.int64).reshape(-1, len(tuple(vars)))
    pair = unique_rows((half[:, None, :] + half[None, :, :]).reshape(-1, half.shape[1]))[0]
    sigma = prog.new_free_poly(tuple(vars), 0, basis=pair, name=name)
    prog.add_sos(sigma, basis=half, kind=kind, slack=slack, name=name + ".gram")
    return sigma


def multiplier(prog, vars: Sequence[str], degree: int, name: str, checked: bool,
               kind: SosKind = SosKind.SOS) -> Poly:
    """An SOS multiplier of even ``degree`` over ``vars``: :func:`checked_sos_poly` in a
    certificate (``checked``), the engine's ``new_sos_poly`` in the intermediate solves of
    an alternation (only the final certificate is trusted; those solves keep the
    numerics the alternations were tuned with)."""
    if checked:
        return checked_sos_poly(prog, vars, monomial_basis(len(tuple(vars)), degree // 2),
                                name, kind)
    sigma, _ = prog.new_sos_poly(tuple(vars), degree, kind=kind, name=name)
    return sigma


def checked_nonnegative_on(prog, p: Poly, *, ineqs: Sequence = (), eqs: Sequence = (),
                           slack: Poly | None = None, kind: SosKind = SosKind.SOS,
                           name: str):
    """p ≥ 0 on {g_i ≥ 0, h_j = 0} by the S-procedure (3.22)–(3.24), as the engine's
    ``add_nonnegative_on`` (same default multiplier degrees: deg p − deg g_i, rounded up
    to even, and deg p − deg h_j) but with every σ_i from :func:`checked_sos_poly`, so the
    saved certificate re-checks each σ_i ⪰ 0. ``slack`` applies to the SOS part and to
    every σ_i. Registered as a claim (sampled by the check)."""
    from ...sos.handles import NonnegativeOn
    from ...sos.polynomial import as_poly

    p = as_poly(p)
    ineqs, eqs = [as_poly(g) for g in ineqs], [as_poly(h) for h in eqs]
    vars = tuple(dict.fromkeys(p.vars + tuple(v for g in ineqs + eqs for v in g.vars)))
    expr = p.with_vars(vars)
    sigmas, qs = [], []
    for i, g in enumerate(ineqs):
        d = max(0, p.degree - max(g.degree, 0))
        d += d % 2
        sigma = checked_sos_poly(prog, vars, monomial_basis(len(vars), d // 2),
                                 f"{name}.sigma{i}", kind, slack=slack)
        sigmas.append(sigma)
        expr = expr - sigma * g
    for j, h in enumerate(eqs):
        q = prog.new_free_poly(vars, max(0, p.degree - max(h.degree, 0)), name=f"{name}.q{j}")
        qs.append(q)
        expr = expr - q * h
    sos = prog.add_sos(expr, slack=slack, kind=kind, name=f"{name}.sos")
    return prog.add_claim(NonnegativeOn(name, p, tuple(ineqs), tuple(eqs), tuple(sigmas), (),
                                        tuple(qs), sos))
