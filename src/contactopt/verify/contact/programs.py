"""The verification algorithms of 6.3: global (6.22), regional (6.25) by bilinear
alternation, its bisection variant on a fixed G_I shape, and safety (6.26) by bisection.

Every returned :class:`~.result.Verification` carries the independent check of its
final certificate (:func:`~.certify.certify`); a program the solver calls feasible but
whose certificate fails the check is returned unverified, naming the failing condition.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ...sos import Poly, SolveOptions
from ...sos.alternation import AlternationOptions, StepOutcome, alternate, bisect
from ...sos.options import CheckOptions, SolveStatus, _FromDict
from .builder import (BOUNDARY, DECISION, OUTER, OUTSIDE, Pieces, boundary_multiplier,
                      build, outside_multiplier, program_size, region_multiplier)
from .certify import certify
from .polyform import PolynomialForm
from .result import Verification


@dataclass(frozen=True)
class VerifyOptions(_FromDict):
    """Options shared by the programs: margins (ε of V ≥ εψ, the unsafe margin), the
    multiplier degrees (None: balanced; an int or a mapping set label → degree), the
    solver and the check tolerances, the alternation's limits and checkpoint folder."""

    epsilon: float = 1e-3
    ball_radius: float = 1.0
    unsafe_margin: float = 1e-3
    degrees: object = None
    boost: int = 2
    solve: SolveOptions = field(default_factory=lambda: SolveOptions(raise_on_failure=False))
    check: CheckOptions = field(default_factory=CheckOptions)
    final_margin: float = 1e-2
    max_iters: int = 10
    rel_tol: float = 1e-2
    checkpoint_dir: str | None = None
    verbose: bool = False
    symmetry: object = None      # a symmetry.Reflection of the form: smaller, lossless SDPs
    friction: str = "indeterminate"   # "vertices": planar λ_T at ±μ (conditions.contact_claims)
    contact_boost: int = 0       # raise the top degree of the contact conditions (6.11)
    objective: str = "trace"     # "volume": min Trace(G_prev⁻¹ G_I), linearized log det
    u_bound: float | None = None  # control design: |each coefficient of u| ≤ u_bound
    boost_up_to: int = 2          # conditions of degree ≤ this on a region get ``boost``
    relax: tuple | None = None    # (size, SosKind.SDSOS/DSOS): Gram blocks ≥ size relaxed
    u_room: float = 1e-3          # control design: the u-step's G_I is (1 + u_room)·G_I
    back_off: float | None = None  # control design: a step B that fails its check is
    #                               re-solved with Trace(G_I) ≤ (1 + back_off)·its optimum


def _solve(form, pieces: Pieces, options: VerifyOptions, name: str):
    t0 = time.perf_counter()
    built = build(form, pieces, name=name)
    build_s = time.perf_counter() - t0
    res = built.prog.solve(options.solve)
    images = ()
    if built.images:
        V = res.value(built.V) if built.V.lin is not None else built.V
        scale = max(float(np.abs(V.const).max()) if V.nterms else 0.0, 1e-300)
        odd = pieces.symmetry.odd_part(V) / scale
        images = tuple((name, original, odd) for name, original in built.images)
    check = certify(res, built.imposed, options.check, built.trivial, images)
    if check.x is not None:
        res = replace(res, x=check.x)      # values from the PSD-projected certificate
    return built, res, check, build_s


def _passed(res, check) -> bool:
    return res.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE) and check.verified


def _value(res, expr):
    return None if expr is None else res.value(expr)


def verify_global(form: PolynomialForm, V: Poly | int = 2,
                  options: VerifyOptions | None = None, u=None) -> Verification:
    """Global verification (6.22): V(0) = 0, V ≥ εψ near the origin on A, dV ≤ 0 on A by
    Theorem 6.9. ``V`` is a candidate to check (e.g. energy) or the degree to search;
    ``u`` a polynomial feedback law (one Poly per input) for the closed loop (6.27)."""
    options = VerifyOptions() if options is None else options
    pieces = Pieces(V=V, positivity="ball", epsilon=options.epsilon,
                    ball_radius=options.ball_radius, degrees=options.degrees,
                    boost=options.boost, u=None if u is None else tuple(u),
                    symmetry=options.symmetry, friction=options.friction,
                    contact_boost=options.contact_boost)
    built, res, check, build_s = _solve(form, pieces, options, "global (6.22)")
    Vn = res.value(built.V) if built.V.lin is not None else built.V
    return Verification("global (6.22)", form.name, Vn if res.success or
                        res.status is SolveStatus.INACCURATE else None, check,
                        size=program_size(built.prog), solve_time_s=res.solve_time_s,
                        build_time_s=build_s)


