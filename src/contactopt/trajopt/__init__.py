"""contactopt.trajopt: trajectory optimization on one transcription core (thesis 3.3, 4, 5.1).

- :class:`TrajectoryProgram` — knot-structured NLP description: variable blocks, named
  constraint groups (equality, inequality, complementarity) with handles, per-knot costs
  by placeholders and knot ranges, bounds, keyframes, periodicity with a symmetry map.
- :func:`solve_program` / :class:`SolverOptions` — CasADi SX assembly (exact sparse
  derivatives), IPOPT by default or any ``nlpsol`` plugin, complementarity strategies
  (:class:`Relaxation`, :class:`ExactPenalty`, :class:`FischerBurmeister`) as explicit
  reformulation passes with warm-started schedules.
- :class:`ContactImplicitProblem` — the contact-implicit method of chapter 4.
- :class:`DirectCollocation`, :class:`DirconProblem` / :class:`Mode` — Hermite–Simpson
  collocation (3.14)–(3.17), DIRCON (5.3)–(5.4) and hybrid DIRCON (5.10)–(5.11);
  :class:`DirconResult` with ``interpolate`` and ``check`` (docs/dircon.md).
"""
from .complementarity import ExactPenalty, FischerBurmeister, Relaxation, natural_residual
from .collocation import DirectCollocation
from .contact_implicit import ContactImplicitProblem
from .dircon import DirconProblem, Mode
from .dircon_result import DirconResult
from .program import ConstraintHandle, ConstraintKind, CostHandle, KnotView, TrajectoryProgram
from .result import ProgramResult, StageReport, Status
from .solve import SolverOptions, solve_program
from .trajectory import CheckReport, ContactImplicitResult

__all__ = ["CheckReport", "ConstraintHandle", "ConstraintKind", "ContactImplicitProblem",
           "ContactImplicitResult", "CostHandle", "DirconProblem", "DirconResult",
           "DirectCollocation", "Mode", "ExactPenalty", "FischerBurmeister",
           "KnotView", "ProgramResult", "Relaxation", "SolverOptions", "StageReport", "Status",
           "TrajectoryProgram", "natural_residual", "solve_program"]
