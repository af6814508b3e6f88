"""Closed chains: the pendulum in maximal coordinates and the four-bar linkage (5.1)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ContactSystem, KinematicTree, LoopClosure, revolute
from ._common import rod_inertia


@dataclass(frozen=True)
class PendulumParams:
    """A planar rod pendulum in maximal coordinates (x, z, θ) pinned at the origin.

    m = 1, l = 1, g = 9.81 as in the dircon-accuracy study. The body is a thin uniform rod
    (I = m l²/12 about its centre, chosen here: a point bob would make the maximal-coordinate
    mass matrix singular). The body frame sits at the rod's centre; the pinned end is at
    (0, 0, +l/2) in the body frame, so θ is the angle from the downward vertical.
    """

    mass: float = 1.0
    length: float = 1.0
    gravity: float = 9.81
    initial_angle: float = np.pi / 3


def pendulum_state(p: PendulumParams, theta: float) -> np.ndarray:
    """Maximal coordinates of the pendulum at angle θ from the downward vertical."""
    half = p.length / 2
    # R_y(θ) (0, 0, half) = (half sin θ, 0, half cos θ): the pinned end, at the origin
    return np.array([-half * np.sin(theta), -half * np.cos(theta), theta])


def pendulum_maximal(p: PendulumParams = PendulumParams(), **options) -> ContactSystem:
    """A rod pendulum in maximal coordinates (planar floating base pinned by a loop closure).
    A rod pendulum in maximal coordinates (planar floating base pinned by a loop closure)."""
    tree = KinematicTree("planar", gravity=p.gravity, name="pendulum-maximal")
    half = p.length / 2
    tree.add_floating_base("rod", mass=p.mass, inertia=rod_inertia(p.mass, p.length),
                           shapes=(("segment", (0, 0, -half), (0, 0, half)),))
    pin = LoopClosure("pivot", "rod", (0, 0, half), axes=("x", "z"))
    return ContactSystem(tree, bilateral=[pin], nominal_q=pendulum_state(p, p.initial_angle),
                         name="pendulum-maximal", parameters=p, **options)


@dataclass(frozen=True)
class FourBarParams:
    """A crank–rocker four-bar: ground pivots at (0, 0) and (ground, 0). Chosen here
    (Grashof: crank + coupler ≤ ground + rocker). Uniform rods of 1 kg per metre."""

    ground: float = 1.0
    crank: float = 0.4
    coupler: float = 1.0
    rocker: float = 0.7
    density: float = 1.0
    gravity: float = 9.81
    crank_angle: float = 1.0  # nominal crank angle above +x (rad)


def _link_angle(dx: float, dz: float) -> float:
    """Joint angle (about +y) that turns the local +x axis toward (dx, dz)."""
    return float(np.arctan2(-dz, dx))


def four_bar_configuration(p: FourBarParams, crank_angle: float) -> np.ndarray:
    """(crank, coupler relative, rocker) joint angles closing the loop, elbow up."""
    A, D = np.zeros(2), np.array([p.ground, 0.0])
    B = A + p.crank * np.array([np.cos(crank_angle), np.sin(crank_angle)])
    BD = D - B
    dist = np.linalg.norm(BD)
    # C lies at coupler from B and rocker from D
    a = (p.coupler ** 2 - p.rocker ** 2 + dist ** 2) / (2 * dist)
    h = np.sqrt(max(p.coupler ** 2 - a ** 2, 0.0))
    mid = B + a * BD / dist
    C = mid + h * np.array([-BD[1], BD[0]]) / dist
    q_crank = _link_angle(*(B - A))
    q_coupler = _link_angle(*(C - B)) - q_crank
    q_rocker = _link_angle(*(C - D))
    return np.array([q_crank, q_coupler, q_rocker])


def four_bar(p: FourBarParams = FourBarParams(), **options) -> ContactSystem:
    """A crank-rocker four-bar linkage: an open chain closed by one loop-closure constraint."""
    tree = KinematicTree("fixed", gravity=p.gravity, name="four-bar")

    def rod(length):
        m = p.density * length
        return dict(mass=m, com=(length / 2, 0, 0), inertia=rod_inertia(m, length),
                    shapes=(("segment", (0, 0, 0), (length, 0, 0)),))

    tree.add_body("crank", parent="world", joint=revolute("crank", "y", gear=1.0),
                  **rod(p.crank))
    tree.add_body("coupler", parent="crank",
                  joint=revolute("coupler", "y", xyz=(p.crank, 0, 0)), **rod(p.coupler))
    tree.add_body("rocker", parent="world",
                  joint=revolute("rocker", "y", xyz=(p.ground, 0, 0)), **rod(p.rocker))
    closure = LoopClosure("coupler_rocker", "coupler", (p.coupler, 0, 0), other="rocker",
                          other_point=(p.rocker, 0, 0), axes=("x", "z"))
    return ContactSystem(tree, bilateral=[closure], planar=True,
                         nominal_q=four_bar_configuration(p, p.crank_angle),
                         name="four-bar", parameters=p, **options)


__all__ = ["FourBarParams", "PendulumParams", "four_bar", "four_bar_configuration",
           "pendulum_maximal", "pendulum_state"]
