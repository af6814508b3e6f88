"""The step condition (7.7) of the N-step inner approximation, by Appendix 7.A.

(7.7): V_N(T, x) < 1 ⇒ ∃ s ∈ [−1, 1] with W(x, s) < 1, where W(x, s) is the (N−1)-step
barrier after the step: W = V_{N−1}(0, r(x, s, 0)) for zero-impact models; for models with
impacts W comes from program (R) of 7.3.1.3 (:func:`impact_goal`). W is a convex quadratic
in s, W − 1 = a s² + b(x) s + c(x) with a > 0, and no step exists exactly
on the union of

    4ac − b² > 0,    (b − 2a > 0) ∧ (a − b + c > 0),    (−b − 2a > 0) ∧ (a + b + c > 0),

so (7.7) holds when, on each of the three sets, V_T − 1 ≥ 0: three S-procedure
constraints q_V (V_T − 1) − Σ σ g SOS with the fixed q_V = (1 + zᵀz)^k, each with the
ball R² − xᵀx as one more generator and the strict-feasibility slack γ of the program.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...errors import ModelError
from ...sos import Poly, SolveOptions, SosProgram, variable
from ...sos.alternation import bisect
from ...sos.certificate import SosResult
from ...sos.options import _FromDict
from .basin import Basin
from .model import IMPULSE_VAR, STEP_VAR, TIME_VAR, CaptureModel
from .terms import ball, multiplier, reset_composition


@dataclass(frozen=True)
class StepLinkage:
    """The quadratic-in-s decomposition of W − 1 and the sets where no step exists."""

    model: CaptureModel
    a: float
    b: Poly
    c: Poly
    radius: float
    degree: int = 2              # degree of each S-procedure expression (even)
    products: bool = False       # also a multiplier of the product of the two conditions
    goal: "ImpactGoal | None" = None   # program (R) for models with impacts

    @staticmethod
    def build(model: CaptureModel, previous: Basin, degree: int = 2,
              products: bool = False, goal_options: "GoalOptions | None" = None
              ) -> "StepLinkage":
        """W(x, s) = V_{N−1}(0, r(x, s, 0)) (zero impact) or from program (R) (impacts)."""
        goal = None
        if model.has_impacts:
            goal = impact_goal(model, previous, goal_options or GoalOptions())
            W = goal.W
        else:
            W = reset_composition(previous.at_start(), model)
        xs = model.states
        if STEP_VAR not in W.vars:
            raise ModelError(f"{model.name}: the reset map does not depend on the step s")
        if W.degree_in(STEP_VAR) != 2:
            raise ModelError(f"{model.name}: W(x, s) has degree {W.degree_in(STEP_VAR)} in s; "
                             "Appendix 7.A needs a convex quadratic (a quadratic V_{N-1}(0, x))")
        c, b, a = (part.with_vars(xs) for part in split_powers(W, STEP_VAR))
        if a.degree > 0 or a.scalar_value() <= 0:
            raise ModelError(f"{model.name}: the s² coefficient of W must be a positive "
                             f"constant (Appendix 7.A); got degree {a.degree}")
        return StepLinkage(model, a.scalar_value(), b, c - previous.level, previous.radius,
                           int(degree), bool(products), goal)

    def no_step_sets(self) -> list[list[Poly]]:
        """The semialgebraic pieces of the step-location interval where no step reaches the
        target (one list of g ≥ 0 per piece)."""
        a, b, c = self.a, self.b, self.c
        return [[4.0 * a * c - b * b], [b - 2.0 * a, a - b + c], [-b - 2.0 * a, a + b + c]]

    def add(self, prog: SosProgram, V: Poly, gamma, certify: bool = False) -> None:
        """Add the three constraints for the barrier V(t, x) (decision or fixed).

        When ``degree`` exceeds the degree of V_T − 1, the target is multiplied by the fixed
        q_V = (1 + zᵀz)^k of Appendix 7.A (positive, so it changes no sign): with q_V = 1
        the multipliers of the thin no-step sets cannot have positive degree (their top
        terms would have to be dominated by V_T's), and the certificate reduces to
        {V_T < 1} ⊂ {|s*(x)| ≤ 1}, losing the previous basin's own width at the step
        limits (for the LIPM: 0.70 instead of 0.75 of capture-point range at T). Each
        generator is scaled to unit largest coefficient (its multiplier absorbs the scale).
        ``certify``: also re-add program (R) with W fixed (impact models), so that one
        certificate covers the step condition and the goal function it uses."""
        xs = self.model.states
        VT = V.subs({TIME_VAR: self.model.period}).with_vars(xs) if TIME_VAR in V.vars else V
        target = VT - 1.0
        top = max(target.degree, self.degree, 2)
        top += top % 2
        if top > target.degree:
            qv = (2.0 - ball(xs, 1.0)) ** ((top - target.degree) // 2)     # 1 + zᵀz
            target = qv.with_vars(target.vars) * target
        for k, sets in enumerate(self.no_step_sets()):
            expr = target
            terms = list(sets) + [ball(xs, self.radius)]
            if self.products and len(sets) == 2:
                terms.append(sets[0] * sets[1])
            for j, g in enumerate(terms):
                g = g.with_vars(xs)
                g = g / float(np.max(np.abs(g.const)))
                d = max(0, top - max(g.degree, 0))
                d -= d % 2
                sigma = multiplier(prog, xs, d, f"link{k}_{j}", checked=certify)
                expr = expr - sigma * g
            prog.add_sos(expr, slack=gamma, name=f"step_linkage{k}")
        if certify and self.goal is not None:
            self.goal.add(prog)


# ---- program (R) of 7.3.1.3: the goal function of models with impacts ------------------
@dataclass(frozen=True)
class GoalOptions(_FromDict):
    """Program (R): W(x, s) = a s² + b(x) s + c(x) (a convex quadratic in s, as Appendix
    7.A needs), S-procedure expression of total degree at least ``degree``, q_w = (1 + xᵀx +
    s²)^d with d = ``qw_power`` (None: the smallest d for which q_w (W − 1) reaches the
    degree of the expression, so that its top-degree terms can dominate). ``eliminate``:
    when h and r are affine in Λ (the massless leg of (7.13)–(7.14)), replace the free q_h
    of (R) by Λ = −h₀/h₁ and clear the denominator (see :func:`_eliminated_target`)."""

    degree: int = 4
    qw_power: int | None = None
    sigma_degree: int = 0            # degree of σ_V (the multiplier of V_{N−1}(0, r) − 1)
    eliminate: bool = True
    frame: bool = True               # ∫W over the zero-impact goal ellipsoid (goal_frame)
    form: str = "shaped"             # "shaped" (default) or "thesis" (the printed (R))
    kappa: float | None = None       # shaped: W = κ W₀ with this κ (None: bisection)
    kappa_max: float = 64.0          # shaped: the bisection's range is [1, kappa_max]
    bisection_evals: int = 6
    min_curvature: float = 1e-3      # a ≥ this
    margin: float = 0.0              # strictness: expr − margin·m(x)ᵀm(x) SOS
    backoff: float = 0.05            # the certified W is W* + backoff (W* optimal for (R))
    solve: SolveOptions = SolveOptions(raise_on_failure=False)


@dataclass(frozen=True)
class ImpactGoal:
    """The solution W of program (R) and what is needed to re-add (R) with W fixed."""

    W: Poly                      # over states + (s,)
    Vr: Poly                     # the target that must be < 0 on {W < 1} (see impact_goal)
    model: CaptureModel
    radius: float
    options: GoalOptions
    result: SosResult
    eliminated: bool = False     # Vr is D^{2k}(V_{N−1}(0, r) − 1) over (x, s), Λ eliminated
    frame: np.ndarray | None = None  # shaped (R): the identity is in (x, s) = M ζ
    kappa: float = 1.0           # shaped (R): W = κ W₀ (the goal is κ times thinner)

    def add(self, prog: SosProgram, W: Poly | None = None) -> None:
        """Impose program (R)'s goal conditions on ``W`` (default: the goal's own) in ``prog``."""
        _goal_constraint(prog, self.model, W if W is not None else self.W, self.Vr,
                         self.radius, self.options, self.eliminated, self.frame,
                         checked=True)


def split_powers(p: Poly, var: str) -> list[Poly]:
    """[p₀, p₁, …] with p = Σ_k p_k var^k (each p_k over p.vars, free of ``var``)."""
    k = p.vars.index(var)
    parts = []
    for power in range(p.degree_in(var) + 1):
        rows = p.exps[:, k] == power
        exps = p.exps[rows].copy()
        exps[:, k] = 0
        parts.append(Poly(p.vars, exps, p.const[rows]))
    return parts


def _eliminated_target(model: CaptureModel, V: Poly, level: float) -> Poly | None:
    """D^{2k} (V(r(x, s, Λ*)) − level) over (x, s), with Λ* = −h₀/h₁ the impulse solving
    h = h₀ + Λ h₁ = 0 (7.1) and D = h₁, or None when h or r is not affine in Λ.

    With r = r₀ + Λ r₁, D·r(Λ*) = h₁ r₀ − h₀ r₁ =: ρ is polynomial, and for V of degree
    2k, D^{2k} V(ρ/D) is the homogenization of V evaluated at (ρ, D). D^{2k} ≥ 0, so the
    target has the sign of V(r) − level wherever h₁ ≠ 0 (for the massless leg h₁ = |leg|²,
    zero only where the leg has zero length). This replaces the free multiplier q_h of (R),
    whose degree would otherwise have to cancel the Λ²-terms of V(r) (measured: at degree
    4 only the trivial W ≡ 1 is feasible)."""
    h = model.impulse
    if h is None or h.degree_in(IMPULSE_VAR) != 1 or any(
            r.degree_in(IMPULSE_VAR) > 1 for r in model.reset):
        return None
    ws = model.states + (STEP_VAR,)
    h0, h1 = (q.with_vars(ws) for q in split_powers(h, IMPULSE_VAR))
    rho = []
    for r in model.reset:
        parts = split_powers(r, IMPULSE_VAR) if IMPULSE_VAR in r.vars else [r]
        r0 = parts[0].with_vars(ws)
        r1 = parts[1].with_vars(ws) if len(parts) > 1 else Poly.constant(0.0, ws)
        rho.append(h1 * r0 - h0 * r1)
    xs = model.states
    Vx = V.with_vars(xs) - float(level)
    top = Vx.degree + Vx.degree % 2
    # homogenize: each monomial of degree j gets u^{top − j}, then x → ρ, u → D
    names = tuple("__" + v for v in xs) + ("__u",)
    deg = Vx.exps.sum(axis=1)
    hom = Poly(names, np.column_stack([Vx.exps, top - deg]), Vx.const)
    return hom.subs({**{"__" + v: q for v, q in zip(xs, rho)}, "__u": h1}).with_vars(ws)


def _goal_constraint(prog, model, W, Vr, radius, o: GoalOptions, eliminated: bool,
                     frame=None, checked: bool = False) -> None:
    """q_w (W − 1) − σ_V (V_{N−1}(0, r) − 1) − q_h h − σ_R (R² − xᵀx) − σ_s (1 − s²) SOS:
    on h = 0, x ∈ B_R, |s| ≤ 1, W < 1 forces V_{N−1}(0, r) < 1 (the printed (R) writes
    +q_V(·), i.e. q_V ≤ 0; we write −σ_V with σ_V SOS). ``eliminated``: ``Vr`` is the
    Λ-free target of :func:`_eliminated_target` over (x, s) and there is no q_h.
    ``o.form == "shaped"``: the S-procedure on the goal set instead,
    −(V_{N−1}(0, r) − 1) − σ_W (1 − W) − q_h h − σ_R (R² − xᵀx) − σ_s (1 − s²) SOS
    (W < 1 ⇒ V_{N−1}(0, r) < 1 directly; see :func:`impact_goal`). ``checked``: the
    multipliers are re-checked SOS constraints (:func:`.terms.multiplier`; certificates)."""
    xs = model.states
    ws = xs + (STEP_VAR,)
    full = ws if eliminated else Vr.vars
    s = variable(STEP_VAR, full)
    Wf = W.with_vars(full)
    if o.form == "shaped":
        gens = [1.0 - Wf, ball(xs, radius, full), 1.0 - s * s]
        target = Vr
        over = ws
        if frame is not None and eliminated:
            # the same identity in the coordinates of the goal ellipsoid (x, s) = M ζ: a
            # linear change of variables preserves SOS and the implication, and makes the
            # thin goal set round (its widths differ by 10² in (x, s))
            over = tuple(f"__g{k}" for k in range(len(ws)))
            M = np.asarray(frame, dtype=float)
            sub = {v: sum(float(M[i, k]) * variable(z, over) for k, z in enumerate(over)
                          if M[i, k] != 0.0) for i, v in enumerate(ws)}
            tmp = {v: variable("__w" + v, tuple("__w" + u for u in ws)) for v in ws}
            sub = {"__w" + v: q for v, q in sub.items()}
            target = target.subs(tmp).subs(sub).with_vars(over)
            gens = [g.subs(tmp).subs(sub).with_vars(over) for g in gens]
        target = target / float(np.max(np.abs(target.const)))
        gens = [g / float(np.max(np.abs(g.const))) for g in gens]
        d = max(o.degree, target.degree, Wf.degree)
        d += d % 2
        expr = -target
        for j, g in enumerate(gens):
            k = max(0, d - g.degree)
            sigma = multiplier(prog, over, k - k % 2, f"goal_sigma{j}", checked=checked)
            expr = expr - sigma.with_vars(expr.vars) * g.with_vars(expr.vars)
        if not eliminated:
            h = model.impulse.with_vars(full)
            expr = expr - prog.new_free_poly(full, max(0, d - h.degree), name="goal_qh") * h
        prog.add_sos(expr, slack=-float(o.margin), name="goal_R",
                     **({} if eliminated else {"max_exponent": {IMPULSE_VAR: 1}}))
        return
    if o.form != "thesis":
        raise ModelError(f"GoalOptions.form must be 'shaped' or 'thesis', got {o.form!r}")
    d = max(o.degree, Vr.degree + o.sigma_degree, Wf.degree)
    d += d % 2
    power = o.qw_power if o.qw_power is not None else max(0, (d - Wf.degree) // 2)
    qw = (1.0 + (-ball(ws, 0.0, full))) ** power
    expr = qw * (Wf - 1.0)
    d = max(d, expr.degree)
    d += d % 2
    for j, g in enumerate([Vr, ball(xs, radius, full), 1.0 - s * s]):
        k = o.sigma_degree if j == 0 else max(0, d - g.degree)
        sigma = multiplier(prog, ws, k - k % 2, f"goal_sigma{j}", checked=checked)
        expr = expr - sigma.with_vars(full) * g
    if eliminated:
        prog.add_sos(expr, slack=-float(o.margin), name="goal_R")
        return
    h = model.impulse.with_vars(full)
    qh = prog.new_free_poly(full, max(0, d - h.degree), name="goal_qh")
    expr = expr - qh * h
    # Λ enters only through h = 0 and V_{N−1}(0, r): squares at most linear in Λ (the
    # σ's do not depend on Λ), so that every Gram monomial can carry a positive square
    prog.add_sos(expr, slack=-float(o.margin), max_exponent={IMPULSE_VAR: 1}, name="goal_R")


def impact_goal(model: CaptureModel, previous: Basin, options: GoalOptions) -> ImpactGoal:
    """Program (R) of 7.3.1.3: minimize ∫_{B_R × [−1, 1]} W subject to the S-procedure of
    :func:`_goal_constraint` and W ≥ 0 (SOS; without it W − 1 can be scaled freely and the
    objective is unbounded or degenerate). {W < 1} holds pairs (x, s) whose step, through
    the impact Λ of h(x, s, Λ) = 0 (7.1), lands in the (N−1)-step basin."""
    from .terms import ellipsoid_integral     # local: terms imports nothing from here

    if model.impulse is None:
        raise ModelError(f"{model.name}: program (R) is for models with impacts (h = 0)")
    xs = model.states
    full = xs + (STEP_VAR, IMPULSE_VAR)
    target = (_eliminated_target(model, previous.at_start(), previous.level)
              if options.eliminate else None)
    eliminated = target is not None
    Vr = target if eliminated else (reset_composition(previous.at_start(), model)
                                    .with_vars(full) - previous.level)
    ws = xs + (STEP_VAR,)
    if options.form == "shaped":
        return _shaped_goal(model, previous, options, Vr, eliminated)
    prog = SosProgram(f"{model.name}.goal{previous.steps}")
    a = prog.new_scalar("a")
    b = prog.new_free_poly(xs, 1, name="b").with_vars(ws)
    c = prog.new_free_poly(xs, 2, name="c").with_vars(ws)
    sv = variable(STEP_VAR, ws)
    W = a * (sv * sv) + b * sv + c
    prog.add_inequality(a - options.min_curvature, name="a_positive")
    prog.add_sos(W, name="W_nonnegative")
    _goal_constraint(prog, model, W, Vr, previous.radius, options, eliminated)
    if options.frame:
        prog.minimize(ellipsoid_integral(W, ws, goal_frame(model, previous), previous.radius))
    else:
        # ∫_{-1}^{1} W ds = (W(1) + W(−1) + 4 W(0)) / 3 (Simpson, exact: W quadratic in s)
        avg = (W.subs({STEP_VAR: 1.0}) + W.subs({STEP_VAR: -1.0})
               + 4.0 * W.subs({STEP_VAR: 0.0})) / 3.0
        prog.minimize(ellipsoid_integral(avg.with_vars(xs), xs, None, previous.radius))
    res = prog.solve(options.solve)
    if not res.status.value in ("solved", "inaccurate"):
        raise ModelError(f"{model.name}: program (R) failed ({res.status.value})")
    # the optimum lies on the boundary of the feasible set: back off by raising W (a smaller
    # {W < 1}) and certify that W alone, multipliers free (an interior point exists)
    Wb = (res.value(W) + float(options.backoff)).with_vars(ws)
    if not goal_minimum(Wb) < 1.0:
        raise ModelError(f"{model.name}: program (R) at degree {options.degree} certifies only "
                         "an empty goal ({W < 1} holds no sampled (x, s)): no inner N-step "
                         "basin can be built from it; raise GoalOptions.degree")
    cert = SosProgram(f"{model.name}.goal{previous.steps}.certificate")
    _goal_constraint(cert, model, Wb, Vr, previous.radius, options, eliminated)
    cres = cert.solve(options.solve)
    report = cres.check()
    if not report.valid:
        raise ModelError(f"{model.name}: program (R) has no valid certificate "
                         f"({cres.status.value}): {report.summary()}")
    return ImpactGoal(Wb, Vr, model, previous.radius, options, cres, eliminated)


def _zero_impact_goal(model: CaptureModel, previous: Basin) -> Poly:
    """W₀(x, s) = V_{N−1}(0, r(x, s, 0)) − the goal of a zero-impact step — over (x, s)."""
    W0 = reset_composition(previous.at_start(), model)
    if IMPULSE_VAR in W0.vars:
        W0 = W0.subs({IMPULSE_VAR: 0.0})
    return W0.with_vars(model.states + (STEP_VAR,))


def _shaped_goal(model, previous, options: GoalOptions, Vr, eliminated) -> "ImpactGoal":
    """Program (R) with the goal's shape fixed: W = κ W₀/level, W₀ the zero-impact goal, and
    the smallest certified κ ≥ 1 found by bisection on log κ.

    Measured on the impact model (7.13)–(7.14): the printed (R) certifies only the
    trivial W ≡ 1, and even with W fixed to a κ W₀ that sampling shows to be a valid goal
    (κ = 10: no violation in 10⁵ samples) its form q_w (W − 1) − σ_V (V_r − 1) is
    infeasible, while the S-procedure on the goal set, −(V_r − 1) − σ_W (1 − W) − …,
    certifies it. That form is bilinear in (σ_W, W), hence the one-parameter shape."""
    W0 = _zero_impact_goal(model, previous) / float(previous.level)
    o = replace(options, form="shaped")
    frame = goal_frame(model, previous) if options.frame else None

    def attempt(log_kappa):
        W = W0 * math.exp(-log_kappa)
        prog = SosProgram(f"{model.name}.goal{previous.steps}.certificate")
        _goal_constraint(prog, model, W, Vr, previous.radius, o, eliminated, frame)
        res = prog.solve(o.solve)
        ok = res.status.value in ("solved", "inaccurate") and res.check().valid
        return ok, (W, res)

    if options.kappa is not None:
        ok, payload = attempt(-math.log(float(options.kappa)))
        if not ok:
            raise ModelError(f"{model.name}: program (R) (shaped) does not certify the goal "
                             f"W = {options.kappa} W0 ({payload[1].status.value})")
    else:
        found = bisect(attempt, -math.log(float(options.kappa_max)), 0.0, rel_tol=0.05,
                       max_evals=int(options.bisection_evals))
        if found.payload is None:
            raise ModelError(f"{model.name}: program (R) (shaped) certifies no goal "
                             f"W = κ W0 with κ <= {options.kappa_max}: no inner N-step basin "
                             "can be built from it")
        payload = found.payload
    W, res = payload
    if not goal_minimum(W) < 1.0:
        raise ModelError(f"{model.name}: program (R) certifies only an empty goal")
    kappa = float(options.kappa) if options.kappa is not None else math.exp(-found.value)
    return ImpactGoal(W, Vr, model, previous.radius, o, res, eliminated, frame, kappa)


def goal_frame(model: CaptureModel, previous: Basin) -> np.ndarray:
    """M of the ellipsoid E = {M ζ : ‖ζ‖ ≤ 1} over (x, s) on which program (R) integrates W.

    The thesis integrates W over B_R × [−1, 1]; for a thin (N−1)-step basin (the LIPM-class
    capture strips are a few cm wide in the capture-point direction) that objective is
    minimized by the trivial W ≡ 1 (measured: any W with {W < 1} non-empty needs a
    curvature whose integral over the ball exceeds the ball's volume). As with the
    inner programs' volume proxy, we integrate over the set the goal should cover: the
    sublevel set {W₀ ≤ 1} of the zero-impact goal W₀ = V_{N−1}(0, r(x, s, 0)) (a
    quadratic form in (x, s), exact to first order: the impulse Λ of (7.14) is second
    order in the state), its flat directions capped at the ball radius."""
    xs = model.states
    ws = xs + (STEP_VAR,)
    W0 = _zero_impact_goal(model, previous)
    if W0.degree > 2:
        raise ModelError(f"{model.name}: the goal frame needs a quadratic V_{{N-1}}(0, x)")
    zero = np.zeros((1, len(ws)))
    H = np.array([[W0.diff(v).diff(u).evaluate(zero)[0] for u in ws] for v in ws])
    lam, U = np.linalg.eigh(0.5 * (H + H.T) / (2.0 * previous.level))
    axes = np.minimum(1.0 / np.sqrt(np.maximum(lam, 1e-300)), previous.radius)
    return U * axes[None, :]


def goal_minimum(W: Poly) -> float:
    """min over (x, s) of the convex quadratic W (its stationary point; +inf if W is not
    bounded below): {W < 1} is non-empty exactly when this is < 1."""
    if W.degree > 2:
        raise ModelError(f"goal_minimum needs a quadratic W, got degree {W.degree}")
    zero = np.zeros((1, W.nvars))
    g = np.array([W.diff(v).evaluate(zero)[0] for v in W.vars])
    H = np.array([[W.diff(v).diff(u).evaluate(zero)[0] for u in W.vars] for v in W.vars])
    if np.min(np.linalg.eigvalsh(0.5 * (H + H.T))) < -1e-9 * max(1.0, np.abs(H).max()):
        return -np.inf
    y = -np.linalg.lstsq(H, g, rcond=None)[0]
    if np.linalg.norm(H @ y + g) > 1e-8 * max(1.0, np.linalg.norm(g)):
        return -np.inf                 # linear along a flat direction: unbounded below
    return float(W.evaluate(y[None, :])[0])
