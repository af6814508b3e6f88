"""One integration-error measure for any planned trajectory, CITO's and DIRCON's alike.

For every interval [t_k, t_k+1] of a plan, the plan's own input (its hold: zero-order for
the contact-implicit method's backward Euler, first-order for collocation) drives the
rigid-body dynamics in the interval's contact mode, integrated by DOP853 (rtol 1e-10)
from the plan's state at t_k; the error is ‖x(t_k+1) − x_k+1‖∞. In the mode, a sticking
contact holds its normal and tangent rows, a sliding contact its normal row with Coulomb
friction −μ sgn(slip) λ_N along the tangent (3.1), a frictionless row (joint limit) its
normal row. This is the local error of the transcription: what separates a plan from a
motion the robot can perform (the reason for chapter 5's refinement).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..trajopt.manifold import NORMAL_ONLY


@dataclass(frozen=True)
class IntervalMode:
    """Held rows of one interval: contacts that stick, slide (with slip sign) or press."""

    stick: tuple[str, ...] = ()
    slide: tuple[tuple[str, float], ...] = ()
    press: tuple[str, ...] = ()


def _acceleration(system, mode: IntervalMode, q, v, u):
    H, C = system.mass_matrix(q), system.bias(q, v)
    rhs = system.B @ u - C
    Jn, Jt = system.J_n(q), system.J_t(q)
    Jdn, Jdt = system.Jdot_v(q, v)
    info = {c.name: c for c in system.contacts}
    force_cols, rows, rows_rhs = [], [], []
    for name in mode.stick:
        c = info[name]
        for J, Jd in ((Jn[[c.index]], Jdn[[c.index]]),
                      (Jt[list(c.tangent_rows)], Jdt[list(c.tangent_rows)])):
            force_cols.append(J.T)
            rows.append(J)
            rows_rhs.append(-Jd)
    for name, sign in mode.slide:
        c = info[name]
        tangent = Jt[list(c.tangent_rows)][0]
        force_cols.append((Jn[c.index] - c.mu * sign * tangent).reshape(-1, 1))
        rows.append(Jn[[c.index]])
        rows_rhs.append(-Jdn[[c.index]])
    for name in mode.press:
        c = info[name]
        force_cols.append(Jn[[c.index]].T)
        rows.append(Jn[[c.index]])
        rows_rhs.append(-Jdn[[c.index]])
    if not rows:
        return np.linalg.solve(H, rhs)
    F, A = np.hstack(force_cols), np.vstack(rows)
    m = A.shape[0]
    K = np.block([[H, -F], [A, np.zeros((m, F.shape[1]))]])
    sol = np.linalg.lstsq(K, np.r_[rhs, np.concatenate(rows_rhs)], rcond=None)[0]
    return sol[:system.nv]


def interval_errors(system, t, q, v, inputs, modes) -> np.ndarray:
    """Per interval k: the error at t_k+1 of integrating from (q_k, v_k) with
    ``inputs(k, t)`` in ``modes[k]``. Zero-length intervals (impacts) are skipped (NaN)."""
    nq = system.nq
    errors = np.full(len(t) - 1, np.nan)
    for k in range(len(t) - 1):
        if t[k + 1] - t[k] <= 1e-12:
            continue

        def f(tt, x, k=k):
            qq, vv = x[:nq], x[nq:]
            return np.r_[system.qdot(qq, vv),
                         _acceleration(system, modes[k], qq, vv, inputs(k, tt))]

        sol = solve_ivp(f, (t[k], t[k + 1]), np.r_[q[k], v[k]], method="DOP853",
                        rtol=1e-10, atol=1e-10)
        errors[k] = (np.max(np.abs(sol.y[:, -1] - np.r_[q[k + 1], v[k + 1]]))
                     if sol.success else np.inf)
    return errors


def cito_interval_errors(system, result) -> np.ndarray:
    """The measure on a ContactImplicitResult: step k → k+1 holds u_k+1 (backward Euler)
    and the mode the solution reports for that step."""
    names = [c.name for c in system.contacts]
    modes = []
    for k, row in enumerate(result.modes()):
        stick, slide, press = [], [], []
        for name, state in zip(names, row):
            c = system.contacts[names.index(name)]
            if state == "stick":
                stick.append(name)
            elif state == "slide":
                vt = system.J_t(result.q[k + 1])[list(c.tangent_rows)][0] @ result.v[k + 1]
                slide.append((name, float(np.sign(vt))))
            elif state == "active":
                press.append(name)
        modes.append(IntervalMode(tuple(stick), tuple(slide), tuple(press)))
    return interval_errors(system, result.t, result.q, result.v,
                           lambda k, tt: result.u[k], modes)


def dircon_interval_errors(system, result) -> np.ndarray:
    """The measure on a DirconResult: first-order hold of u, each mode's feet sticking
    (a ``"name/normal"`` row pressing)."""
    modes, t = [], result.t
    knot_mode = np.zeros(len(t), dtype=int)
    for j, piece in enumerate(result.pieces):
        knot_mode[list(piece.knots)] = j
    for k in range(len(t) - 1):
        active = result.pieces[knot_mode[k]].active
        modes.append(IntervalMode(
            stick=tuple(a for a in active if not a.endswith(NORMAL_ONLY)),
            press=tuple(a[:-len(NORMAL_ONLY)] for a in active if a.endswith(NORMAL_ONLY))))

    def inputs(k, tt):
        w = (tt - t[k]) / (t[k + 1] - t[k])
        return (1 - w) * result.u[k] + w * result.u[k + 1]

    return interval_errors(system, t, result.q, result.v, inputs, modes)
