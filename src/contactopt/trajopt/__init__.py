"""contactopt.trajopt: trajectory optimization on one transcription core (thesis 3.3, 4, 5.1).

- :class:`TrajectoryProgram` — knot-structured NLP description: variable blocks, named
  constraint groups (equality, inequality, complementarity) with handles, per-knot costs
  by placeholders and knot ranges, bounds, keyframes, periodicity with a symmetry map.
- :func:`solve_program` / :class:`SolverOptions` — CasADi SX assembly (exact sparse
  derivatives), IPOPT by default or any ``nlpsol`` plugin, complementarity strategies
  (:class:`Relaxation`, :class:`ExactPenalty`, :class:`FischerBurmeister`) as explicit
  reformulation passes with warm-started schedules.
- :class:`ContactImplicitProblem` — the contact-implicit method of chapter 4.
"""
from .complementarity import ExactPenalty, FischerBurmeister, Relaxation, natural_residual
from .contact_implicit import ContactImplicitProblem
from .program import ConstraintHandle, ConstraintKind, CostHandle, KnotView, TrajectoryProgram
from .result import ProgramResult, StageReport, Status
from .solve import SolverOptions, solve_program
from .trajectory import CheckReport, ContactImplicitResult

__all__ = ["CheckReport", "ConstraintHandle", "ConstraintKind", "ContactImplicitProblem",
           "ContactImplicitResult", "CostHandle", "ExactPenalty", "FischerBurmeister",
           "KnotView", "ProgramResult", "Relaxation", "SolverOptions", "StageReport", "Status",
           "TrajectoryProgram", "natural_residual", "solve_program"]
