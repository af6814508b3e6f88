"""The main job end to end (thesis chapters 4 → 5): discover a gait and its contact
sequence by contact-implicit optimization, refine it by hybrid DIRCON on that sequence,
stabilize it by constrained/jump LQR and the QP controller, execute it in the
time-stepping simulator. Each stage is a function of the previous stage's result.
"""
from .gait import GaitSpec, gait_spec
from .modes import ModeSegment, clean_modes, contact_sequence

__all__ = ["GaitSpec", "ModeSegment", "clean_modes", "contact_sequence", "gait_spec"]
