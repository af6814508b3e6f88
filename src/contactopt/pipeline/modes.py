"""The contact sequence a contact-implicit solution discovered, cleaned into modes.

Per knot, a foot is in contact when its normal force exceeds ``force_tol`` (a fraction of
the robot's weight). Runs of equal contact sets become modes; a run shorter than
``min_knots`` (a one-knot blip the relaxation left) is merged into its predecessor. The
knots carry the backward-Euler forces of the step that ends there (4.2), so mode j spans
the time of its steps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ModeSegment:
    """Feet in contact over steps ``start … stop − 1`` (step k ends at knot k + 1)."""

    feet: tuple[str, ...]
    start: int
    stop: int
    duration: float

    @property
    def steps(self) -> int:
        """Number of contact-implicit steps in the segment."""
        return self.stop - self.start


def contact_sequence(system, result, feet, *, force_tol: float = 0.02) -> list[tuple]:
    """The set of feet in contact at each step of a ContactImplicitResult."""
    weight = sum(b.mass for b in system.tree.bodies) * system.tree.gravity
    index = {c.name: c.index for c in system.contacts}
    return [tuple(f for f in feet if result.lambda_n[k, index[f]] > force_tol * weight)
            for k in range(result.lambda_n.shape[0])]


def clean_modes(sequence: list[tuple], h: np.ndarray, *, min_steps: int = 2) -> list[ModeSegment]:
    """Runs of equal sets, blips shorter than ``min_steps`` merged into the previous run."""
    runs: list[list] = []
    for k, feet in enumerate(sequence):
        if runs and runs[-1][0] == feet:
            runs[-1][2] = k + 1
        else:
            runs.append([feet, k, k + 1])
    merged: list[list] = []
    for run in runs:
        if merged and (run[2] - run[1] < min_steps or run[0] == merged[-1][0]):
            merged[-1][2] = run[2]
        else:
            merged.append(run)
    if len(merged) > 1 and merged[0][2] - merged[0][1] < min_steps:
        merged[1][1] = merged[0][1]
        merged.pop(0)
    return [ModeSegment(tuple(f), a, b, float(np.sum(h[a:b]))) for f, a, b in merged]
