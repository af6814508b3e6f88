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


@dataclass(frozen=True)
class SolidGround:
    """Ground made of solid blocks ``(x_start, x_end, height)`` (each reaching down
    without end), for the step and gap variants of 4.2.4: φ is the signed distance to the
    union of the blocks, so it is continuous across a step's riser and a gap's walls
    (``PiecewiseFlat``'s φ, the height above the segment under the point, jumps there).

    Per block, with dx = max(x_start − x, x − x_end) and dz = z − height: φ = max(dz, dx)
    when dx ≤ 0 (above or inside), dx beside the block below its top, and
    √(dx² + dz²) off its corner; the ground's φ is the smallest over the blocks. The
    normal is ∇φ (the direction from the nearest point: vertical above a top, horizontal
    at a riser), the tangent (n_z, 0, −n_x). Planar models only."""

    blocks: tuple

    def __post_init__(self):
        from ..errors import ModelError

        last = -np.inf
        for k, (x0, x1, _h) in enumerate(sorted(self.blocks)):
            if not x0 < x1 or x0 < last:
                raise ModelError(f"solid ground block {k}: ({x0}, {x1}) is empty or "
                                 "overlaps the previous block")
            last = x1

    def distance(self, p, planar: bool):
        """φ at the world point p, the normal ∇φ and the tangent (planar only)."""
        import casadi as ca

        if not planar:
            from ..errors import ModelError

            raise ModelError("SolidGround is for planar models")
        x = ca.SX.sym("x", 3)
        phi = None
        for x0, x1, h in self.blocks:
            dx, dz = ca.fmax(x0 - x[0], x[0] - x1), x[2] - h
            box = ca.if_else(dx <= 0, ca.fmax(dz, dx),
                             ca.if_else(dz <= 0, dx, ca.sqrt(dx * dx + dz * dz)))
            phi = box if phi is None else ca.fmin(phi, box)
        n = ca.gradient(phi, x)
        f = ca.Function("solid_ground", [x], [phi, n])
        phi_p, n_p = f(p)
        return phi_p, n_p, ca.vertcat(n_p[2], 0, -n_p[0])

    def height_at(self, x: np.ndarray) -> np.ndarray:
        """Top of the block under each x (−1 over a gap, for drawing)."""
        x = np.asarray(x, float)
        out = np.full_like(x, -1.0)
        for x0, x1, h in self.blocks:
            out = np.where((x >= x0) & (x < x1), h, out)
        return out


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


__all__ = ["MOTORS", "RunnerParams", "SIDES", "SolidGround", "TOES", "motor_columns",
           "runner"]
