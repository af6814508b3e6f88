"""Sums-of-squares engine (thesis 3.4): polynomials, SOS programs, certificates,
bilinear alternation and region-of-attraction estimation. Knows nothing of robots."""
from __future__ import annotations

from .alternation import AlternationOptions, StepOutcome, alternate, ball, bisect
from .casadi_convert import from_casadi
from .certificate import CertificateReport, SosResult
from .handles import GramHandle, NonnegativeOn, SosConstraint, SosKind
from .options import CheckOptions, SolveOptions, Solver, SolveStatus
from .polynomial import Poly, as_poly, variable, variables
from .program import SosProgram
from .roa import RoaOptions, lyapunov_quadratic, roa_for_v, roa_search_v

__all__ = ["AlternationOptions", "CertificateReport", "CheckOptions", "GramHandle",
           "NonnegativeOn", "Poly", "RoaOptions", "SolveOptions", "SolveStatus", "Solver",
           "SosConstraint", "SosKind", "SosProgram", "SosResult", "StepOutcome", "alternate",
           "as_poly", "ball", "bisect", "from_casadi", "lyapunov_quadratic", "roa_for_v",
           "roa_search_v", "variable", "variables"]
