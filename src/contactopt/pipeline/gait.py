"""What the pipeline needs to know of a walking robot: feet, mirror map, stride."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError


def _swap(name: str) -> str:
    return name.replace("left", "\0").replace("right", "left").replace("\0", "right")


@dataclass(frozen=True)
class GaitSpec:
    """A periodic half gait: ``feet`` are the contacts that define modes; ``mirror`` is
    the left/right permutation of q (and v); ``forward`` the coordinate that travels."""

    robot: str
    feet: tuple[str, ...]
    stride: float
    forward: str
    pitch: str
    height: str
    pitch_limit: float
    effort_limit: float
    q_mirror: tuple[int, ...]
    u_mirror: tuple[int, ...]

    def mirror_matrix(self) -> np.ndarray:
        """Permutation (with signs) mapping q and v to their left/right mirror image (4.23)."""
        return np.eye(len(self.q_mirror))[list(self.q_mirror)]

    def input_mirror_matrix(self) -> np.ndarray:
        """Permutation mapping the inputs to their mirror image."""
        return np.eye(len(self.u_mirror))[list(self.u_mirror)]

    def mirror_foot(self, name: str) -> str:
        """Name of the contact on the other foot."""
        return _swap(name)


def gait_spec(system, *, stride: float = 0.3, pitch_limit: float = 0.1,
              effort_limit: float = 150.0) -> GaitSpec:
    """The half-gait description of a planar biped whose names say left and right."""
    q_names, u_names = list(system.q_names), list(system.actuator_names)
    try:
        q_mirror = tuple(q_names.index(_swap(n)) for n in q_names)
        u_mirror = tuple(u_names.index(_swap(n)) for n in u_names)
    except ValueError:
        raise ModelError(f"model {system.name!r}: every left_* coordinate needs a right_* "
                         "partner for the half-gait symmetry (4.23)") from None
    from ..model.constraints import PointContact

    feet = tuple(c.name for c in system.contacts if isinstance(c.constraint, PointContact))
    base = [n for n in q_names if n.endswith("_x")]
    if not base:
        raise ModelError(f"model {system.name!r} has no planar floating base to walk with")
    root = base[0][:-2]
    return GaitSpec(system.name, feet, stride, f"{root}_x", f"{root}_pitch", f"{root}_z",
                    pitch_limit, effort_limit, q_mirror, u_mirror)
