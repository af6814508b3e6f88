"""The step condition (7.7) of the N-step inner approximation, by Appendix 7.A.

(7.7): V_N(T, x) < 1 ⇒ ∃ s ∈ [−1, 1] with W(x, s) < 1, where W(x, s) is the (N−1)-step
barrier after the step: W = V_{N−1}(0, r(x, s, 0)) for zero-impact models (for models with
impacts, W comes from program (R), which is not built yet: such models raise). W is a
convex quadratic in s, W − 1 = a s² + b(x) s + c(x) with a > 0, and no step exists exactly
on the union of

    4ac − b² > 0,    (b − 2a > 0) ∧ (a − b + c > 0),    (−b − 2a > 0) ∧ (a + b + c > 0),

so (7.7) holds when, on each of the three sets, V_T − 1 ≥ 0: three S-procedure
constraints (q_{V,i} = 1 here), each with the ball R² − xᵀx as one more multiplier and
the strict-feasibility slack γ of the program.
"""
from __future__ import annotations

from dataclasses import dataclass

from ...errors import ModelError
from ...sos import Poly, SosProgram
from .basin import Basin
from .model import STEP_VAR, TIME_VAR, CaptureModel
from .terms import ball, reset_composition


@dataclass(frozen=True)
class StepLinkage:
    """The quadratic-in-s decomposition of W − 1 and the sets where no step exists."""

    model: CaptureModel
    a: float
    b: Poly
    c: Poly
    radius: float

    @staticmethod
    def build(model: CaptureModel, previous: Basin, multiplier_degree: int = 2) -> "StepLinkage":
        if model.has_impacts:
            raise ModelError(f"{model.name}: the inner N-step approximation of a model with "
                             "impacts needs program (R) of 7.3.1.3, which is not implemented; "
                             "outer approximations (O2) do handle impacts")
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
        return StepLinkage(model, a.scalar_value(), b, c - previous.level, previous.radius)

    def no_step_sets(self) -> list[list[Poly]]:
        a, b, c = self.a, self.b, self.c
        return [[4.0 * a * c - b * b], [b - 2.0 * a, a - b + c], [-b - 2.0 * a, a + b + c]]

    def add(self, prog: SosProgram, V: Poly, gamma) -> None:
        """Add the three constraints for the barrier V(t, x) (decision or fixed)."""
        xs = self.model.states
        VT = V.subs({TIME_VAR: self.model.period}).with_vars(xs) if TIME_VAR in V.vars else V
        target = VT - 1.0
        top = max(target.degree, 2)
        for k, sets in enumerate(self.no_step_sets()):
            expr = target
            for j, g in enumerate(sets + [ball(xs, self.radius)]):
                d = max(0, top - max(g.degree, 0))
                d -= d % 2
                sigma, _ = prog.new_sos_poly(xs, d, name=f"link{k}_{j}")
                expr = expr - sigma * g.with_vars(xs)
            prog.add_sos(expr, slack=gamma, name=f"step_linkage{k}")