# ---- regional verification (6.25) ------------------------------------------------------

OBJECTIVES = ("trace", "volume")


def _volume_measure(G) -> float:
    """det(G)^(1/n), the objective reported with ``objective="volume"``: smaller is a
    larger ellipsoid {ξᵀGξ < 1} (volume ∝ det(G)^(-1/2))."""
    sign, logdet = np.linalg.slogdet(np.asarray(G, float))
    return float(np.exp(logdet / len(G))) if sign > 0 else 0.0

def _pack(prefix: str, p: Poly, out: dict):
    out[f"{prefix}_e"], out[f"{prefix}_c"] = p.exps, p.const
    out[f"{prefix}_v"] = np.array(list(p.vars))


def _unpack(prefix: str, state: dict) -> Poly:
    return Poly(tuple(str(v) for v in state[f"{prefix}_v"]), state[f"{prefix}_e"],
                state[f"{prefix}_c"])


def _multiplier_state(built, res) -> dict:
    """The multipliers of the bilinear products, to hold fixed in step B (3.4.3): of G_O
    (every condition on G_O), of V − 1 (g_I ≥ 1 outside Ω_1) and of g_O = 1."""
    out = {}
    names = sorted(built.imposed)
    for k, name in enumerate(names):
        imp = built.imposed[name]
        if OUTER in imp.multipliers:
            _pack(f"m{k}_outer", region_multiplier(imp, res.x), out)
        if OUTSIDE in imp.multipliers:
            _pack(f"m{k}_outside", outside_multiplier(imp, res.x), out)
        if name.startswith("V >= 1 on the boundary"):
            _pack(f"m{k}_boundary", boundary_multiplier(imp, res.x), out)
    out["names"] = np.array(names)
    return out


def _fixed_from_state(state: dict) -> dict:
    """Pieces.fixed from a multiplier state: condition → multiplier, or → {set label:
    multiplier} when it has two bilinear sets."""
    names = [str(n) for n in state["names"]]
    out = {}
    for k, n in enumerate(names):
        found = {label: _unpack(f"m{k}_{tag}", state) for tag, label in
                 (("outer", OUTER), ("outside", OUTSIDE), ("boundary", BOUNDARY))
                 if f"m{k}_{tag}_e" in state}
        if len(found) == 1:
            out[n] = next(iter(found.values()))
        elif found:
            out[n] = found
    return out


