"""Live progress of the pipeline's stages on one display, and what an interrupt keeps.

:class:`ProgressBoard` shows one line per stage — stage, schedule stage and its parameter
(ε or ρ), iteration, objective, infeasibility (worst constraint group), complementarity
(natural residual), elapsed — rewritten in place on a terminal, or printed at most every
``every_s`` seconds (and at each stage's end) when the stream is a log file. Every
iteration is also kept as a history row, so the report shows each solver's convergence.

On Ctrl-C the solve core stops IPOPT at its current iterate and raises
:class:`~contactopt.trajopt.solve.SolveInterrupted` carrying that iterate;
:func:`keep_last_iterate` saves it in the run folder before the interrupt travels on to
the command line, which writes the folder marked unfinished.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..bundle import write_bundle


@dataclass
class _Row:
    stage: str
    started: float
    status: str = "running"
    iteration: int = 0
    objective: float = float("nan")
    infeasibility: float = float("nan")
    complementarity: float = float("nan")
    parameter: float = float("nan")
    sub_stage: int = 0
    note: str = ""
    ended: float | None = None
    history: list = field(default_factory=list)

    @property
    def elapsed(self) -> float:
        return (self.ended or time.perf_counter()) - self.started

    def line(self) -> str:
        if self.iteration == 0:
            numbers = self.note
        else:
            numbers = (f"stage {self.sub_stage} p={self.parameter:.0e} it {self.iteration:4d} "
                       f"J={self.objective:.4e} inf={self.infeasibility:.1e} "
                       f"compl={self.complementarity:.1e}" + (f" {self.note}" if self.note
                                                              else ""))
        return f"{self.stage:>10s} {self.status:>11s} {self.elapsed:7.1f} s  {numbers}"


class ProgressBoard:
    """One display for every stage of a run (see the module docstring)."""

    def __init__(self, stream=None, *, every_s: float = 2.0, live: bool | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.live = (live if live is not None
                     else bool(getattr(self.stream, "isatty", lambda: False)()))
        self.every_s = every_s
        self.rows: dict[str, _Row] = {}
        self._drawn = 0
        self._last_print: dict[str, float] = {}

    # ------------------------------------------------------------------ stages
    def begin(self, stage: str, note: str = "") -> None:
        """Start a stage's row on the board."""
        self.rows[stage] = _Row(stage, time.perf_counter(), note=note)
        self._show(stage, force=True)

    def end(self, stage: str, status: str, note: str = "") -> None:
        """Mark a stage finished with its status."""
        row = self.rows[stage]
        row.status, row.ended = status, time.perf_counter()
        if note:
            row.note = note
        self._show(stage, force=True)

    def solver_progress(self, stage: str):
        """A ``progress`` callable for :class:`~contactopt.trajopt.solve.SolverOptions`:
        it opens the stage if needed and records every iteration."""
        if stage not in self.rows:
            self.begin(stage)

        def report(iteration, x, f, info):
            row = self.rows[stage]
            row.iteration, row.objective = int(iteration), float(f)
            row.sub_stage = int(info.get("index", 0))
            row.parameter = float(info.get("parameter", np.nan))
            row.infeasibility = float(info["inf"](x)) if "inf" in info else np.nan
            row.complementarity = float(info["compl"](x)) if "compl" in info else np.nan
            row.history.append({"iteration": row.iteration, "stage": row.sub_stage,
                                "parameter": row.parameter, "objective": row.objective,
                                "infeasibility": row.infeasibility,
                                "complementarity": row.complementarity,
                                "elapsed_s": row.elapsed})
            self._show(stage)

        return report

    def history(self, stage: str) -> list[dict]:
        """Every iteration recorded for a stage (for the report's convergence plots)."""
        return list(self.rows[stage].history) if stage in self.rows else []

    # ------------------------------------------------------------------ display
    def _show(self, stage: str, force: bool = False) -> None:
        now = time.perf_counter()
        if self.live:
            if self._drawn:
                self.stream.write(f"\x1b[{self._drawn}F")
            for row in self.rows.values():
                self.stream.write("\x1b[2K" + row.line() + "\n")
            self._drawn = len(self.rows)
        elif force or now - self._last_print.get(stage, -np.inf) >= self.every_s:
            self.stream.write(self.rows[stage].line() + "\n")
            self._last_print[stage] = now
        self.stream.flush()


def keep_last_iterate(out: Path, name: str, last) -> Path | None:
    """Save an interrupted solve's last iterate as ``out/name`` (.json + .npz): a method
    result through its own ``save``, a bare program result as its blocks."""
    if last is None:
        return None
    path = Path(out) / name
    if hasattr(last, "save"):
        last.save(path)
    else:
        write_bundle(path, {"kind": "program-last-iterate", "program": last.to_json()},
                     last.arrays())
    return path
