"""Outer approximations of the N-step viable-capture basins (7.3.2), after Henrion and Korda.

Failed states are those leaving X = B_R ∩ {ζ_i ≤ 0} (normalized state). Both programs are
linear in (V, W, p, multipliers): no alternation.

(O1), balancing. As printed, (O1) asks V̇ ≤ −Σ|∂V/∂x g_i| on X with V(0) > 0. For any
system whose origin can be left and re-entered (every controllable one), a V that never
increases along *any* trajectory is constant on the open set reachable from 0 and then
constant everywhere (a polynomial), so the printed program only admits V ≡ const and
its solutions are numerical artefacts. We therefore use the discounted form of Korda,
Henrion and Jones (maximum controlled invariant set; the infinite-horizon member of the
family (7.2)–(7.6)):

    β V − ∂V/∂x f − 1ᵀp ≥ 0 on X,   p_i ± ∂V/∂x g_i ≥ 0 on X,
    W ≥ 0 on B_R,   W − V − 1 ≥ 0 on X,   minimize ∫_{B_R} W.

A state that can stay in X forever has V(x(t)) ≤ e^{βt} V(x₀) along its trajectory, so
V(x₀) < 0 would drive the bounded V to −∞: {V ≥ 0} ⊇ the 0-step basin. β defaults to the
largest unstable eigenvalue of the linearization (for the LIPM, β = ω makes
V = r_foot² − (x + ẋ/ω)² feasible, i.e. the exact region representable).

(O2), N steps. With V_{N−1}(0, ·) from the previous stage, on [0, T] × X:

    −∂V/∂t − ∂V/∂x f − 1ᵀp ≥ 0,  p_i ± ∂V/∂x g_i ≥ 0,
    V(T, x) ≥ 0 on H = {s ∈ [−1, 1], h(x, s, Λ) = 0, V_{N−1}(0, r(x, s, Λ)) ≥ 0}   (7.8)
    W ≥ 0 on B_R, W − V(0, x) − 1 ≥ 0 on X,  minimize ∫_{B_R} W.

W ≥ 0 is imposed on all of B_R, not only on X: the objective integrates W over B_R, and
with unsafe sets (|z − z̄| ≤ z_max, |θ| ≤ θ_max) X is smaller than B_R, so at degree 6
W could dive below 0 on B_R outside X and the program was unbounded (variable-height (O1):
Clarabel "DualInfeasible"). W only bounds V from above on X, so this restricts W alone
and {V ≥ 0} is still an outer basin; without unsafe sets (the LIPM) nothing changes.

Two departures from the printed (O2), both sound (options of :class:`OuterOptions`):

- ``step_discount`` β ≥ 0: the decrease condition gets + β V, as in (O1). Along any
  trajectory in X then V̇ ≤ β V, so e^{−βT} V(T, x(T)) ≤ V(0, x₀): a state whose step
  lands in the goal has V(0, x₀) ≥ 0 as before (β = 0 is the printed form). Measured: at
  degree 2 the variable-height (O2) certifies only V ≡ 0 with β = 0 and a non-trivial V
  (largest coefficient 0.66) with β = ω.
- ``eliminate`` (impact models, default): the impulse Λ of h = 0 is eliminated from the
  linkage (:func:`step_goal`) as in program (R), instead of entering through h = 0 with a
  free multiplier. ``goal_degree``: link to an outer (N−1)-step basin of that degree
  (:func:`.pipeline.run_chain`), as the eliminated goal has 3 × the degree of V_{N−1}
  (the degree-6 capture-impacts (O1) would give a goal of degree 18).

A V that vanishes to within the check's resolution certifies nothing: its outer basin is
all of X (:attr:`.basin.Basin.tolerance`, :attr:`.basin.Basin.resolved`).

The N-step basin is the union of this set with the (N−1)-step basin (states that need no
step); :mod:`.pipeline` reports unions.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ...errors import ModelError
from ...sos import CheckOptions, Poly, SolveOptions, SosProgram
from ...sos.handles import SosKind
from ...sos.options import _FromDict
from .basin import Basin
from .model import IMPULSE_VAR, STEP_VAR, TIME_VAR, CaptureModel
from .terms import (ball, checked_nonnegative_on, lie, reset_composition, safe_set,
                    time_interval, tv_basis)


@dataclass(frozen=True)
class OuterOptions(_FromDict):
    degree: int = 6                 # total degree of V and W (and p)
    radius: float = 1.5             # R of X = B_R (normalized state)
    discount: float | None = None   # β of (O1); None: largest unstable eigenvalue
    step_discount: float = 0.0      # β ≥ 0 of (O2) (0: the printed (O2); module docstring)
    eliminate: bool = True          # (O2) of impact models: Λ eliminated (step_goal)
    goal_degree: int | None = None  # (O2): link to an outer (N−1)-step chain of this degree
    time_degree: int | None = None  # degree of V in t for (O2); None: the total degree
    margin: float = 0.0             # ε ≥ 0: every SOS part backed off, p − ε·m(x)ᵀm(x) SOS
    kind: SosKind = SosKind.SOS     # Gram cone of every constraint: SOS, SDSOS or DSOS
    relax: tuple | None = None      # (size, "sdsos"|"dsos"): only Gram blocks of ≥ size
                                    # monomials in that cone (the engine's SosProgram relax)
    solve: SolveOptions = SolveOptions(raise_on_failure=False)
    check: CheckOptions = CheckOptions()

    def __post_init__(self):
        if not isinstance(self.kind, SosKind):
            object.__setattr__(self, "kind", _kind(self.kind))
        if not (self.step_discount >= 0.0 and np.isfinite(self.step_discount)):
            raise ModelError(f"OuterOptions.step_discount must be a finite β ≥ 0, got "
                             f"{self.step_discount}")
        if self.goal_degree is not None and (int(self.goal_degree) != self.goal_degree
                                             or self.goal_degree < 1):
            raise ModelError(f"OuterOptions.goal_degree must be a positive integer or None, "
                             f"got {self.goal_degree!r}")
        if not (self.margin >= 0.0 and np.isfinite(self.margin)):
            raise ModelError(f"OuterOptions.margin must be a finite ε ≥ 0, got {self.margin}")
        if self.relax is not None:          # validated (and normalized) by the engine
            object.__setattr__(self, "relax", SosProgram("relax", relax=tuple(self.relax)).relax)


def _kind(value) -> SosKind:
    try:
        return SosKind(value)
    except ValueError:
        raise ModelError(f"OuterOptions.kind must be one of {[k.value for k in SosKind]}, "
                         f"got {value!r}") from None


def _slack(options: OuterOptions):
    """The fixed slack −ε of the backed-off programs (None when ε = 0): the solver must
    return Gram matrices Q with Q − εI ⪰ 0 (up to its tolerance), so that an interior-point
    solution a few 1e-7 outside the cone (Clarabel's "AlmostSolved") is still PSD when
    re-checked. Any such V is feasible for the unbacked program: still an outer basin."""
    return Poly.constant(-float(options.margin)) if options.margin > 0.0 else None


def _adder(prog: SosProgram, options: OuterOptions):
    """The S-procedure (:func:`.terms.checked_nonnegative_on`: every multiplier re-checked)
    with the options' back-off (``margin``) and Gram cone
    (``kind``: DSOS ⊂ SDSOS ⊂ SOS restrict V, so {V ≥ 0} stays an outer basin)."""
    eps = _slack(options)

    def add(expr, **kw):
        return checked_nonnegative_on(prog, expr, slack=eps, kind=options.kind, **kw)
    return add


def default_discount(model: CaptureModel) -> float:
    """β = the largest real part among the linearization's eigenvalues (≥ 0.1)."""
    A, _ = model.linearization()
    return max(float(np.max(np.linalg.eigvals(A).real)), 0.1)


def _domain(model: CaptureModel, over: tuple, radius: float) -> list:
    return [ball(model.states, radius, over)] + safe_set(model, over)


def balancing_outer(model: CaptureModel, options: OuterOptions = OuterOptions()) -> Basin:
    """(O1) in the discounted form (module docstring) on the normalized ``model``."""
    m = model.normalized()
    xs, d = m.states, options.degree
    beta = default_discount(m) if options.discount is None else float(options.discount)
    t0 = time.perf_counter()
    prog = SosProgram(f"{m.name}.outer0", relax=options.relax)
    add = _adder(prog, options)
    V = prog.new_free_poly(xs, d, name="V")
    W = prog.new_free_poly(xs, d, name="W")
    X = _domain(m, xs, options.radius)
    terms = []
    for i, col in enumerate(m.g):
        Vg = lie(V, col, xs)
        p = prog.new_free_poly(xs, max(Vg.degree, 0), name=f"p{i}")
        add(p - Vg, ineqs=X, name=f"p{i}_pos")
        add(p + Vg, ineqs=X, name=f"p{i}_neg")
        terms.append(p)
    decrease = beta * V - lie(V, m.f, xs)
    for p in terms:
        decrease = decrease - p
    add(decrease, ineqs=X, name="discounted_decrease")
    add(W, ineqs=X[:1], name="W_nonneg")       # on all of B_R: see the module docstring
    add(W - V - 1.0, ineqs=X, name="W_above_V")
    prog.minimize(W.integrate_ball(options.radius))
    result = prog.solve(options.solve)
    return _finish(m, model, 0, result, V, options, time.perf_counter() - t0,
                   {"V": d, "W": d, "discount": beta, **_margin(options)})


def stepping_outer(model: CaptureModel, previous: Basin,
                   options: OuterOptions = OuterOptions()) -> Basin:
    """(O2): the outer approximation of the states that step at T into ``previous`` (any
    verified outer (N−1)-step basin), with the options' discount β and, for impact
    models, the impulse eliminated (module docstring)."""
    if previous.kind != "outer":
        raise ModelError(f"(O2) chains outer approximations; got a {previous.kind} basin")
    m = model.normalized()
    xs, d = m.states, options.degree
    tx = xs + (TIME_VAR,)
    t0 = time.perf_counter()
    prog = SosProgram(f"{m.name}.outer{previous.steps + 1}", relax=options.relax)
    add = _adder(prog, options)
    td = d if options.time_degree is None else options.time_degree
    V = prog.new_free_poly(tx, d, basis=_total_capped(tv_basis(len(xs), d, td), d), name="V")
    W = prog.new_free_poly(xs, d, name="W")
    X = _domain(m, tx, options.radius) + [time_interval(m.period, tx)]
    terms = []
    for i, col in enumerate(m.g):
        Vg = lie(V, col, xs)
        p = prog.new_free_poly(tx, max(Vg.degree, 0), name=f"p{i}")
        add(p - Vg, ineqs=X, name=f"p{i}_pos")
        add(p + Vg, ineqs=X, name=f"p{i}_neg")
        terms.append(p)
    decrease = -V.diff(TIME_VAR) - lie(V, m.f, xs)
    if options.step_discount:
        decrease = decrease + float(options.step_discount) * V
    for p in terms:
        decrease = decrease - p
    add(decrease, ineqs=X, name="decrease")
    # goal linkage (7.8): V(T, x) ≥ 0 wherever a step lands in the (N−1)-step outer set
    goal, eqs = step_goal(m, previous, options.eliminate)
    hv = goal.vars
    VT = V.subs({TIME_VAR: m.period}).with_vars(xs).with_vars(hv)
    ineqs = [goal, ball(xs, options.radius, hv)] + safe_set(m, hv)
    if STEP_VAR in hv:
        ineqs.append(ball((STEP_VAR,), 1.0, hv))
    add(VT if eqs else _padded(VT, goal.degree), ineqs=ineqs, eqs=eqs, name="step_linkage")
    V0 = V.subs({TIME_VAR: 0.0}).with_vars(xs)
    Xs = _domain(m, xs, options.radius)
    add(W, ineqs=Xs[:1], name="W_nonneg")
    add(W - V0 - 1.0, ineqs=Xs, name="W_above_V")
    prog.minimize(W.integrate_ball(options.radius))
    result = prog.solve(options.solve)
    return _finish(m, model, previous.steps + 1, result, V, options,
                   time.perf_counter() - t0, {"V": d, "W": d, "V_time": td, **_margin(options),
                                              **_linkage(previous, eqs, options)})


def step_goal(m: CaptureModel, previous: Basin, eliminate: bool = True) -> tuple:
    """(g, eqs): the goal of the linkage (7.8), g(·) ≥ 0 wherever the step lands in
    ``previous`` (V_{N−1}(0, r) ≥ 0), over the states, s (and Λ), with the equalities
    that hold there. Zero-impact models: g = V_{N−1}(0, r(x, s)), no equality.

    Impact models: with the impulse kept (``eliminate=False``), g = V_{N−1}(0, r(x, s, Λ))
    (degree 2 deg V_{N−1} in states, s and Λ) with h(x, s, Λ) = 0 as an equality (free
    multiplier q_h of degree deg V − deg h). ``eliminate`` (default, when h and r are
    affine in Λ: the massless leg (7.13)–(7.14)): g = D^{2k}(V_{N−1}(0, r(x, s, Λ*))) with
    Λ* = −h₀/h₁ and D = h₁ (:func:`.linkage._eliminated_target`, as program (R)), over
    (x, s) only, of degree 3 deg V_{N−1}; D^{2k} ≥ 0, so g ≥ 0 wherever the step (with its
    impulse) lands in ``previous``: the same implication without Λ and q_h. Both are
    sound; at degree 2 both certify only V ≡ 0 (:attr:`~.basin.Basin.resolved` false). The
    degree of g is why :func:`~.pipeline.run_chain` can link (O2) to a lower-degree outer
    (N−1)-step basin (``OuterOptions.goal_degree``). ``previous`` is read as
    {V_{N−1} ≥ −δ} (:attr:`~.basin.Basin.tolerance`)."""
    from .linkage import _eliminated_target       # local: linkage imports basin and terms

    Vp = previous.at_start() - (previous.level - previous.tolerance)   # ≥ 0 on previous
    if m.impulse is not None and eliminate:
        g = _eliminated_target(m, Vp, 0.0)
        if g is not None:
            return g / float(np.max(np.abs(g.const))), []
    goal = reset_composition(Vp, m)
    hv = goal.vars
    eqs = [m.impulse.with_vars(hv)] if m.impulse is not None and IMPULSE_VAR in hv else []
    return goal, eqs


def _linkage(previous: Basin, eqs: list, options: OuterOptions) -> dict:
    """What (O2) was linked to, recorded with its degrees: the goal basin's degree, the
    impulse eliminated or kept (impact models), the discount β of (O2) when not 0."""
    out = {"goal_V": previous.degrees.get("V")}
    if eqs:
        out["impulse"] = "kept"
    if options.step_discount:
        out["step_discount"] = float(options.step_discount)
    return out


def _padded(p: Poly, degree: int) -> Poly:
    """(1 + Σ v²)^k p over p's variables, with k the smallest power that brings p to
    ``degree`` (positive: the same sign as p), so that the S-procedure multipliers of a
    goal of higher degree than V(T, ·) get positive degrees (as q_V of Appendix 7.A)."""
    k = max(0, -(-(degree - p.degree) // 2))
    if k == 0:
        return p
    return (2.0 - ball(p.vars, 1.0)) ** k * p


def _margin(options: OuterOptions) -> dict:
    """The non-default reductions of the program, recorded with its degrees."""
    out = {"margin": options.margin} if options.margin > 0.0 else {}
    if options.relax is not None:
        out["relax"] = f"{options.relax[1].value}>={options.relax[0]}"
    return out | ({"kind": options.kind.value} if options.kind is not SosKind.SOS else {})


def _total_capped(basis: np.ndarray, d: int) -> np.ndarray:
    return basis[basis.sum(axis=1) <= d]


def _finish(m, model, steps, result, V, options, elapsed, degrees) -> Basin:
    report = result.check(options.check)
    value = result.value(V)
    msg = f"{result.status.value}; certificate {'valid' if report.valid else 'INVALID'}"
    if not report.valid:
        msg += ": " + report.summary()
    basin = Basin("outer", steps, m.name, m.states, model.scale, value, 0.0, options.radius,
                  result, report, (), degrees, elapsed, msg)
    if basin.resolved:
        return basin
    return replace(basin, message=msg + f"; V vanishes to within the check's resolution "
                   f"(largest coefficient {np.abs(value.const).max(initial=0.0):.2g} ≤ "
                   f"{basin.tolerance:.2g}): a trivial certificate, the outer basin is all of X")
