"""Control design through contact (6.3.4): a polynomial feedback law u(q, v) found with
the Lyapunov function by the alternation of Algorithm 6.1.

- INITIALIZE: u, G_O, G_I fixed; V from (6.25) with "V ≤ 1 on A ∩ G_I" (line 12).
- ITERATIONA: with V, u and G_O fixed, the multipliers for Ω_1 and G_I (the step A of
  :func:`~.programs.verify_region`); then, with V, G_I and those multipliers fixed, u and
  G_O by the closed-loop condition (6.27) — linear, since V is fixed. The second program's
  certificate holds with the same multipliers, so they pass to ITERATIONB unchanged
  (re-solving for them after the u-step cost a fifth of each iteration and is not part
  of the thesis's two-program iteration).
- ITERATIONB: u, G_O and the multipliers fixed; search V, G_O and G_I, min Trace(G_I).

Decision recorded here: the scale factor γ of the thesis's ITERATIONA (V ← γV,
maximize γ) is left out — with V fixed the search over u is already linear, and the
scale of V is re-chosen by ITERATIONB. The loop stops when Trace(G_I) improves by less
than ``rel_tol`` (line 9 of Algorithm 6.1) or a step fails its check; the returned
certificate is the last program that passed the independent check.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ...sos import Poly
from .builder import DECISION, Pieces, program_size
from .polyform import PolynomialForm
from .programs import VerifyOptions, _fixed_from_state, _multiplier_state, _solve
from .result import Verification


def _ok(res, check) -> bool:
    return res.status.value in ("solved", "inaccurate") and check.verified


def design_controller(form: PolynomialForm, *, u0, degree_V: int, degree_u: int,
                      G_I0: np.ndarray, G_O0: np.ndarray,
                      options: VerifyOptions | None = None) -> Verification:
    """Algorithm 6.1 from the feedback law ``u0`` (one Poly per input) and G_I0, G_O0."""
    options = VerifyOptions() if options is None else options
    common = dict(epsilon=options.epsilon, degrees=options.degrees, boost=options.boost,
                  symmetry=options.symmetry, friction=options.friction,
                  contact_boost=options.contact_boost, u_bound=options.u_bound,
                  boost_up_to=options.boost_up_to, relax=options.relax)
    history = []

    def record(step, res, check, t0):
        history.append({"step": step, "status": res.status.value, "verified": check.verified,
                        "time_s": time.perf_counter() - t0, "solve_s": res.solve_time_s,
                        "solver_iterations": res.iterations,
                        "objective": float(res.objective)})

    t0 = time.perf_counter()
    built, res, check, _ = _solve(form, Pieces(V=degree_V, G_O=G_O0, G_I=G_I0, u=tuple(u0),
                                               **common), options, "INITIALIZE (6.1)")
    record("initialize", res, check, t0)
    if not _ok(res, check):
        return Verification("control design (Algorithm 6.1)", form.name, None, check,
                            u=tuple(u0), history=tuple(history),
                            message="INITIALIZE failed: " + check.summary())
    V, u, G_O, G_I = res.value(built.V), tuple(u0), np.asarray(G_O0, float), None
    best = None
    cost = math.inf
    for it in range(options.max_iters):
        # ITERATIONA (1): the multipliers of G_O with V, u fixed, then u and G_O
        t0 = time.perf_counter()
        bA, rA, cA, _ = _solve(form, Pieces(V=V, G_O=G_O, G_I=DECISION, u=u, **common),
                               options, "ITERATIONA multipliers")
        record(f"A{it}.multipliers", rA, cA, t0)
        if not _ok(rA, cA):
            break
        G_I = rA.gram(bA.G_I)
        best = (rA, cA, V, u, G_O, G_I, bA.prog)
        new_cost = float(np.trace(G_I))
        if new_cost > cost * (1 - options.rel_tol):
            break
        cost = new_cost
        fixed = _fixed_from_state(_multiplier_state(bA, rA))
        t0 = time.perf_counter()
        G_I_u = G_I * (1 + options.u_room)      # the u-step's room around step A's G_I
        bu, ru, cu, _ = _solve(form, Pieces(V=V, G_O=DECISION, G_I=G_I_u, u=degree_u,
                                            fixed=fixed, **common), options,
                               "ITERATIONA u, G_O")
        record(f"A{it}.controller", ru, cu, t0)
        if _ok(ru, cu):
            # the u-step kept the multipliers fixed, so its checked certificate already
            # holds for (V, u, G_O, G_I) and those multipliers serve ITERATIONB as they are
            u = tuple(ru.value(p) for p in bu.u)
            G_O = ru.gram(bu.G_O)
            best = (ru, cu, V, u, G_O, G_I_u, bu.prog)
        # ITERATIONB: V, G_O, G_I with u and the multipliers fixed
        t0 = time.perf_counter()
        pB = Pieces(V=degree_V, G_O=DECISION, G_I=DECISION, u=u, fixed=fixed, **common)
        bB, rB, cB, _ = _solve(form, pB, options, "ITERATIONB")
        record(f"B{it}", rB, cB, t0)
        if not _ok(rB, cB) and options.back_off is not None and \
                rB.status.value in ("solved", "inaccurate") and np.isfinite(rB.objective):
            # an optimum on the cone's boundary: a feasibility program with room is interior
            t0 = time.perf_counter()
            bB, rB, cB, _ = _solve(form, replace(pB, trace_bound=(1 + options.back_off) *
                                                 max(rB.objective, 0.0)), options,
                                   "ITERATIONB backed off")
            record(f"backed-off B{it}", rB, cB, t0)
        if not _ok(rB, cB):
            break
        V = rB.value(bB.V) * (1.0 + options.final_margin)
        G_O = rB.gram(bB.G_O)
    if best is None:
        return Verification("control design (Algorithm 6.1)", form.name, None, check,
                            u=u, history=tuple(history), message="no step passed the check")
    rA, cA, V, u, G_O, G_I, prog = best
    return Verification("control design (Algorithm 6.1)", form.name, V, cA,
                        G_I=np.asarray(G_I), G_O=np.asarray(G_O), u=tuple(u),
                        size=program_size(prog), solve_time_s=rA.solve_time_s,
                        history=tuple(history),
                        message=f"{sum(1 for h in history if h['step'].startswith('B'))} "
                                "iterations")


def feedback(form: PolynomialForm, u: tuple[Poly, ...]):
    """The law as a controller for :mod:`contactopt.sim`: ``(t, q, v) -> u``."""
    polys = [p.with_vars(tuple(dict.fromkeys(form.vars + p.vars))) for p in u]

    def controller(t, q, v):
        x = form.values(q, v)
        return np.array([p.with_vars(form.vars).evaluate(x)[0] for p in polys])

    return controller


__all__ = ["design_controller", "feedback"]
