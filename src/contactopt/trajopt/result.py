"""Results of a trajectory solve: a status that never goes silent, residuals by constraint
group, the last iterate, and save/load as JSON + NumPy ``.npz`` (STYLE.md principle 8).

Loading never runs code: ``np.load(..., allow_pickle=False)``, JSON for metadata, every
array's shape checked against the metadata before use.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum

import numpy as np

from ..bundle import read_bundle, write_bundle  # noqa: F401  (re-exported)
from ..errors import DimensionError, ModelError


class Status(Enum):
    """The solver's verdict, with our own residual check folded in."""

    SOLVED = "solved"
    FEASIBLE = "feasible"                # every residual within tolerance, but the final
                                         # (ε = 0) stage was not certified by the solver
    INACCURATE = "inaccurate"            # the solver stopped near a point, residuals too big
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    SOLVER_ERROR = "solver_error"
    INTERRUPTED = "interrupted"          # stopped by Ctrl-C; the values are the last iterate


_IPOPT = {"Solve_Succeeded": Status.SOLVED,
          "Solved_To_Acceptable_Level": Status.INACCURATE,
          "Infeasible_Problem_Detected": Status.INFEASIBLE,
          "Restoration_Failed": Status.INFEASIBLE,
          "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
          "Maximum_CpuTime_Exceeded": Status.ITERATION_LIMIT,
          "Maximum_WallTime_Exceeded": Status.ITERATION_LIMIT}


def status_from_stats(stats: dict) -> Status:
    """Map a CasADi nlpsol stats dict to a :class:`Status`."""
    name = str(stats.get("return_status", ""))
    if name in _IPOPT:
        return _IPOPT[name]
    if stats.get("success"):
        return Status.SOLVED
    low = name.lower()
    if "infeasib" in low:
        return Status.INFEASIBLE
    if "iter" in low or "limit" in low:
        return Status.ITERATION_LIMIT
    return Status.SOLVER_ERROR


@dataclass(frozen=True)
class StageReport:
    """One solve of a relaxation/penalty/smoothing schedule."""

    parameter: float          # ε (relaxation, smoothing) or ρ (penalty)
    status: str
    solver_status: str
    iterations: int
    objective: float
    complementarity: float    # natural residual max |min(G, H)| after the stage
    time_s: float


@dataclass(frozen=True)
class ProgramResult:
    """The answer of one :class:`~contactopt.trajopt.program.TrajectoryProgram` solve."""

    status: Status
    success: bool
    objective: float
    values: dict                       # block name -> (copies × size) array
    residuals: dict                    # constraint group name -> max violation
    stages: tuple = ()
    iterations: int = 0
    solve_time_s: float = 0.0
    build_time_s: float = 0.0
    solver: str = ""
    strategy: str = ""
    message: str = ""
    metadata: dict = field(default_factory=dict)

    def check(self, program, tol: float = 1e-6) -> tuple[bool, dict]:
        """Residuals of every constraint group and the bounds recomputed from
        ``program``'s expressions at these values: (passed, residuals by group)."""
        from .solve import check_program

        return check_program(program, self, tol)

    @property
    def costs(self) -> dict:
        """The value of every named cost term at the answer."""
        return dict(self.metadata.get("costs", {}))

    @property
    def max_residual(self) -> float:
        """Largest residual over the constraint groups."""
        return max(self.residuals.values(), default=0.0)

    def summary(self) -> str:
        """One line: status, objective, iterations, time and worst residual."""
        worst = max(self.residuals, key=self.residuals.get) if self.residuals else "-"
        return (f"{self.status.value}: J={self.objective:.6g}, {self.iterations} iterations, "
                f"{self.solve_time_s:.3f} s, worst residual {self.max_residual:.2e} ({worst})")

    # ------------------------------------------------------------------ persistence
    def to_json(self) -> dict:
        """Metadata for saving (values go to :meth:`arrays`)."""
        return {"status": self.status.value, "success": self.success,
                "objective": self.objective, "residuals": dict(self.residuals),
                "stages": [asdict(s) for s in self.stages], "iterations": self.iterations,
                "solve_time_s": self.solve_time_s, "build_time_s": self.build_time_s,
                "solver": self.solver, "strategy": self.strategy, "message": self.message,
                "metadata": self.metadata,
                "blocks": {k: list(v.shape) for k, v in self.values.items()}}

    @classmethod
    def from_json(cls, meta: dict, arrays: dict) -> "ProgramResult":
        """Rebuild a result from saved metadata and arrays, shapes validated."""
        try:
            shapes = meta["blocks"]
            values = {}
            for name, shape in shapes.items():
                key = f"block__{name}"
                if key not in arrays:
                    raise ModelError(f"saved result: array for block {name!r} is missing")
                arr = np.asarray(arrays[key], dtype=float)
                if list(arr.shape) != list(shape):
                    raise DimensionError(f"saved result: block {name!r} has shape "
                                         f"{arr.shape}, metadata says {tuple(shape)}")
                values[name] = arr
            stages = tuple(StageReport(**s) for s in meta.get("stages", []))
            return cls(Status(meta["status"]), bool(meta["success"]), float(meta["objective"]),
                       values, {k: float(v) for k, v in meta["residuals"].items()}, stages,
                       int(meta["iterations"]), float(meta["solve_time_s"]),
                       float(meta.get("build_time_s", 0.0)), str(meta.get("solver", "")),
                       str(meta.get("strategy", "")), str(meta.get("message", "")),
                       dict(meta.get("metadata", {})))
        except (KeyError, TypeError, ValueError) as err:
            if isinstance(err, (ModelError, DimensionError)):
                raise
            raise ModelError(f"saved result is malformed: {err!r}") from None

    def arrays(self) -> dict:
        """The values of every block, for saving."""
        return {f"block__{k}": np.asarray(v, float) for k, v in self.values.items()}


class FromProgram:
    """Status, success, objective and residuals of a method's result, read from its
    ``program`` (the :class:`ProgramResult` of the solve)."""

    program: ProgramResult

    @property
    def status(self):
        """The solve's status."""
        return self.program.status

    @property
    def success(self) -> bool:
        """True when the solve succeeded and the residual check passed."""
        return self.program.success

    @property
    def objective(self) -> float:
        """The final objective value."""
        return self.program.objective

    @property
    def residuals(self) -> dict:
        """Residual per constraint group, recomputed after the solve."""
        return self.program.residuals
