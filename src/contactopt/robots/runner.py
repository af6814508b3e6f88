"""A FastRunner-class planar runner (thesis 4.2.4, Figure 4-1).

No public FastRunner model exists (MODELS.md). This is a model of the class the thesis
describes, built here with parameters chosen here:

- planar floating torso (x, z, pitch) and per leg a hip, a knee and three articulated toe
  segments hinged at the end of the shank: 3 + 2 × 5 = 13 degrees of freedom;
- the toe tips are the 6 contacts (flat ground by default, any terrain by argument);
- 16 unilateral joint limits: knee flexion and hyperextension stops (the extension stop
  carries load in stance) and both stops of every toe joint, 2 × (2 + 3 × 2);
  with the 6 contacts that makes the thesis's 22 discrete variables (2²² > 4 million modes);
- springs and tendons are massless: the toe springs are joint springs (``stiffness``,
  ``damping`` on the toe joints, entering C of (3.1) as in ``spring_flamingo``), the
  large suspensory spring reaches the knee only through the clutch (4.25)–(4.26);
- only the two hips are motors.

Simplification (said here, as the brief allows): FastRunner's legs are four-bar linkages.
This model replaces each leg's four-bar by the equivalent serial thigh–shank chain whose
knee stops stand in for the linkage's range of motion; the loop closures (which the
contact-implicit transcription does support, ``lambda_eq``) are left out because the
re-simulation check (:mod:`contactopt.trajopt.resim`) cannot step loop closures and
every result must be re-simulated.

The clutch: the knee joints carry a transmission (``gear`` 1, the columns
``left_knee``/``right_knee`` of B) that is *not* a motor: it is the channel through which
the clutched suspensory spring acts. :func:`contactopt.trajopt.clutch.add_clutch` binds
its input to ``−c_k K (q_knee − q_neutral)`` with the binary clutch state c_k, so the
torque is never free. ``clutch_channels=False`` drops the channels (2 inputs, the hips,
spring permanently disconnected). :data:`MOTORS` names the real actuators.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ContactSystem, FlatTerrain, KinematicTree, PointContact, revolute
from ._common import lift_to_ground, rod_inertia, segment

SIDES = ("left", "right")
TOES = ("front", "middle", "back")
MOTORS = ("left_hip", "right_hip")


@dataclass(frozen=True)
class RunnerParams:
    """Sizes (m), masses (kg), springs (N·m/rad, N·m·s/rad) of the runner; all chosen
    here (FastRunner-like proportions, the thesis gives none). The knee turns about −y,
    so flexion is negative; ``toe_angles`` place each toe segment's rest direction
    (rotation about +y from the shank's −z axis: negative points forward)."""

    torso_mass: float = 20.0
    torso_inertia: float = 1.0
    torso_com: float = 0.1
    thigh_mass: float = 2.0
    thigh_length: float = 0.5
    shank_mass: float = 0.8
    shank_length: float = 0.5
    toe_mass: float = 0.1
    toe_lengths: tuple = (0.14, 0.10, 0.08)
    toe_angles: tuple = (-1.3, -0.5, 1.0)
    toe_lower: float = -0.6
    toe_upper: float = 0.6
    toe_stiffness: float = 5.0
    toe_damping: float = 0.1
    knee_lower: float = -2.2
    knee_upper: float = 0.0
    knee_damping: float = 0.5
    clutch_stiffness: float = 400.0    # the suspensory spring, through the clutch
    clutch_neutral: float = -0.3       # knee angle at which that spring is unloaded
    hip_effort: float = 400.0
    mu: float = 1.0
    gravity: float = 9.81
    clutch_channels: bool = True


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def runner(p: RunnerParams = RunnerParams(), terrain=None, **options) -> ContactSystem:
    """The FastRunner-class runner (4.2.4): 13 DOF, 6 toe contacts, 16 joint limits,
    2 hip motors and (by default) the two knee-clutch channels; see the module text."""
    terrain = FlatTerrain() if terrain is None else terrain
    tree = KinematicTree("planar", gravity=p.gravity, name="runner")
    tree.add_floating_base("torso", mass=p.torso_mass, com=(0, 0, p.torso_com),
                           inertia=p.torso_inertia, shapes=(segment(0.4, "z"),))
    contacts = []
    for side in SIDES:
        tree.add_body(f"{side}_thigh", parent="torso", mass=p.thigh_mass,
                      com=(0, 0, -p.thigh_length / 2),
                      inertia=rod_inertia(p.thigh_mass, p.thigh_length),
                      joint=revolute(f"{side}_hip", "y", gear=1.0, effort=p.hip_effort),
                      shapes=(segment(p.thigh_length),))
        tree.add_body(f"{side}_shank", parent=f"{side}_thigh", mass=p.shank_mass,
                      com=(0, 0, -p.shank_length / 2),
                      inertia=rod_inertia(p.shank_mass, p.shank_length),
                      joint=revolute(f"{side}_knee", "-y", xyz=(0, 0, -p.thigh_length),
                                     gear=1.0 if p.clutch_channels else 0.0,
                                     damping=p.knee_damping, lower=p.knee_lower,
                                     upper=p.knee_upper),
                      shapes=(segment(p.shank_length),))
        for toe, length, angle in zip(TOES, p.toe_lengths, p.toe_angles):
            tree.add_body(f"{side}_{toe}_toe", parent=f"{side}_shank", mass=p.toe_mass,
                          com=(0, 0, -length / 2), inertia=rod_inertia(p.toe_mass, length),
                          joint=revolute(f"{side}_{toe}_toe", "y",
                                         xyz=(0, 0, -p.shank_length), rotation=_rot_y(angle),
                                         stiffness=p.toe_stiffness, damping=p.toe_damping,
                                         lower=p.toe_lower, upper=p.toe_upper),
                          shapes=(segment(length),))
            contacts.append(PointContact(f"{side}_{toe}_tip", f"{side}_{toe}_toe",
                                         (0, 0, -length), mu=p.mu, terrain=terrain))
    system = ContactSystem(tree, contacts, name="runner", parameters=p)
    q = np.zeros(system.nq)
    n = system.q_names
    for side, hip in (("left", -0.2), ("right", 0.3)):
        q[n.index(f"{side}_hip")] = hip
        q[n.index(f"{side}_knee")] = p.clutch_neutral
    return system.with_options(nominal_q=lift_to_ground(system, q), **options)


def motor_columns(system) -> list[int]:
    """Columns of B that are motors (the hips); the others are clutch channels."""
    return [system.actuator_names.index(m) for m in MOTORS]


__all__ = ["MOTORS", "RunnerParams", "SIDES", "TOES", "motor_columns", "runner"]
