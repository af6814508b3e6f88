"""Planar walkers: the five-link biped and Spring Flamingo (thesis 4.2.3, 5.4.1)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ContactSystem, FlatTerrain, KinematicTree, PointContact, revolute
from ._common import lift_to_ground, segment

SIDES = ("left", "right")


@dataclass(frozen=True)
class FiveLinkParams:
    """RABBIT-like five-link biped (MODELS.md): planar floating torso, hips and knees
    actuated, point feet. The shin's centre of mass (mid-shin) is chosen here.
    The knee bends the shin backward for positive angles (rotation about +y)."""

    torso_mass: float = 12.0
    torso_com: float = 0.3125
    torso_inertia: float = 1.33
    thigh_mass: float = 6.4
    thigh_length: float = 0.4
    thigh_com: float = 0.2
    thigh_inertia: float = 0.47
    shin_mass: float = 3.2
    shin_length: float = 0.4
    shin_com: float = 0.2
    shin_inertia: float = 0.2
    damping: float = 0.2
    effort: float = 300.0
    knee_lower: float = 0.1
    knee_upper: float = 0.75
    mu: float = 0.7
    gravity: float = 9.81


def five_link_biped(p: FiveLinkParams = FiveLinkParams(), **options) -> ContactSystem:
    """RABBIT-like five-link planar biped with point feet (MODELS.md)."""
    tree = KinematicTree("planar", gravity=p.gravity, name="five-link-biped")
    tree.add_floating_base("torso", mass=p.torso_mass, com=(0, 0, p.torso_com),
                           inertia=p.torso_inertia,
                           shapes=(segment(2 * p.torso_com, "z"),))
    contacts = []
    for side in SIDES:
        tree.add_body(f"{side}_thigh", parent="torso", mass=p.thigh_mass,
                      com=(0, 0, -p.thigh_com), inertia=p.thigh_inertia,
                      joint=revolute(f"{side}_hip", "y", gear=1.0, effort=p.effort,
                                     damping=p.damping),
                      shapes=(segment(p.thigh_length),))
        tree.add_body(f"{side}_shin", parent=f"{side}_thigh", mass=p.shin_mass,
                      com=(0, 0, -p.shin_com), inertia=p.shin_inertia,
                      joint=revolute(f"{side}_knee", "y", xyz=(0, 0, -p.thigh_length),
                                     gear=1.0, effort=p.effort, damping=p.damping,
                                     lower=p.knee_lower, upper=p.knee_upper),
                      shapes=(segment(p.shin_length),))
        contacts.append(PointContact(f"{side}_foot", f"{side}_shin", (0, 0, -p.shin_length),
                                     mu=p.mu, terrain=FlatTerrain()))
    system = ContactSystem(tree, contacts, name="five-link-biped", parameters=p)
    # standing: legs apart by ±0.25 rad at the hip, knees slightly bent
    q = np.zeros(system.nq)
    names = system.q_names
    q[names.index("left_hip")], q[names.index("right_hip")] = -0.25, 0.15
    q[names.index("left_knee")], q[names.index("right_knee")] = 0.2, 0.3
    return system.with_options(nominal_q=lift_to_ground(system, q), **options)


@dataclass(frozen=True)
class FlamingoParams:
    """Spring Flamingo (MODELS.md): 7 links, hips, knees and ankles actuated, toe and heel
    contacts. Chosen here: thigh and shank centres of mass at mid-length, the foot's at
    the middle of the sole, contacts at ankle height (a flat sole), μ = 1.0. The knee turns
    about −y, so the published knee range [−1.5, 0] is flexion. ``ankle_stiffness`` and
    ``ankle_damping`` give the passive-ankle variant (0.1 N·m/rad, 0.1 N·m·s/rad) when
    ``passive_ankles``."""

    torso_mass: float = 12.0
    torso_inertia: float = 0.25
    torso_com: float = 0.20
    thigh_mass: float = 0.4598
    thigh_inertia: float = 0.01256
    thigh_length: float = 0.42
    shank_mass: float = 0.306
    shank_inertia: float = 0.00952
    shank_length: float = 0.42
    foot_mass: float = 0.3466
    foot_inertia: float = 0.0015
    toe: float = 0.1725
    heel: float = 0.0575
    hip_limit: float = 1.25
    knee_lower: float = -1.5
    knee_upper: float = 0.0
    ankle_limit: float = 1.1
    effort: float = 300.0
    mu: float = 1.0
    passive_ankles: bool = False
    ankle_stiffness: float = 0.1
    ankle_damping: float = 0.1
    gravity: float = 9.81


def spring_flamingo(p: FlamingoParams = FlamingoParams(), **options) -> ContactSystem:
    """Spring Flamingo (4.2.3): seven planar links, toe and heel contacts, ankle springs."""
    tree = KinematicTree("planar", gravity=p.gravity, name="spring-flamingo")
    tree.add_floating_base("torso", mass=p.torso_mass, com=(0, 0, p.torso_com),
                           inertia=p.torso_inertia, shapes=(segment(2 * p.torso_com, "z"),))
    contacts = []
    ankle = dict(gear=0.0, stiffness=p.ankle_stiffness, damping=p.ankle_damping) \
        if p.passive_ankles else dict(gear=1.0)
    for side in SIDES:
        tree.add_body(f"{side}_thigh", parent="torso", mass=p.thigh_mass,
                      com=(0, 0, -p.thigh_length / 2), inertia=p.thigh_inertia,
                      joint=revolute(f"{side}_hip", "y", gear=1.0, effort=p.effort,
                                     lower=-p.hip_limit, upper=p.hip_limit),
                      shapes=(segment(p.thigh_length),))
        tree.add_body(f"{side}_shank", parent=f"{side}_thigh", mass=p.shank_mass,
                      com=(0, 0, -p.shank_length / 2), inertia=p.shank_inertia,
                      joint=revolute(f"{side}_knee", "-y", xyz=(0, 0, -p.thigh_length),
                                     gear=1.0, effort=p.effort, lower=p.knee_lower,
                                     upper=p.knee_upper),
                      shapes=(segment(p.shank_length),))
        tree.add_body(f"{side}_foot", parent=f"{side}_shank", mass=p.foot_mass,
                      com=((p.toe - p.heel) / 2, 0, 0), inertia=p.foot_inertia,
                      joint=revolute(f"{side}_ankle", "y", xyz=(0, 0, -p.shank_length),
                                     effort=p.effort, lower=-p.ankle_limit,
                                     upper=p.ankle_limit, **ankle),
                      shapes=(("segment", (-p.heel, 0, 0), (p.toe, 0, 0)),))
        for label, x in (("toe", p.toe), ("heel", -p.heel)):
            contacts.append(PointContact(f"{side}_{label}", f"{side}_foot", (x, 0, 0),
                                         mu=p.mu, terrain=FlatTerrain()))
    system = ContactSystem(tree, contacts, name="spring-flamingo", parameters=p)
    q = np.zeros(system.nq)
    n = system.q_names
    for side, hip in (("left", -0.3), ("right", 0.3)):
        q[n.index(f"{side}_hip")] = hip
        q[n.index(f"{side}_knee")] = -0.3
        # feet flat: the foot's pitch hip − knee + ankle (knee about −y) is zero
        q[n.index(f"{side}_ankle")] = -(hip - q[n.index(f"{side}_knee")])
    return system.with_options(nominal_q=lift_to_ground(system, q), **options)


__all__ = ["FiveLinkParams", "FlamingoParams", "five_link_biped", "spring_flamingo"]
