"""Option dataclasses and enums of the SOS engine (frozen; unknown keys are rejected)."""
from __future__ import annotations

import enum
from dataclasses import dataclass, fields

from ..errors import ModelError


class Solver(enum.Enum):
    """Conic backends. Clarabel is the default (DESIGN.md); MOSEK needs a licence."""

    CLARABEL = "clarabel"
    SCS = "scs"
    MOSEK = "mosek"


class SolveStatus(enum.Enum):
    """The status of a solve (STYLE.md, principle 8)."""

    SOLVED = "solved"
    INACCURATE = "inaccurate"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration limit"
    SOLVER_ERROR = "solver error"


class _FromDict:
    @classmethod
    def from_dict(cls, values: dict):
        """Build from a mapping, naming any unknown key."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ModelError(f"unknown {cls.__name__} keys {unknown}; known keys: "
                             f"{sorted(known)}")
        return cls(**values)


@dataclass(frozen=True)
class SolveOptions(_FromDict):
    """How to solve a program.

    ``raise_on_failure``: a solver error or iteration limit raises SolveError carrying the
    status and last iterate; an infeasibility certificate is an answer, never an error."""

    solver: Solver = Solver.CLARABEL
    tol: float = 1e-8
    max_iter: int = 500
    time_limit_s: float | None = None
    verbose: bool = False                  # one progress line per solve
    solver_log: bool = False               # the solver's own iteration log
    raise_on_failure: bool = True
    direct_solve_method: str = "faer"      # Clarabel's KKT solver ("qdldl" is its default)

    def __post_init__(self):
        if not isinstance(self.solver, Solver):
            object.__setattr__(self, "solver", Solver(self.solver))
        if self.tol <= 0 or self.max_iter <= 0:
            raise ModelError(f"tol and max_iter must be positive, got {self.tol}, {self.max_iter}")


@dataclass(frozen=True)
class CheckOptions(_FromDict):
    """Tolerances of the independent certificate check.

    A Gram identity passes when its largest coefficient residual is at most
    ``residual_tol``·(1 + largest coefficient) and the Gram matrix's smallest eigenvalue is
    at least −``psd_tol``·(1 + its largest eigenvalue). With ``require_exact`` the residual
    must also be absorbed by a projection that keeps the Gram matrix PSD (an exact
    certificate up to floating-point rounding of the eigenvalue computation)."""

    residual_tol: float = 1e-6
    psd_tol: float = 1e-7
    require_exact: bool = False
    samples: int = 2000
    sample_scale: float = 1.0
    seed: int = 0