def verify_region(form: PolynomialForm, *, degree: int, G_I0: np.ndarray, G_O0: np.ndarray,
                  options: VerifyOptions | None = None, V0: Poly | None = None, u=None
                  ) -> Verification:
    """Regional verification (6.25): INITIALIZE (V with V ≤ 1 on A ∩ G_I0, G_O0 fixed; or
    the given ``V0``), then alternate step A (V, G_O fixed: multipliers and G_I) and step
    B (multipliers fixed: V, G_O and G_I), each minimizing Trace(G_I), or with
    ``options.objective = "volume"`` Trace(G⁻¹G_I) for the previous G (the linearization
    of log det G_I: every axis counts by its relative change, not its size). The final
    certificate is the last step A, checked independently. ``u``: a fixed polynomial
    feedback law, verifying the closed loop (6.27)."""
    options = VerifyOptions() if options is None else options
    common = dict(epsilon=options.epsilon, degrees=options.degrees, boost=options.boost,
                  u=None if u is None else tuple(u), symmetry=options.symmetry,
                  friction=options.friction, contact_boost=options.contact_boost,
                  boost_up_to=options.boost_up_to, relax=options.relax)
    history = []
    if V0 is None:
        built, res, check, _ = _solve(form, Pieces(V=degree, G_O=G_O0, G_I=G_I0, **common),
                                      options, "initialize (Algorithm 6.1)")
        history.append({"step": "initialize", "status": res.status.value,
                        "solve_time_s": res.solve_time_s, "verified": check.verified})
        if res.status not in (SolveStatus.SOLVED, SolveStatus.INACCURATE):
            return Verification("regional (6.25)", form.name, None, check,
                                history=tuple(history),
                                message="INITIALIZE is infeasible: choose a smaller G_I0 "
                                        "or a different G_O0")
        V0 = res.value(built.V)

    def solve_step(pieces: Pieces, name: str, previous: float):
        """Solve a step (min Trace(G_I)); if its certificate fails the check (an
        interior-point solver ends at the boundary of feasibility, often inaccurately),
        solve it again backed off: Trace(G_I) ≤ (1 + final_margin)·(the optimum, or the
        previous trace), no objective, whose solution is interior."""
        built, res, check, _ = _solve(form, pieces, options, name)
        if _passed(res, check):
            return built, res, check
        best_t = res.objective if res.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE)\
            and np.isfinite(res.objective) else previous
        if not np.isfinite(best_t):
            return built, res, check
        bound = max(best_t, 0.0) * (1.0 + options.final_margin)
        history.append({"step": f"{name}: backed off", "trace_bound": bound,
                        "first": check.summary()[:200]})
        b2, r2, c2, _ = _solve(form, replace(pieces, trace_bound=bound), options,
                               name + " backed off")
        return (b2, r2, c2) if _passed(r2, c2) else (built, res, check)

    if options.objective not in OBJECTIVES:
        raise ValueError(f"VerifyOptions.objective must be one of {OBJECTIVES}, got "
                         f"{options.objective!r}")
    volume = options.objective == "volume"

    def weighted(state):
        """The step's objective weight P and the previous G_I's value of Trace(P G_I)."""
        G_prev = np.asarray(state.get("G_I", G_I0), float)
        if not volume:
            return None, float(np.trace(G_prev)) if "G_I" in state else math.inf
        P = np.linalg.pinv(G_prev)
        P = 0.5 * (P + P.T)
        return P, float(np.trace(P @ G_prev))

    def measure(G):
        return _volume_measure(G) if volume else float(np.trace(G))

    def step_a(state):
        V = _unpack("V", state)
        P, previous = weighted(state)
        built, res, check = solve_step(Pieces(V=V, G_O=state["G_O"], G_I=DECISION,
                                              trace_weight=P, **common),
                                       "step A (6.25)", previous)
        ok = _passed(res, check)
        new = dict(state)
        if ok:
            new.update(_multiplier_state(built, res))
            new["G_I"] = res.gram(built.G_I)
            best.update(built=built, res=res, check=check, V=V, G_O=state["G_O"])
        return StepOutcome(new, measure(new["G_I"]) if "G_I" in new else math.nan,
                           ok, "" if ok else check.summary())

    def step_b(state):
        fixed = _fixed_from_state(state)
        P, previous = weighted(state)
        built, res, check = solve_step(Pieces(V=degree, G_O=DECISION, G_I=DECISION,
                                              fixed=fixed, trace_weight=P, **common),
                                       "step B (6.25)", previous)
        ok = _passed(res, check)
        new = dict(state)
        if ok:
            _pack("V", res.value(built.V), new)
            new["G_O"] = res.gram(built.G_O)
            new["G_I"] = res.gram(built.G_I)
        return StepOutcome(new, measure(new["G_I"]) if ok else math.nan, ok,
                           "" if ok else check.summary())

    best: dict = {}
    state = {"G_O": np.asarray(G_O0, float)}
    _pack("V", V0, state)
    alt = alternate([("A", step_a), ("B", step_b)], state,
                    AlternationOptions(max_iters=options.max_iters, rel_tol=options.rel_tol,
                                       checkpoint_dir=options.checkpoint_dir,
                                       verbose=options.verbose))
    history += [r.__dict__ for r in alt.history]
    # the certificate: a feasibility program (no objective pushing to the cone's boundary)
    # for the final V and G_O, with Trace(G_I) at most (1 + final_margin) times the best
    # V is scaled up by the same margin: the conditions that are not homogeneous in V
    # (V ≥ 1 on ∂G_O, G_I inside Ω_1) get room; the others are unchanged by scaling
    G_O = np.asarray(alt.state["G_O"])
    attempts = [(options.final_margin, options), (5 * options.final_margin, options),
                (options.final_margin, replace(options, solve=replace(
                    options.solve, direct_solve_method="qdldl")))]
    for margin, opts in attempts:          # retry with more room, then another KKT solver
        V = _unpack("V", alt.state) * (1.0 + margin)
        bound = float(np.trace(alt.state.get("G_I", G_I0))) * (1.0 + margin) ** 2
        built, res, check, build_s = _solve(form, Pieces(V=V, G_O=G_O, G_I=DECISION,
                                                         trace_bound=bound, **common),
                                            opts, "certificate (6.25)")
        history.append({"step": "certificate", "margin": margin, "status": res.status.value,
                        "solve_time_s": res.solve_time_s, "verified": check.verified})
        if check.verified:
            break
    G_I = res.gram(built.G_I)
    if not check.verified and best:
        # fall back to the last step A that passed the check: it is a certificate too
        built, res, check = best["built"], best["res"], best["check"]
        V, G_O, G_I = best["V"], np.asarray(best["G_O"]), res.gram(best["built"].G_I)
        history.append({"step": "certificate", "status": "fallback to the last step A"})
    return Verification("regional (6.25)", form.name, V, check, G_I=G_I, G_O=G_O,
                        size=program_size(built.prog), solve_time_s=res.solve_time_s,
                        build_time_s=build_s, history=tuple(history), message=alt.reason)


