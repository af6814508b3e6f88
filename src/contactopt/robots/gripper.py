"""A planar gripper and a ball resting on the ground (thesis 4.2.2, Figure 4-3).

The thesis gives no parameters (MODELS.md): five actuated joints, three contact points on
the gripper, a ball initially on the ground, seven possible contacts. Chosen here:

- the gripper is a palm on an actuated x–z carriage (joints ``gripper_x``, ``gripper_z``)
  with three one-link fingers hinged to it (``left_hinge``, ``center_hinge``,
  ``right_hinge``): five actuated joints. The side fingers hang from the palm's ends and
  close inwards for positive angles (the left hinge turns about −y, the right about +y,
  so a grasp is mirror-symmetric with equal angles); the short centre finger presses on
  the top of the ball. Each fingertip is a capsule end of radius ``tip_radius``: the three
  black dots of Figure 4-3.
- the ball is a free disc of radius ``ball_radius`` (coordinates ``ball_x``, ``ball_z``,
  ``ball_pitch``; a planar floating base on massless slides), inertia of a solid sphere.
- the seven unilateral contacts, in this order: the three fingertip–ball contacts
  (a circle is an ellipse with equal axes, :class:`~contactopt.model.ShapeContact`), the
  ball on the ground, and the three fingertips on the ground (flat terrain, z = 0).
  No joint limits are modelled, so the seven contacts are all the unilateral rows.

Configurations: :func:`grasp_configuration` places the fingertips on the ball by hand
geometry (circle–circle intersection), the keyframe grasp of the study.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model import ContactSystem, Ellipse, KinematicTree, PointContact, ShapeContact, \
    prismatic, revolute
from ._common import rod_inertia

FINGERS = ("left", "center", "right")


@dataclass(frozen=True)
class GripperParams:
    """Sizes (m), masses (kg), friction and actuator limits of the gripper and ball.
    Values chosen here (the thesis gives none)."""

    palm_width: float = 0.14         # the side hinges sit at ±palm_width/2
    palm_mass: float = 0.3
    finger_length: float = 0.10      # side fingers, hinge to fingertip centre
    center_length: float = 0.03      # centre finger
    finger_mass: float = 0.03
    tip_radius: float = 0.005
    ball_radius: float = 0.05
    ball_mass: float = 0.1
    mu_finger: float = 0.8           # fingertip–ball
    mu_ground: float = 0.5           # ball–ground and fingertip–ground
    slide_effort: float = 10.0       # N, carriage slides
    hinge_effort: float = 1.0        # N·m, finger hinges
    gravity: float = 9.81

    def __post_init__(self):
        positive = ("palm_width", "palm_mass", "finger_length", "center_length",
                    "finger_mass", "ball_radius", "ball_mass")
        bad = [n for n in positive if not getattr(self, n) > 0]
        if bad or self.tip_radius < 0:
            raise ModelError(f"gripper parameters must be positive: {bad or ['tip_radius']}")


def _finger_geometry(p: GripperParams) -> dict:
    """(hinge x on the palm, length, joint axis) of each finger."""
    half = p.palm_width / 2
    return {"left": (-half, p.finger_length, "-y"), "center": (0.0, p.center_length, "y"),
            "right": (half, p.finger_length, "y")}


def gripper_ball(p: GripperParams = GripperParams(), **options) -> ContactSystem:
    """The gripper of Figure 4-3 and the ball: nq = 8 (5 actuated), 7 contacts."""
    tree = KinematicTree("fixed", gravity=p.gravity, name="gripper-ball")
    half = p.palm_width / 2
    tree.add_body("carriage", parent="world", mass=0.0,
                  joint=prismatic("gripper_x", "x", gear=1.0, effort=p.slide_effort))
    tree.add_body("palm", parent="carriage", mass=p.palm_mass,
                  inertia=rod_inertia(p.palm_mass, p.palm_width),
                  joint=prismatic("gripper_z", "z", gear=1.0, effort=p.slide_effort),
                  shapes=(("segment", (-half, 0, 0), (half, 0, 0)),))
    for name, (x, length, axis) in _finger_geometry(p).items():
        tree.add_body(f"{name}_finger", parent="palm", mass=p.finger_mass,
                      com=(0, 0, -length / 2), inertia=rod_inertia(p.finger_mass, length),
                      joint=revolute(f"{name}_hinge", axis, xyz=(x, 0, 0), gear=1.0,
                                     effort=p.hinge_effort),
                      shapes=(("segment", (0, 0, 0), (0, 0, -length)),
                              ("circle", (0, 0, -length), max(p.tip_radius, 1e-3))))
    R = p.ball_radius
    tree.add_body("ball_x", parent="world", mass=0.0, joint=prismatic("ball_x", "x"))
    tree.add_body("ball_z", parent="ball_x", mass=0.0, joint=prismatic("ball_z", "z"))
    tree.add_body("ball", parent="ball_z", mass=p.ball_mass,
                  inertia=0.4 * p.ball_mass * R * R, joint=revolute("ball_pitch", "y"),
                  shapes=(("circle", (0, 0, 0), R),))
    geometry = _finger_geometry(p)
    contacts = [ShapeContact(f"{f}_ball", f"{f}_finger", (0, 0, -geometry[f][1]), "ball",
                             Ellipse(R, R), mu=p.mu_finger, radius=p.tip_radius)
                for f in FINGERS]
    contacts.append(PointContact("ball_ground", "ball", (0, 0, 0), mu=p.mu_ground, radius=R))
    contacts += [PointContact(f"{f}_ground", f"{f}_finger", (0, 0, -geometry[f][1]),
                              mu=p.mu_ground, radius=p.tip_radius) for f in FINGERS]
    q0 = open_configuration(p)
    return ContactSystem(tree, contacts, joint_limits=False, planar=True, nominal_q=q0,
                         name="gripper-ball", parameters=p, **options)


def _q(gripper_x, gripper_z, left, center, right, ball_x, ball_z, ball_pitch=0.0):
    return np.array([gripper_x, gripper_z, left, center, right, ball_x, ball_z, ball_pitch],
                    dtype=float)


def open_configuration(p: GripperParams = GripperParams(), *, gripper_x: float = 0.0,
                       height: float = 0.1, opening: float = 0.4,
                       ball_x: float = 0.0) -> np.ndarray:
    """The gripper ``height`` above its grasp height, side fingers opened by ``opening``
    rad, the ball resting on the ground at ``ball_x``."""
    return _q(gripper_x, grasp_height(p) + height, -opening, 0.0, -opening, ball_x,
              p.ball_radius)


def grasp_height(p: GripperParams) -> float:
    """Palm height at which the straight centre finger's tip touches the top of a ball
    resting on the ground: 2R + r + l_c."""
    return 2 * p.ball_radius + p.tip_radius + p.center_length


def grasp_configuration(p: GripperParams = GripperParams(), *, ball_x: float = 0.0,
                        lift: float = 0.0) -> np.ndarray:
    """The symmetric three-finger grasp of a ball centred at (ball_x, R + lift).

    The palm is centred over the ball at :func:`grasp_height` (+ lift); each side
    fingertip centre lies on the circle of radius R + r about the ball's centre and on the
    circle of radius l about its hinge: of the two intersections, the lower one (the
    fingertip wraps below the hinge line). Every finger–ball gap is then zero.
    """
    R, r, L = p.ball_radius, p.tip_radius, p.finger_length
    half = p.palm_width / 2
    zp = grasp_height(p) + lift
    centre = np.array([ball_x, R + lift])
    hinge = np.array([ball_x + half, zp])           # the right finger; the left mirrors it
    d = hinge - centre
    D = float(np.hypot(*d))
    rho = R + r
    if not abs(L - rho) < D < L + rho:
        raise ModelError(f"grasp: a finger of length {L} cannot reach the ball (hinge "
                         f"{D:.3f} m from the ball's centre)")
    a = (D * D + rho * rho - L * L) / (2 * D)        # from the ball's centre along d
    k = np.sqrt(rho * rho - a * a)
    base = centre + a * d / D
    perp = np.array([-d[1], d[0]]) / D
    tip = min((base + k * perp, base - k * perp), key=lambda t: t[1])
    # right finger (axis +y): tip = hinge + L (−sin θ, −cos θ)
    rel = tip - hinge
    theta = float(np.arctan2(-rel[0], -rel[1]))
    return _q(ball_x, zp, theta, 0.0, theta, ball_x, R + lift)


__all__ = ["FINGERS", "GripperParams", "grasp_configuration", "grasp_height", "gripper_ball",
           "open_configuration"]
