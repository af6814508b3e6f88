"""Point masses, a block, cart-pole and acrobot."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import (ContactSystem, FlatTerrain, KinematicTree, PointContact, prismatic,
                     revolute)
from ._common import rod_inertia, segment


@dataclass(frozen=True)
class PointMassParams:
    """A planar point mass on flat ground (the bean bag of 6.4.1, the pushed block of 4.1).

    Coordinates (x, z); φ = z − radius. ``actuated`` selects which slides take a force.
    Values chosen here.
    """

    mass: float = 1.0
    mu: float = 0.5
    radius: float = 0.0
    gravity: float = 9.81
    actuated: tuple[str, ...] = ("x",)
    height: float = 0.0


def point_mass(p: PointMassParams = PointMassParams(), *, name: str = "point-mass",
               **options) -> ContactSystem:
    """A planar point mass on flat ground, actuated along the axes in ``p.actuated``."""
    tree = KinematicTree("fixed", gravity=p.gravity, name=name)
    tree.add_body("carrier_x", parent="world", mass=0.0,
                  joint=prismatic("x", "x", gear=1.0 if "x" in p.actuated else 0.0))
    tree.add_body("mass", parent="carrier_x", mass=p.mass, inertia=0.0,
                  joint=prismatic("z", "z", gear=1.0 if "z" in p.actuated else 0.0),
                  shapes=(("circle", (0.0, 0.0, 0.0), max(p.radius, 0.03)),))
    contact = PointContact("ground", "mass", (0, 0, 0), mu=p.mu, radius=p.radius)
    q0 = np.array([0.0, p.radius + p.height])
    return ContactSystem(tree, [contact], planar=True, nominal_q=q0, name=name,
                         parameters=p, **options)


def ball(p: PointMassParams = PointMassParams(radius=0.05, actuated=(), height=1.0),
         **options) -> ContactSystem:
    """A ball of radius 0.05 m released 1 m above flat ground (the sim-block study)."""
    return point_mass(p, name="ball", **options)


def bean_bag(p: PointMassParams = PointMassParams(actuated=(), mu=0.5), **options):
    """The bean bag of 6.4.1: a planar point mass, φ = z; its energy is a Lyapunov function."""
    return point_mass(p, name="bean-bag", **options)


@dataclass(frozen=True)
class BlockParams:
    """A planar rigid box with four corner contacts. Values chosen here."""

    width: float = 0.2
    height: float = 0.2
    mass: float = 1.0
    mu: float = 0.5
    gravity: float = 9.81


def block(p: BlockParams = BlockParams(), **options) -> ContactSystem:
    """A planar box with four corner contacts (sliding, tipping, resting tests)."""
    tree = KinematicTree("planar", gravity=p.gravity, name="block")
    w, h = p.width / 2, p.height / 2
    inertia = p.mass * (p.width ** 2 + p.height ** 2) / 12.0
    tree.add_floating_base("box", mass=p.mass, inertia=inertia,
                           shapes=(("box", (p.width, p.height)),))
    corners = {"bottom_left": (-w, 0, -h), "bottom_right": (w, 0, -h),
               "top_left": (-w, 0, h), "top_right": (w, 0, h)}
    contacts = [PointContact(n, "box", c, mu=p.mu, terrain=FlatTerrain()) for n, c in
                corners.items()]
    return ContactSystem(tree, contacts, nominal_q=np.array([0.0, h, 0.0]), name="block",
                         parameters=p, **options)


@dataclass(frozen=True)
class CartPoleParams:
    """Cart-pole (Underactuated Robotics' values): the pole hangs down at θ = 0."""

    cart_mass: float = 10.0
    pole_mass: float = 1.0
    pole_length: float = 0.5
    gravity: float = 9.81
    force_limit: float = np.inf


def cart_pole(p: CartPoleParams = CartPoleParams(), **options) -> ContactSystem:
    """Cart-pole with a force on the cart (the swing-up benchmark)."""
    tree = KinematicTree("fixed", gravity=p.gravity, name="cart-pole")
    tree.add_body("cart", parent="world", mass=p.cart_mass,
                  joint=prismatic("x", "x", gear=1.0, effort=p.force_limit),
                  shapes=(("box", (0.3, 0.15)),))
    tree.add_body("pole", parent="cart", mass=p.pole_mass, com=(0, 0, -p.pole_length),
                  inertia=0.0, joint=revolute("theta", "y"),
                  shapes=(segment(p.pole_length),))
    return ContactSystem(tree, planar=True, name="cart-pole", parameters=p, **options)


@dataclass(frozen=True)
class AcrobotParams:
    """Spong's acrobot with the values of Underactuated Robotics; elbow actuated."""

    l1: float = 1.0
    l2: float = 2.0
    m1: float = 1.0
    m2: float = 1.0
    lc1: float = 0.5
    lc2: float = 1.0
    I1: float = 0.083
    I2: float = 0.33
    damping: float = 0.1
    gravity: float = 9.81


def acrobot(p: AcrobotParams = AcrobotParams(), **options) -> ContactSystem:
    """Spong's acrobot: two links, passive shoulder, actuated elbow."""
    tree = KinematicTree("fixed", gravity=p.gravity, name="acrobot")
    tree.add_body("link1", parent="world", mass=p.m1, com=(0, 0, -p.lc1), inertia=p.I1,
                  joint=revolute("shoulder", "y", damping=p.damping),
                  shapes=(segment(p.l1),))
    tree.add_body("link2", parent="link1", mass=p.m2, com=(0, 0, -p.lc2), inertia=p.I2,
                  joint=revolute("elbow", "y", xyz=(0, 0, -p.l1), gear=1.0,
                                 damping=p.damping),
                  shapes=(segment(p.l2),))
    return ContactSystem(tree, planar=True, name="acrobot", parameters=p, **options)


__all__ = ["AcrobotParams", "BlockParams", "CartPoleParams", "PointMassParams", "acrobot",
           "ball", "bean_bag", "block", "cart_pole", "point_mass", "rod_inertia"]
