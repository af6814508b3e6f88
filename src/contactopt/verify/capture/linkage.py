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

from dataclasses import dataclass

import numpy as np

from ...errors import ModelError
from ...sos import Poly, SolveOptions, SosProgram, variable
from ...sos.certificate import SosResult
from ...sos.options import _FromDict
from .basin import Basin
from .model import IMPULSE_VAR, STEP_VAR, TIME_VAR, CaptureModel
from .terms import ball, reset_composition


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
        k = W.vars.index(STEP_VAR)
        if W.degree_in(STEP_VAR) != 2:
            raise ModelError(f"{model.name}: W(x, s) has degree {W.degree_in(STEP_VAR)} in s; "
                             "Appendix 7.A needs a convex quadratic (a quadratic V_{N-1}(0, x))")
        parts = []
        for power in range(3):
            rows = W.exps[:, k] == power
            exps = W.exps[rows].copy()
            exps[:, k] = 0
            parts.append(Poly(W.vars, exps, W.const[rows]).with_vars(xs))
        c, b, a = parts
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
                sigma, _ = prog.new_sos_poly(xs, d, name=f"link{k}_{j}")
                expr = expr - sigma * g
            prog.add_sos(expr, slack=gamma, name=f"step_linkage{k}")
        if certify and self.goal is not None:
            self.goal.add(prog)


# ---- program (R) of 7.3.1.3: the goal function of models with impacts ------------------
@dataclass(frozen=True)
class GoalOptions(_FromDict):
    """Program (R): W(x, s) = a s² + b(x) s + c(x) (a convex quadratic in s, as Appendix
    7.A needs), S-procedure expression of total degree ``degree``, q_w = (1 + xᵀx + s²)^d
    with d = ``qw_power``."""

    degree: int = 4
    qw_power: int = 0
    min_curvature: float = 1e-3      # a ≥ this
    margin: float = 0.0              # strictness: expr − margin·m(x)ᵀm(x) SOS
    backoff: float = 0.05            # the certified W is W* + backoff (W* optimal for (R))
    solve: SolveOptions = SolveOptions(raise_on_failure=False)


@dataclass(frozen=True)
class ImpactGoal:
    """The solution W of program (R) and what is needed to re-add (R) with W fixed."""

    W: Poly                      # over states + (s,)
    Vr: Poly                     # V_{N−1}(0, r(x, s, Λ)) − level, over states + (s, Λ)
    model: CaptureModel
    radius: float
    options: GoalOptions
    result: SosResult

    def add(self, prog: SosProgram, W: Poly | None = None) -> None:
        """Impose program (R)'s goal conditions on ``W`` (default: the goal's own) in ``prog``.
        Impose program (R)'s goal conditions on ``W`` (default: the goal's own) in ``prog``."""
        _goal_constraint(prog, self.model, W if W is not None else self.W, self.Vr,
                         self.radius, self.options)


def _goal_constraint(prog, model, W, Vr, radius, o: GoalOptions) -> None:
    """q_w (W − 1) − σ_V (V_{N−1}(0, r) − 1) − q_h h − σ_R (R² − xᵀx) − σ_s (1 − s²) SOS:
    on h = 0, x ∈ B_R, |s| ≤ 1, W < 1 forces V_{N−1}(0, r) < 1 (the printed (R) writes
    +q_V(·), i.e. q_V ≤ 0; we write −σ_V with σ_V SOS)."""
    full = Vr.vars
    xs = model.states
    s = variable(STEP_VAR, full)
    qw = (1.0 + (-ball(xs + (STEP_VAR,), 0.0, full))) ** o.qw_power
    Wf = W.with_vars(full)
    expr = qw * (Wf - 1.0)
    d = max(o.degree, (Wf.degree + 2 * o.qw_power), Vr.degree)
    d += d % 2
    h = model.impulse.with_vars(full)
    ws = xs + (STEP_VAR,)
    for j, g in enumerate([Vr, ball(xs, radius, full), 1.0 - s * s]):
        k = max(0, d - g.degree)
        sigma, _ = prog.new_sos_poly(ws, k - k % 2, name=f"goal_sigma{j}")
        expr = expr - sigma.with_vars(full) * g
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
    Vr = (reset_composition(previous.at_start(), model).with_vars(full) - previous.level)
    ws = xs + (STEP_VAR,)
    prog = SosProgram(f"{model.name}.goal{previous.steps}")
    a = prog.new_scalar("a")
    b = prog.new_free_poly(xs, 1, name="b").with_vars(ws)
    c = prog.new_free_poly(xs, 2, name="c").with_vars(ws)
    sv = variable(STEP_VAR, ws)
    W = a * (sv * sv) + b * sv + c
    prog.add_inequality(a - options.min_curvature, name="a_positive")
    prog.add_sos(W, name="W_nonnegative")
    _goal_constraint(prog, model, W, Vr, previous.radius, options)
    # ∫_{-1}^{1} W ds = (W(1) + W(−1) + 4 W(0)) / 3 (Simpson, exact for W quadratic in s)
    avg = (W.subs({STEP_VAR: 1.0}) + W.subs({STEP_VAR: -1.0})
           + 4.0 * W.subs({STEP_VAR: 0.0})) / 3.0
    prog.minimize(ellipsoid_integral(avg.with_vars(xs), xs, None, previous.radius))
    res = prog.solve(options.solve)
    if not res.status.value in ("solved", "inaccurate"):
        raise ModelError(f"{model.name}: program (R) failed ({res.status.value})")
    # the optimum lies on the boundary of the feasible set: back off by raising W (a smaller
    # {W < 1}) and certify that W alone, multipliers free (an interior point exists)
    Wb = (res.value(W) + float(options.backoff)).with_vars(ws)
    if not _goal_nonempty(Wb, len(xs), previous.radius):
        raise ModelError(f"{model.name}: program (R) at degree {options.degree} certifies only "
                         "an empty goal ({W < 1} holds no sampled (x, s)): no inner N-step "
                         "basin can be built from it; raise GoalOptions.degree")
    cert = SosProgram(f"{model.name}.goal{previous.steps}.certificate")
    _goal_constraint(cert, model, Wb, Vr, previous.radius, options)
    cres = cert.solve(options.solve)
    report = cres.check()
    if not report.valid:
        raise ModelError(f"{model.name}: program (R) has no valid certificate "
                         f"({cres.status.value}): {report.summary()}")
    return ImpactGoal(Wb, Vr, model, previous.radius, options, cres)


def _goal_nonempty(W: Poly, n: int, radius: float, samples: int = 20000) -> bool:
    rng = np.random.default_rng(0)
    g = rng.normal(size=(samples, n))
    z = g / np.linalg.norm(g, axis=1, keepdims=True) * radius * rng.random((samples, 1)) ** (1 / n)
    # states near the origin matter most: half the samples in a ball of radius R/10
    z[: samples // 2] *= 0.1
    pts = np.column_stack([z, rng.uniform(-1.0, 1.0, samples)])
    return bool(np.any(W.evaluate(pts) < 1.0))
