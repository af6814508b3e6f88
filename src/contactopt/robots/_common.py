"""Helpers shared by the model factories."""
from __future__ import annotations

import numpy as np


def rod_inertia(mass: float, length: float) -> float:
    """Inertia of a thin uniform rod about its centre, m l² / 12."""
    return mass * length ** 2 / 12.0


def segment(length: float, axis: str = "-z"):
    """Drawing shape: a segment from the body origin along ``axis``."""
    sign = -1.0 if axis.startswith("-") else 1.0
    end = np.zeros(3)
    end["xyz".index(axis[-1])] = sign * length
    return ("segment", (0.0, 0.0, 0.0), tuple(end))


def lift_to_ground(system, q: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """Shift a planar floating base's height so the lowest terrain contact touches down."""
    q = np.array(q, dtype=float)
    from ..model.constraints import PointContact

    gaps = [system.phi(q)[c.index] for c in system.contacts
            if isinstance(c.constraint, PointContact)]
    if gaps:
        q[1] += clearance - min(gaps)
    return q
