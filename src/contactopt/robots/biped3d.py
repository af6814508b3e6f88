"""An Atlas-like 3D biped (thesis 5.4.3): floating pelvis, six joints per leg, flat feet.

Thesis 5.4.3 gives the model's class, not its numbers: six degrees of freedom per leg
(three at the hip, one at the knee, two at the ankle), a floating base, a 36-dimensional
state and eight contact points at the corners of the feet. MODELS.md adds no parameters,
so every number of :class:`Biped3DParams` is chosen here, with Atlas-like magnitudes
(segment lengths, masses, foot size of the Boston Dynamics Atlas as commonly published,
the upper body lumped into the pelvis since the thesis's model has no back joints).

Coordinates: the base is Pinocchio's free-flyer, ``q = (x, y, z, qx, qy, qz, qw, joints)``
(nq = 19) and ``v = (body-frame linear, body-frame angular, joint rates)`` (nv = 18), so the
state has 2·18 = 36 entries in minimal (tangent) terms. Per leg, in order: hip yaw (z),
hip roll (x), hip pitch (y), knee (y, positive flexes), ankle pitch (y), ankle roll (x).
The left leg is at +y. All twelve joints are actuated; the knee has a unilateral limit
(no hyperextension), the others are free.

The model is symmetric under the reflection y → −y that swaps the legs:
:func:`mirror_maps` gives the linear maps on q and v (used for periodic gaits).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ContactSystem, FlatTerrain, KinematicTree, PointContact, revolute

SIDES = (("left", 1.0), ("right", -1.0))
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
CORNERS = (("toe_out", 1, 1), ("toe_in", 1, -1), ("heel_out", -1, 1), ("heel_in", -1, -1))


@dataclass(frozen=True)
class Biped3DParams:
    """Atlas-like parameters, all chosen here (MODELS.md gives none). Lengths in m,
    masses in kg, inertias (diagonal, about the centre of mass) in kg·m²."""

    pelvis_mass: float = 60.0               # pelvis, torso, arms and head lumped
    pelvis_com: float = 0.25                # height of the upper body's centre of mass
    pelvis_inertia: tuple = (5.0, 4.2, 1.6)
    hip_width: float = 0.11                 # half distance between the hips
    hip_drop: float = 0.05                  # hip joints below the pelvis frame
    yaw_link_mass: float = 1.9
    roll_link_mass: float = 0.9
    small_inertia: tuple = (0.003, 0.003, 0.003)
    thigh_mass: float = 8.2
    thigh_length: float = 0.42
    thigh_inertia: tuple = (0.12, 0.12, 0.02)
    shin_mass: float = 4.5
    shin_length: float = 0.42
    shin_inertia: tuple = (0.07, 0.07, 0.01)
    talus_mass: float = 0.1
    talus_inertia: tuple = (1e-4, 1e-4, 1e-4)
    foot_mass: float = 2.0
    foot_inertia: tuple = (0.002, 0.007, 0.008)
    sole_depth: float = 0.08                # ankle axis above the sole
    toe: float = 0.17                       # sole corners: x from the ankle, forward
    heel: float = 0.08                      #   and backward
    half_width: float = 0.06                #   and y to either side
    knee_lower: float = 0.0
    knee_upper: float = 2.3
    effort: float = 400.0
    mu: float = 1.0
    gravity: float = 9.81

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot (kg)."""
        return self.pelvis_mass + 2 * (self.yaw_link_mass + self.roll_link_mass
                                       + self.thigh_mass + self.shin_mass + self.talus_mass
                                       + self.foot_mass)


def corner_contacts(side: str) -> tuple[str, ...]:
    """The four sole-corner contact names of one foot."""
    return tuple(f"{side}_{c}" for c, _, _ in CORNERS)


