"""The one small error hierarchy of contactopt (STYLE.md, principle 7).

Every message says what was expected, what came, and what to do about it, in the
user's terms. Internal invariant failures raise :class:`InternalError` instead.
"""
from __future__ import annotations


class ContactOptError(Exception):
    """Base of every error contactopt raises on purpose."""


class ModelError(ContactOptError, ValueError):
    """A model description is malformed: names the offending body, joint or contact."""


class DimensionError(ContactOptError, ValueError):
    """An argument has the wrong size or shape: names the argument, expected and got."""


class SolveError(ContactOptError, RuntimeError):
    """A solve failed. Carries the solver's status and the last iterate, so no work is lost."""

    def __init__(self, message: str, *, status: object = None, last_iterate: object = None,
                 problem: object = None):
        super().__init__(message)
        self.status = status
        self.last_iterate = last_iterate
        self.problem = problem


class SolverUnavailable(ContactOptError, RuntimeError):
    """A requested solver backend is not installed or not licensed."""


class InternalError(ContactOptError, AssertionError):
    """An internal invariant failed: a bug in contactopt, please report it."""


def check_vector(name: str, value, size: int):
    """Return ``value`` as a float vector of length ``size`` or raise a named DimensionError."""
    import numpy as np

    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != size:
        raise DimensionError(
            f"{name} must have {size} entries, got {arr.size} (shape {np.shape(value)})")
    return arr
