"""N-step viable-capture basins (thesis chapter 7): inner and outer approximations, the
synthesized bang-bang policy and its validation. See docs/capture.md."""
from __future__ import annotations

from .basin import Basin
from .frames import inertia_frame
from .inner import InnerOptions, balancing_inner, stepping_inner
from .model import IMPULSE_VAR, STEP_VAR, TIME_VAR, CaptureModel
from .outer import OuterOptions, balancing_outer, stepping_outer
from .pipeline import run_chain, validate
from .policy import BangBangPolicy, policy_family, simulate
from .slices import Slice

__all__ = ["Basin", "BangBangPolicy", "CaptureModel", "IMPULSE_VAR", "InnerOptions",
           "OuterOptions", "STEP_VAR", "Slice", "TIME_VAR", "balancing_inner",
           "balancing_outer", "inertia_frame", "policy_family", "run_chain", "simulate",
           "stepping_inner", "stepping_outer", "validate"]