def verify_region_bisection(form: PolynomialForm, *, degree, shape: np.ndarray,
                            G_O: np.ndarray | None, lo: float, hi: float,
                            options: VerifyOptions | None = None, unsafe=(),
                            positivity: str | None = "region", rel_tol: float = 1e-2,
                            kind: str = "regional bisection (6.25)",
                            check_lo: bool = True, check_hi: bool = True) -> Verification:
    """The bisection variant (6.3.2): G_O fixed, G_I = shape/ρ, the largest ρ for which
    V ≤ 1 on A ∩ {ξᵀ shape ξ ≤ ρ} with the Lyapunov conditions on G_O is feasible *and*
    its certificate passes the check. With ``unsafe`` sets and ``positivity=None`` this
    is the safety program (6.26). With ``check_lo=False`` ``lo`` is solved only when no
    larger ρ passed (the same answer, one program fewer when one did); with ``check_hi=False``
    ``hi`` is known to fail and is not solved."""
    options = VerifyOptions() if options is None else options
    common = dict(epsilon=options.epsilon, degrees=options.degrees, boost=options.boost,
                  unsafe_margin=options.unsafe_margin, positivity=positivity,
                  unsafe=tuple(unsafe), symmetry=options.symmetry,
                  friction=options.friction, contact_boost=options.contact_boost)
    shape = np.asarray(shape, float)

    def feasible(rho):
        built, res, check, build_s = _solve(form, Pieces(V=degree, G_O=G_O, G_I=shape / rho,
                                                         **common), options, kind)
        return check.verified, (built, res, check, build_s)

    out = bisect(feasible, lo, hi, rel_tol=rel_tol, verbose=options.verbose,
                 check_lo=check_lo, check_hi=check_hi)
    hist = tuple({"rho": r, "feasible": ok} for r, ok in out.history)
    at_lo = None                     # (ok, payload) of lo, solved at most once
    if out.payload is None and not check_lo:
        at_lo = feasible(lo)
        hist += ({"rho": float(lo), "feasible": bool(at_lo[0])},)
        if at_lo[0]:
            out = replace(out, value=lo, payload=at_lo[1], evaluations=out.evaluations + 1)
    if out.payload is None:
        _, (built, res, check, build_s) = at_lo if at_lo is not None else feasible(lo)
        return Verification(kind, form.name, None, check, rho=math.nan, history=hist,
                            message=f"infeasible already at rho = {lo}")
    built, res, check, build_s = out.payload
    return Verification(kind, form.name, res.value(built.V), check, G_I=shape / out.value,
                        G_O=None if G_O is None else np.asarray(G_O), rho=out.value,
                        size=program_size(built.prog), solve_time_s=res.solve_time_s,
                        build_time_s=build_s, history=hist,
                        message=f"largest verified rho {out.value:.4g} (first refused "
                                f"{out.upper:.4g})")


def verify_safety(form: PolynomialForm, *, degree, shape: np.ndarray, unsafe,
                  lo: float, hi: float, G_O: np.ndarray | None = None,
                  options: VerifyOptions | None = None, rel_tol: float = 1e-2,
                  check_lo: bool = True, check_hi: bool = True) -> Verification:
    """Safety (6.26): the largest G_I(ρ) = {ξᵀ shape ξ < ρ} from which no trajectory
    reaches the unsafe sets, by bisection on ρ (6.4.3). V need not be positive definite.
    ``degree`` is V's degree, or a tuple of polynomials V ranges over (e.g. (E, 1));
    ``check_lo`` and ``check_hi`` as in :func:`verify_region_bisection`."""
    return verify_region_bisection(form, degree=degree, shape=shape, G_O=G_O, lo=lo, hi=hi,
                                   options=options, unsafe=unsafe, positivity=None,
                                   rel_tol=rel_tol, kind="safety (6.26)", check_lo=check_lo,
                                   check_hi=check_hi)


__all__ = ["VerifyOptions", "verify_global", "verify_region", "verify_region_bisection",
           "verify_safety"]
