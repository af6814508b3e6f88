"""The study contract of DESIGN.md: what ``contactopt run STUDY`` promises.

A study writes one folder: ``metrics.json`` (one flat object with ``study``, ``quick``,
``success``, ``checks`` and the study's named numbers), its saved results, PNG figures
and a self-contained ``report.html``. ``success`` is true only when every independent
check passed. An interrupted run still writes what it has, marked unfinished.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np


MANIFEST = "report.json"


@dataclass(frozen=True)
class Study:
    """A runnable study: ``run(ctx)`` fills ``ctx`` with metrics, checks and figures."""

    name: str
    description: str
    run: Callable[["StudyRun"], None]


def _jsonable(value):
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    return value


@dataclass
class StudyRun:
    """The workspace of one study run: where it writes and what it has found so far."""

    study: str
    out: Path
    quick: bool = False
    seed: int = 0
    resume: bool = False  # continue alternations from the checkpoints in ``out``
    robot: str | None = None  # a study's robot other than its default (``--robot``)
    metrics: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)
    check_details: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    animations: list = field(default_factory=list)
    histories: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)

    def __post_init__(self):
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)

    @property
    def checkpoint_dir(self) -> Path:
        """Where long alternations checkpoint each iteration (read back when resuming)."""
        path = self.out / "checkpoints"
        path.mkdir(exist_ok=True)
        return path

    @property
    def rng(self) -> np.random.Generator:
        """A random generator seeded with the run's ``--seed``."""
        return np.random.default_rng(self.seed)

    def metric(self, name: str, value) -> None:
        """Record a named number (times in seconds, suffixed ``_s``)."""
        self.metrics[name] = _jsonable(value)

    def check(self, name: str, passed: bool, detail: str = "") -> bool:
        """Record an independent check; ``success`` requires every check to pass."""
        self.checks[name] = bool(passed)
        if detail:
            self.check_details[name] = detail
        return bool(passed)

    def figure(self, fig, name: str, caption: str = "") -> Path:
        """Save a matplotlib figure as ``name.png`` in the run folder."""
        path = self.out / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(fig)
        self.figures.append((path.name, caption))
        return path

    def animation(self, system, t, q, name: str, caption: str = "") -> Path:
        """Animate a planar motion to ``name.gif`` (and ``name.mp4`` with ffmpeg)."""
        from ..viz.animate import animate

        files = animate(system, t, q, self.out / f"{name}.gif")
        self.animations.append((files[0].name, caption))
        return files[0]

    def convergence(self, name: str, history: list[dict]) -> None:
        """Record a solver's per-iteration history (e.g. objective, infeasibility) for the
        report; each row is a dict of numbers."""
        self.histories[name] = [_jsonable(dict(row)) for row in history]

    @property
    def success(self) -> bool:
        """True when at least one check ran and every check passed."""
        return bool(self.checks) and all(self.checks.values())

    def write(self, *, finished: bool = True) -> Path:
        """Write ``metrics.json`` and ``report.html``; returns the metrics path."""
        body = {"study": self.study, "quick": self.quick, "seed": self.seed,
                "success": self.success and finished, "finished": finished,
                "checks": dict(self.checks),
                "elapsed_s": time.perf_counter() - self.started}
        body.update(self.metrics)
        path = self.out / "metrics.json"
        path.write_text(json.dumps(_jsonable(body), indent=2, sort_keys=False) + "\n")
        manifest = {"check_details": self.check_details, "figures": self.figures,
                    "animations": self.animations, "histories": self.histories,
                    "parameters": self.parameters, "notes": self.notes}
        (self.out / MANIFEST).write_text(json.dumps(_jsonable(manifest), indent=1,
                                                    default=str) + "\n")
        from ..viz.report import write_report

        write_report(self.out)
        return path
