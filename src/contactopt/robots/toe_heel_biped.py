"""The underactuated planar biped of thesis 5.4.1: toe and heel contacts per foot,
passive ankle springs and dampers, a back joint, a planar floating base (20 states).

Coordinates (10): the pelvis's x, z, pitch (floating base), the back joint carrying the
upper torso, and per leg hip, knee, ankle. Every joint turns about +y, so a positive hip
swings the leg backward, a positive knee flexes it, a positive ankle points the toe
down, and a foot's pitch in the world is pelvis pitch + hip + knee + ankle (flat: 0).
Hips, knees and the back are actuated (5 inputs); each ankle is a passive torsional
spring, −k (q − 0) − b q̇ with k = 10 N·m/rad and b = 2 N·m·s/rad (thesis 5.4.1), no
actuator (gear 0). Four point contacts: each foot's toe and heel, on flat ground.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ContactSystem, FlatTerrain, KinematicTree, PointContact, revolute
from ._common import lift_to_ground, segment

SIDES = ("left", "right")


@dataclass(frozen=True)
class ToeHeelBipedParams:
    """All parameters of the 5.4.1 walker in one place.

    From the thesis (5.4.1): ankle stiffness 10 N·m/rad, damping 2 N·m·s/rad.
    From MODELS.md (Atlas-like masses, kg): pelvis 17.882, upper torso 52, upper leg
    9.209, lower leg 5.479, foot 2.05.
    Chosen here (Atlas-like, published URDF magnitudes rounded): thigh 0.374 m, shank
    0.422 m; sole 0.08 m below the ankle, toe 0.18 m ahead of it, heel 0.08 m behind;
    upper-torso centre of mass 0.30 m above the back joint (at the pelvis origin); hips at
    the pelvis origin; thigh and shank centres of mass at mid-length; foot centre of mass
    0.05 m ahead of and 0.04 m below the ankle; pitch inertias pelvis 0.12, torso 1.5,
    thigh 0.10, shank 0.08, foot 0.008 kg·m²; effort limit 300 N·m on hips, knees and back;
    knee in [0, 2.35] rad, hip in [−1.6, 1.6], ankle in [−1, 1], back in [−0.6, 0.6];
    μ = 1.0.
    """

    pelvis_mass: float = 17.882
    pelvis_inertia: float = 0.12
    torso_mass: float = 52.0
    torso_inertia: float = 1.5
    torso_com: float = 0.30
    thigh_mass: float = 9.209
    thigh_inertia: float = 0.10
    thigh_length: float = 0.374
    shank_mass: float = 5.479
    shank_inertia: float = 0.08
    shank_length: float = 0.422
    foot_mass: float = 2.05
    foot_inertia: float = 0.008
    foot_com: tuple = (0.05, 0.0, -0.04)
    toe: float = 0.18
    heel: float = 0.08
    sole: float = 0.08
    ankle_stiffness: float = 10.0
    ankle_damping: float = 2.0
    effort: float = 300.0
    hip_limit: float = 1.6
    knee_lower: float = 0.0
    knee_upper: float = 2.35
    ankle_limit: float = 1.0
    back_limit: float = 0.6
    mu: float = 1.0
    gravity: float = 9.81

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot (kg)."""
        return (self.pelvis_mass + self.torso_mass
                + 2 * (self.thigh_mass + self.shank_mass + self.foot_mass))

    def __post_init__(self):
        from ..errors import ModelError

        for name in ("pelvis_mass", "torso_mass", "thigh_mass", "shank_mass", "foot_mass",
                     "thigh_length", "shank_length", "toe", "heel"):
            if not getattr(self, name) > 0:
                raise ModelError(f"ToeHeelBipedParams.{name} must be positive, got "
                                 f"{getattr(self, name)!r}")
        if self.ankle_stiffness < 0 or self.ankle_damping < 0:
            raise ModelError("ToeHeelBipedParams: ankle stiffness and damping must be "
                             f"nonnegative, got {self.ankle_stiffness}, {self.ankle_damping}")


def toe_heel_biped(p: ToeHeelBipedParams = ToeHeelBipedParams(), **options) -> ContactSystem:
    """The 5.4.1 walker (see the module docstring) standing with its feet flat."""
    tree = KinematicTree("planar", gravity=p.gravity, name="toe-heel-biped")
    tree.add_floating_base("pelvis", mass=p.pelvis_mass, com=(0, 0, 0),
                           inertia=p.pelvis_inertia)
    tree.add_body("torso", parent="pelvis", mass=p.torso_mass, com=(0, 0, p.torso_com),
                  inertia=p.torso_inertia,
                  joint=revolute("back", "y", gear=1.0, effort=p.effort,
                                 lower=-p.back_limit, upper=p.back_limit),
                  shapes=(segment(2 * p.torso_com, "z"),))
    contacts = []
    for side in SIDES:
        tree.add_body(f"{side}_thigh", parent="pelvis", mass=p.thigh_mass,
                      com=(0, 0, -p.thigh_length / 2), inertia=p.thigh_inertia,
                      joint=revolute(f"{side}_hip", "y", gear=1.0, effort=p.effort,
                                     lower=-p.hip_limit, upper=p.hip_limit),
                      shapes=(segment(p.thigh_length),))
        tree.add_body(f"{side}_shank", parent=f"{side}_thigh", mass=p.shank_mass,
                      com=(0, 0, -p.shank_length / 2), inertia=p.shank_inertia,
                      joint=revolute(f"{side}_knee", "y", xyz=(0, 0, -p.thigh_length),
                                     gear=1.0, effort=p.effort, lower=p.knee_lower,
                                     upper=p.knee_upper),
                      shapes=(segment(p.shank_length),))
        tree.add_body(f"{side}_foot", parent=f"{side}_shank", mass=p.foot_mass,
                      com=p.foot_com, inertia=p.foot_inertia,
                      joint=revolute(f"{side}_ankle", "y", xyz=(0, 0, -p.shank_length),
                                     gear=0.0, stiffness=p.ankle_stiffness,
                                     damping=p.ankle_damping, lower=-p.ankle_limit,
                                     upper=p.ankle_limit),
                      shapes=(("segment", (-p.heel, 0, -p.sole), (p.toe, 0, -p.sole)),
                              ("segment", (0, 0, 0), (-p.heel, 0, -p.sole)),
                              ("segment", (0, 0, 0), (p.toe, 0, -p.sole))))
        for label, x in (("toe", p.toe), ("heel", -p.heel)):
            contacts.append(PointContact(f"{side}_{label}", f"{side}_foot", (x, 0, -p.sole),
                                         mu=p.mu, terrain=FlatTerrain()))
    system = ContactSystem(tree, contacts, name="toe-heel-biped", parameters=p)
    return system.with_options(nominal_q=lift_to_ground(system, standing_pose(system)),
                               **options)


def standing_pose(system, hips=(-0.2, 0.2), knees=(0.5, 0.1)) -> np.ndarray:
    """Legs apart by the given hip angles, knees bent, both feet flat (ankle = −(pitch
    + hip + knee)); the height is left at 0 (use lift_to_ground). With the default
    angles the shanks make the same angle with the vertical, so both feet touch."""
    q = np.zeros(system.nq)
    n = system.q_names
    for side, hip, knee in zip(SIDES, hips, knees):
        q[n.index(f"{side}_hip")] = hip
        q[n.index(f"{side}_knee")] = knee
        q[n.index(f"{side}_ankle")] = -(hip + knee)
    return q


__all__ = ["ToeHeelBipedParams", "standing_pose", "toe_heel_biped"]