def biped3d(p: Biped3DParams = Biped3DParams(), **options) -> ContactSystem:
    """The Atlas-like 3D biped standing with knees bent and both feet flat."""
    tree = KinematicTree("3d", gravity=p.gravity, name="biped3d")
    tree.add_floating_base("pelvis", mass=p.pelvis_mass, com=(0, 0, p.pelvis_com),
                           inertia=p.pelvis_inertia,
                           shapes=(("segment", (0, 0, 0), (0, 0, 2 * p.pelvis_com)),
                                   ("segment", (0, -p.hip_width, 0), (0, p.hip_width, 0))))
    contacts = []
    small = p.small_inertia
    for side, sy in SIDES:
        def link(name, parent, joint, mass, com, inertia, shapes=()):
            tree.add_body(f"{side}_{name}", parent=parent, mass=mass, com=com,
                          inertia=inertia, joint=joint, shapes=shapes)

        act = dict(gear=1.0, effort=p.effort)
        link("yaw_link", "pelvis", revolute(f"{side}_hip_yaw", "z",
                                            xyz=(0, sy * p.hip_width, -p.hip_drop), **act),
             p.yaw_link_mass, (0, 0, 0), small)
        link("roll_link", f"{side}_yaw_link", revolute(f"{side}_hip_roll", "x", **act),
             p.roll_link_mass, (0, 0, 0), small)
        link("thigh", f"{side}_roll_link", revolute(f"{side}_hip_pitch", "y", **act),
             p.thigh_mass, (0, 0, -p.thigh_length / 2), p.thigh_inertia,
             (("segment", (0, 0, 0), (0, 0, -p.thigh_length)),))
        link("shin", f"{side}_thigh",
             revolute(f"{side}_knee", "y", xyz=(0, 0, -p.thigh_length), lower=p.knee_lower,
                      upper=p.knee_upper, **act),
             p.shin_mass, (0, 0, -p.shin_length / 2), p.shin_inertia,
             (("segment", (0, 0, 0), (0, 0, -p.shin_length)),))
        link("talus", f"{side}_shin",
             revolute(f"{side}_ankle_pitch", "y", xyz=(0, 0, -p.shin_length), **act),
             p.talus_mass, (0, 0, 0), p.talus_inertia)
        corners = [(x * (p.toe if x > 0 else p.heel), w * sy * p.half_width, -p.sole_depth)
                   for _, x, w in CORNERS]
        link("foot", f"{side}_talus", revolute(f"{side}_ankle_roll", "x", **act),
             p.foot_mass, ((p.toe - p.heel) / 2, 0, -p.sole_depth / 2), p.foot_inertia,
             tuple(("segment", corners[a], corners[b]) for a, b in ((0, 1), (1, 3), (3, 2),
                                                                   (2, 0))))
        for (label, _, _), pt in zip(CORNERS, corners):
            contacts.append(PointContact(f"{side}_{label}", f"{side}_foot", pt, mu=p.mu,
                                         terrain=FlatTerrain()))
    system = ContactSystem(tree, contacts, name="biped3d", parameters=p)
    return system.with_options(nominal_q=standing_pose(system), **options)


def standing_pose(system, *, crouch: float = 0.3) -> np.ndarray:
    """Both feet flat on the ground under the hips, knees bent by 2·crouch."""
    q = np.array(system.nominal_q, float)
    q[3:7] = (0, 0, 0, 1)
    n = system.q_names
    for side, _ in SIDES:
        q[n.index(f"{side}_hip_pitch")] = -crouch
        q[n.index(f"{side}_knee")] = 2 * crouch
        q[n.index(f"{side}_ankle_pitch")] = -crouch
    q[2] = 0.0
    q[2] = -float(np.min(system.phi(q)[:8]))
    return q


def mirror_maps(system) -> tuple[np.ndarray, np.ndarray]:
    """(M_q, M_v): the reflection y → −y with the legs swapped, as linear maps on q, v.

    Base: y and the body-frame lateral velocity change sign; a reflected rotation keeps
    its pitch and negates roll and yaw, so (qx, qy, qz, qw) ↦ (−qx, qy, −qz, qw) and the
    body angular velocity (ωx, ωy, ωz) ↦ (−ωx, ωy, −ωz). Joints: left ↔ right, with the
    sign of every roll and yaw joint flipped (pitch and knee keep theirs).
    """
    def joint_map(names, base):
        M = np.zeros((len(names), len(names)))
        for i, (j, s) in enumerate(base):
            M[i, j] = s
        for i, name in enumerate(names[len(base):], start=len(base)):
            side, rest = name.split("_", 1)
            other = ("right" if side == "left" else "left") + "_" + rest
            sign = -1.0 if ("roll" in rest or "yaw" in rest) else 1.0
            M[i, names.index(other)] = sign
        return M

    q_base = [(0, 1), (1, -1), (2, 1), (3, -1), (4, 1), (5, -1), (6, 1)]
    v_base = [(0, 1), (1, -1), (2, 1), (3, -1), (4, 1), (5, -1)]
    return (joint_map(list(system.q_names), q_base), joint_map(list(system.v_names), v_base))


__all__ = ["Biped3DParams", "biped3d", "corner_contacts", "mirror_maps", "standing_pose"]
