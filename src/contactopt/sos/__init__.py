"""Sums-of-squares engine (thesis 3.4): polynomials, SOS programs, certificates,
bilinear alternation and region-of-attraction estimation. Knows nothing of robots."""
from __future__ import annotations

from .handles import GramHandle, NonnegativeOn, SosConstraint, SosKind
from .options import CheckOptions, SolveOptions, Solver, SolveStatus
from .polynomial import Poly, as_poly, variable, variables
from .program import SosProgram

__all__ = ["CheckOptions", "GramHandle", "NonnegativeOn", "Poly", "SolveOptions", "SolveStatus",
           "Solver", "SosConstraint", "SosKind", "SosProgram", "as_poly", "variable",
           "variables"]
