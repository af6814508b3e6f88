"""The two-link finger spinning a free ellipse (thesis 4.2.1). Values chosen here."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ContactSystem, Ellipse, KinematicTree, ShapeContact, revolute
from ._common import rod_inertia


@dataclass(frozen=True)
class FingerParams:
    """A fully actuated two-link finger (base at the origin, links along local +x) and an
    ellipse on a fixed, unactuated pivot. The fingertip is a capsule end of radius
    ``tip_radius``; one contact, distal link against the ellipse."""

    link1: float = 0.25
    link2: float = 0.25
    link_mass: float = 0.2
    ellipse_a: float = 0.12
    ellipse_b: float = 0.06
    ellipse_mass: float = 0.5
    pivot: tuple[float, float] = (0.25, 0.22)   # (x, z) of the ellipse's centre
    tip_radius: float = 0.01
    mu: float = 1.0
    effort: float = 10.0
    gravity: float = 9.81


def finger_ellipse(p: FingerParams = FingerParams(), **options) -> ContactSystem:
    """The two-link finger and free ellipse of 4.2.1 (one tip-to-ellipse contact)."""
    tree = KinematicTree("fixed", gravity=p.gravity, name="finger-ellipse")
    for name, parent, xyz, length in (("proximal", "world", (0, 0, 0), p.link1),
                                      ("distal", "proximal", (p.link1, 0, 0), p.link2)):
        tree.add_body(name, parent=parent, mass=p.link_mass, com=(length / 2, 0, 0),
                      inertia=rod_inertia(p.link_mass, length),
                      joint=revolute(f"{name}_joint", "y", xyz=xyz, gear=1.0,
                                     effort=p.effort),
                      shapes=(("segment", (0, 0, 0), (length, 0, 0)),))
    a, b = p.ellipse_a, p.ellipse_b
    tree.add_body("ellipse", parent="world", mass=p.ellipse_mass,
                  inertia=p.ellipse_mass * (a * a + b * b) / 4,
                  joint=revolute("ellipse_joint", "y", xyz=(p.pivot[0], 0, p.pivot[1])),
                  shapes=(("ellipse", (0, 0, 0), a, b),))
    contact = ShapeContact("tip_ellipse", "distal", (p.link2, 0, 0), "ellipse",
                           Ellipse(a, b), mu=p.mu, radius=p.tip_radius)
    q0 = np.array([-0.6, 1.2, 0.0])  # finger bent below the ellipse, not touching
    return ContactSystem(tree, [contact], planar=True, nominal_q=q0, name="finger-ellipse",
                         parameters=p, **options)


__all__ = ["FingerParams", "finger_ellipse"]
