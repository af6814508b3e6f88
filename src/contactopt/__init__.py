"""contactopt: plan, stabilize and verify the motion of robots that make and break contact.

Implements M. Posa, *Optimization for Control and Planning of Multi-contact Dynamic
Motion* (MIT, 2017). The layers are described in ``docs/architecture.md``.
"""
from __future__ import annotations

from .errors import (ContactOptError, DimensionError, InternalError, ModelError, SolveError,
                     SolverUnavailable)

__version__ = "0.1.0"

__all__ = ["ContactOptError", "DimensionError", "InternalError", "ModelError", "SolveError",
           "SolverUnavailable", "load_urdf", "ContactSystem", "__version__"]


def __getattr__(name):  # lazy: importing contactopt does not import CasADi
    if name in ("load_urdf", "ContactSystem"):
        from . import model
        return getattr(model, name)
    raise AttributeError(name)
