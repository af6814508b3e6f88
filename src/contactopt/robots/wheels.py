"""The rimless wheel (6.4.2) and the balancing robot built on it (6.4.4)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import (ContactSystem, FlatTerrain, InclinedPlane, KinematicTree, PointContact,
                     fixed, revolute)


@dataclass(frozen=True)
class RimlessWheelParams:
    """Hub of mass 1 kg and inertia 1 kg·m² (the published model of MODELS.md), massless
    spokes of 1 m, on a slope descending along +x. Spoke k points at angle 2πk/n from the
    body's downward axis."""

    mass: float = 1.0
    inertia: float = 1.0
    spoke_length: float = 1.0
    spokes: int = 8
    slope: float = 0.08
    mu: float = 1.0
    gravity: float = 9.81

    @property
    def half_angle(self) -> float:
        """α: half the angle between neighbouring spokes (π/8 for 8 spokes)."""
        return np.pi / self.spokes


def spoke_tip(angle: float, length: float) -> tuple[float, float, float]:
    """Body-frame tip of a spoke at ``angle`` from the downward axis: R_y(angle)(0, 0, −l)."""
    return (-length * np.sin(angle), 0.0, -length * np.cos(angle))


def rimless_wheel(p: RimlessWheelParams = RimlessWheelParams(), **options) -> ContactSystem:
    """The rimless wheel of 6.4.2 on a slope: spokes as point contacts on a planar base."""
    tree = KinematicTree("planar", gravity=p.gravity, name="rimless-wheel")
    angles = 2 * np.pi * np.arange(p.spokes) / p.spokes
    tips = [spoke_tip(a, p.spoke_length) for a in angles]
    tree.add_floating_base("hub", mass=p.mass, inertia=p.inertia,
                           shapes=tuple(("segment", (0, 0, 0), t) for t in tips))
    terrain = InclinedPlane(p.slope)
    contacts = [PointContact(f"spoke{k}", "hub", t, mu=p.mu, terrain=terrain)
                for k, t in enumerate(tips)]
    # standing on spokes 0 and 1: pitch so they straddle the plane's normal
    theta = -(p.half_angle) + p.slope
    R = np.array([[np.cos(theta), np.sin(theta)], [-np.sin(theta), np.cos(theta)]])
    tip0 = R @ np.array([tips[0][0], tips[0][2]])
    x = 0.0
    z = terrain.height_at(np.array(x + tip0[0])).item() - tip0[1]
    q0 = np.array([x, z, theta])
    return ContactSystem(tree, contacts, nominal_q=q0, name="rimless-wheel", parameters=p,
                         **options)


@dataclass(frozen=True)
class BalancingRobotParams:
    """Two legs fixed at ±π/8 to a hub, an actuated torso above (6.4.4, MODELS.md).
    Hub 1 kg with a small inertia (0.01 kg·m², chosen here); legs 0.5 kg, 1 m, centre of
    mass at 0.5 m; torso 1 kg at 0.5 m above the hub with I = 0.5 kg·m²."""

    hub_mass: float = 1.0
    hub_inertia: float = 0.01
    leg_mass: float = 0.5
    leg_length: float = 1.0
    leg_com: float = 0.5
    leg_angle: float = np.pi / 8
    torso_mass: float = 1.0
    torso_com: float = 0.5
    torso_inertia: float = 0.5
    mu: float = 1.0
    effort: float = np.inf
    gravity: float = 9.81


def balancing_robot(p: BalancingRobotParams = BalancingRobotParams(),
                    **options) -> ContactSystem:
    """The balancing robot of 6.4.4: two fixed legs on a hub and an actuated torso."""
    tree = KinematicTree("planar", gravity=p.gravity, name="balancing-robot")
    tree.add_floating_base("hub", mass=p.hub_mass, inertia=p.hub_inertia,
                           shapes=(("circle", (0, 0, 0), 0.05),))
    contacts = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        rot = np.array([[np.cos(sign * p.leg_angle), 0, np.sin(sign * p.leg_angle)],
                        [0, 1, 0],
                        [-np.sin(sign * p.leg_angle), 0, np.cos(sign * p.leg_angle)]])
        inertia = p.leg_mass * p.leg_length ** 2 / 12.0
        tree.add_body(f"{side}_leg", parent="hub", joint=fixed(f"{side}_weld", rotation=rot),
                      mass=p.leg_mass, com=(0, 0, -p.leg_com), inertia=inertia,
                      shapes=(("segment", (0, 0, 0), (0, 0, -p.leg_length)),))
        contacts.append(PointContact(f"{side}_foot", f"{side}_leg", (0, 0, -p.leg_length),
                                     mu=p.mu, terrain=FlatTerrain()))
    tree.add_body("torso", parent="hub", mass=p.torso_mass, com=(0, 0, p.torso_com),
                  inertia=p.torso_inertia,
                  joint=revolute("torso", "y", gear=1.0, effort=p.effort),
                  shapes=(("segment", (0, 0, 0), (0, 0, 2 * p.torso_com)),))
    q0 = np.array([0.0, p.leg_length * np.cos(p.leg_angle), 0.0, 0.0])
    return ContactSystem(tree, contacts, nominal_q=q0, name="balancing-robot",
                         parameters=p, **options)


__all__ = ["BalancingRobotParams", "RimlessWheelParams", "balancing_robot", "rimless_wheel",
           "spoke_tip"]
