"""N-step viable-capture basins (thesis chapter 7): inner and outer approximations."""
from __future__ import annotations

from .model import IMPULSE_VAR, STEP_VAR, TIME_VAR, CaptureModel

__all__ = ["CaptureModel", "IMPULSE_VAR", "STEP_VAR", "TIME_VAR"]
