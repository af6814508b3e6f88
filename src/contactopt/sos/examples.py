"""Canonical SOS programs with known answers (STYLE.md, principle 10).

Each :class:`CanonicalProblem` has ``build()`` (a fresh program) and ``check(result)``
(the known answer, independent of the solver); the tests run every problem on every
installed backend that is accurate enough for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .certificate import SosResult
from .options import CheckOptions, SolveStatus, Solver
from .polynomial import Poly, variables
from .program import SosProgram


@dataclass(frozen=True)
class CanonicalProblem:
    name: str
    description: str
    build: Callable[[], SosProgram]
    check: Callable[[SosResult], bool]
    solvers: tuple = (Solver.CLARABEL, Solver.SCS)


def _xy():
    return variables("x y")


def motzkin() -> Poly:
    """x⁴y² + x²y⁴ − 3x²y² + 1: nonnegative (AM–GM) but not a sum of squares."""
    x, y = _xy()
    return x ** 4 * y ** 2 + x ** 2 * y ** 4 - 3 * x ** 2 * y ** 2 + 1


def goldstein_price() -> Poly:
    """The Goldstein–Price function; global minimum 3 at (0, −1)."""
    x, y = _xy()
    a = 1 + (x + y + 1) ** 2 * (19 - 14 * x + 3 * x ** 2 - 14 * y + 6 * x * y + 3 * y ** 2)
    b = 30 + (2 * x - 3 * y) ** 2 * (18 - 32 * x + 12 * x ** 2 + 48 * y - 36 * x * y
                                     + 27 * y ** 2)
    return a * b


def _lower_bound(p: Poly, name: str) -> Callable[[], SosProgram]:
    def build() -> SosProgram:
        prog = SosProgram(name)
        t = prog.new_scalar("t")
        prog.add_sos(p - t, name="p - t")
        prog.maximize(t)
        return prog
    return build


def _feasibility(p: Poly, name: str) -> Callable[[], SosProgram]:
    def build() -> SosProgram:
        prog = SosProgram(name)
        prog.add_sos(p, name="p")
        return prog
    return build


def _circle() -> SosProgram:
    """min x + y on x² + y² = 1 (an equality multiplier): −√2."""
    x, y = _xy()
    prog = SosProgram("circle")
    t = prog.new_scalar("t")
    prog.add_nonnegative_on(x + y - t, eqs=[x ** 2 + y ** 2 - 1], eq_multiplier_degree=0)
    prog.maximize(t)
    return prog


EIG_MATRIX = np.array([[2.0, 1.0, 0.5, 0.0], [1.0, -1.0, 0.3, 0.2],
                       [0.5, 0.3, 0.0, -0.7], [0.0, 0.2, -0.7, 1.5]])


def _smallest_eigenvalue() -> SosProgram:
    """max t s.t. M − tI ⪰ 0: λ_min(M) (reveals any error in the PSD triangle order)."""
    prog = SosProgram("eig")
    t = prog.new_scalar("t")
    P = prog.new_psd_matrix(4, name="P")
    for i in range(4):
        for j in range(i, 4):
            prog.add_equality(prog.psd_entry(P, i, j), EIG_MATRIX[i, j] - (t if i == j else 0.0))
    prog.maximize(t)
    return prog


# tolerances that first-order solvers (SCS) also meet; Clarabel's residuals are far smaller
TOLERANT = CheckOptions(residual_tol=1e-5, psd_tol=1e-5)


def _objective_is(value: float, tol: float) -> Callable[[SosResult], bool]:
    return lambda res: abs(res.objective - value) <= tol and res.check(TOLERANT).valid


def _infeasible(res: SosResult) -> bool:
    return res.status is SolveStatus.INFEASIBLE and not res.check(TOLERANT).valid


def _certified(res: SosResult) -> bool:
    return res.check().valid


def all_problems() -> dict[str, CanonicalProblem]:
    """The canonical SOS problems with known answers, by name (used by tests and benches)."""
    x, y = _xy()
    problems = [
        CanonicalProblem("goldstein_price", "SOS lower bound of Goldstein–Price is 3",
                         _lower_bound(goldstein_price(), "goldstein_price"),
                         _objective_is(3.0, 1e-3), (Solver.CLARABEL,)),
        CanonicalProblem("quartic", "x⁴ − 3x² + y² + 2 has minimum −1/4",
                         _lower_bound(x ** 4 - 3 * x ** 2 + y ** 2 + 2, "quartic"),
                         _objective_is(-0.25, 1e-4)),
        CanonicalProblem("motzkin", "the Motzkin polynomial is not SOS: infeasible",
                         _feasibility(motzkin(), "motzkin"), _infeasible),
        CanonicalProblem("motzkin_times_norm", "Motzkin·(x² + y² + 1) is SOS",
                         _feasibility(motzkin() * (x ** 2 + y ** 2 + 1), "motzkin_norm"),
                         _certified, (Solver.CLARABEL,)),
        CanonicalProblem("x2_minus_1", "x² − 1 is not SOS: infeasible, never verified",
                         _feasibility(x ** 2 - 1, "x2_minus_1"), _infeasible),
        CanonicalProblem("circle", "min x + y on the unit circle is −√2", _circle,
                         _objective_is(-math.sqrt(2), 1e-4)),
        CanonicalProblem("smallest_eigenvalue", "max t with M − tI ⪰ 0 is λ_min(M)",
                         _smallest_eigenvalue,
                         _objective_is(float(np.linalg.eigvalsh(EIG_MATRIX)[0]), 1e-4)),
    ]
    return {p.name: p for p in problems}
