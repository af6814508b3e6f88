"""Planar humanoid with an arm, for climbing a step with a hand contact (thesis 5.4.2).

The walker of 5.4.1 without its back joint, with actuated ankles and a two-degree-of-freedom
arm (shoulder, elbow) ending in a hand contact: a planar floating base (x, z, pitch) and
8 joints, 22 states; 5 point contacts (toe and heel of each foot, the hand) against a
terrain with a 0.3 m step at x = 0.35 m (MODELS.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..model import ContactSystem, KinematicTree, PointContact, fixed, revolute, step_terrain
from ..model.terrain import _tangents
from ._common import segment

SIDES = ("left", "right")
FOOT_CONTACTS = ("left_toe", "left_heel", "right_toe", "right_heel")


@dataclass(frozen=True)
class HumanoidParams:
    """Masses from MODELS.md (Atlas-like): pelvis 17.882 kg, upper torso 52 kg, upper leg
    9.209 kg, lower leg 5.479 kg, foot 2.05 kg; the step (0.3 m high, edge at x = 0.35 m).

    Chosen here (no public values): every length and inertia, the arm's masses (one planar
    arm, upper arm 4 kg and forearm with hand 5 kg), contact positions (toe 0.17 m ahead of
    the ankle, heel 0.08 m behind, both on the sole 0.08 m below it), μ = 1 for every
    contact, a uniform effort limit of 300 N·m, and as the only joint limits the knees in
    [0, 2.6] rad (5.4.2 relaxes Atlas's joint limits; the knee limit keeps the legs from
    bending the wrong way). The pelvis and the upper torso are one rigid body (no back
    joint): the torso is attached to the pelvis by a fixed joint. Positive angles rotate
    about +y: a positive pitch leans the torso forward, a positive hip swings the leg back,
    a positive knee flexes it.

    ``step_smoothing`` > 0 replaces the sharp step by :class:`SmoothStep` (for planning:
    an optimizer sees no jump of φ at the edge); the default is the sharp step of
    :func:`~contactopt.model.step_terrain`."""

    pelvis_mass: float = 17.882
    pelvis_inertia: float = 0.20
    torso_mass: float = 52.0
    torso_com: float = 0.25          # above the hip joints
    torso_inertia: float = 1.5
    shoulder_height: float = 0.50    # above the hip joints
    thigh_mass: float = 9.209
    thigh_length: float = 0.42
    thigh_inertia: float = 0.13
    shin_mass: float = 5.479
    shin_length: float = 0.42
    shin_inertia: float = 0.08
    foot_mass: float = 2.05
    foot_inertia: float = 0.01
    ankle_height: float = 0.08
    toe: float = 0.17
    heel: float = 0.08
    upper_arm_mass: float = 4.0
    upper_arm_length: float = 0.40
    upper_arm_inertia: float = 0.055
    forearm_mass: float = 5.0
    forearm_length: float = 0.45     # elbow to the hand contact
    forearm_inertia: float = 0.085
    knee_lower: float = 0.0
    knee_upper: float = 2.6
    effort: float = 300.0
    mu: float = 1.0
    step_x: float = 0.35
    step_height: float = 0.30
    step_smoothing: float = 0.0      # 0: the sharp step; > 0: a tanh ramp this wide (m)
    gravity: float = 9.81

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot (kg)."""
        return (self.pelvis_mass + self.torso_mass + self.upper_arm_mass + self.forearm_mass
                + 2 * (self.thigh_mass + self.shin_mass + self.foot_mass))


@dataclass(frozen=True)
class SmoothStep:
    """Ground at 0 rising to ``height`` around ``x_step`` as h(x) = height (1 + tanh((x −
    x_step)/width))/2; φ = z − h(x) with a vertical normal, like the sharp step's. Within
    10 widths of the edge h differs from the sharp step's by less than height · 2e-9."""

    x_step: float
    height: float
    width: float

    def __post_init__(self):
        if not self.width > 0:
            raise ModelError(f"smooth step: width must be positive, got {self.width}")

    def distance(self, p, planar: bool):
        """Height of p above a tanh-smoothed step (for planning), the normal and tangents."""
        h = 0.5 * self.height * (1 + ca.tanh((p[0] - self.x_step) / self.width))
        n = np.array([0.0, 0.0, 1.0])
        return p[2] - h, n, _tangents(n, planar)

    def height_at(self, x: np.ndarray) -> np.ndarray:
        """Smoothed step height under each x."""
        x = np.asarray(x, float)
        return 0.5 * self.height * (1 + np.tanh((x - self.x_step) / self.width))


def planar_humanoid(p: HumanoidParams = HumanoidParams(), **options) -> ContactSystem:
    """The 5.4.2 climber; its nominal pose crouches on the ground before the step with both
    feet flat and the hand on the step's top (see :func:`crouch_pose`)."""
    if not (p.step_height > 0 and np.isfinite(p.step_x)):
        raise ModelError(f"planar humanoid: the step needs a positive height, got "
                         f"{p.step_height}")
    terrain = (SmoothStep(p.step_x, p.step_height, p.step_smoothing) if p.step_smoothing > 0
               else step_terrain(p.step_x, p.step_height))
    tree = KinematicTree("planar", gravity=p.gravity, name="planar-humanoid")
    tree.add_floating_base("pelvis", mass=p.pelvis_mass, com=(0, 0, 0.05),
                           inertia=p.pelvis_inertia, shapes=(segment(0.1, "z"),))
    tree.add_body("torso", parent="pelvis", joint=fixed("back", xyz=(0, 0, 0.1)),
                  mass=p.torso_mass, com=(0, 0, p.torso_com - 0.1), inertia=p.torso_inertia,
                  shapes=(segment(p.shoulder_height - 0.1, "z"),))
    tree.add_body("upper_arm", parent="torso", mass=p.upper_arm_mass,
                  com=(0, 0, -p.upper_arm_length / 2), inertia=p.upper_arm_inertia,
                  joint=revolute("shoulder", "y", xyz=(0, 0, p.shoulder_height - 0.1),
                                 gear=1.0, effort=p.effort),
                  shapes=(segment(p.upper_arm_length),))
    tree.add_body("forearm", parent="upper_arm", mass=p.forearm_mass,
                  com=(0, 0, -0.55 * p.forearm_length), inertia=p.forearm_inertia,
                  joint=revolute("elbow", "y", xyz=(0, 0, -p.upper_arm_length), gear=1.0,
                                 effort=p.effort),
                  shapes=(segment(p.forearm_length),))
    contacts = []
    for side in SIDES:
        tree.add_body(f"{side}_thigh", parent="pelvis", mass=p.thigh_mass,
                      com=(0, 0, -p.thigh_length / 2), inertia=p.thigh_inertia,
                      joint=revolute(f"{side}_hip", "y", gear=1.0, effort=p.effort),
                      shapes=(segment(p.thigh_length),))
        tree.add_body(f"{side}_shin", parent=f"{side}_thigh", mass=p.shin_mass,
                      com=(0, 0, -p.shin_length / 2), inertia=p.shin_inertia,
                      joint=revolute(f"{side}_knee", "y", xyz=(0, 0, -p.thigh_length),
                                     gear=1.0, effort=p.effort, lower=p.knee_lower,
                                     upper=p.knee_upper),
                      shapes=(segment(p.shin_length),))
        sole = -p.ankle_height
        tree.add_body(f"{side}_foot", parent=f"{side}_shin", mass=p.foot_mass,
                      com=((p.toe - p.heel) / 2, 0, sole / 2), inertia=p.foot_inertia,
                      joint=revolute(f"{side}_ankle", "y", xyz=(0, 0, -p.shin_length),
                                     gear=1.0, effort=p.effort),
                      shapes=(("segment", (-p.heel, 0, sole), (p.toe, 0, sole)),
                              ("segment", (0, 0, 0), (0, 0, sole))))
        for label, x in (("toe", p.toe), ("heel", -p.heel)):
            contacts.append(PointContact(f"{side}_{label}", f"{side}_foot", (x, 0, sole),
                                         mu=p.mu, terrain=terrain))
    contacts.append(PointContact("hand", "forearm", (0, 0, -p.forearm_length), mu=p.mu,
                                 terrain=terrain))
    system = ContactSystem(tree, contacts, name="planar-humanoid", parameters=p)
    return system.with_options(nominal_q=crouch_pose(system), **options)


def crouch_pose(system, *, x_feet: float = -0.15, hand_x: float = 0.50, pitch: float = 1.0,
                knee: float = 1.3) -> np.ndarray:
    """A crouch on the ground before the step: both feet flat at ankle x ``x_feet``, the
    legs folded by ``knee``, the body leaning by ``pitch`` and the hand on the step's top
    at ``hand_x`` (:func:`stance_pose`)."""
    return stance_pose(system, x_feet=x_feet, knee=knee, pitch=pitch, hand_x=hand_x)


def stance_pose(system, *, x_feet: float, knee: float, pitch: float,
                hand_x: float | None = None, arm=(-1.2, 0.6)) -> np.ndarray:
    """Both feet flat on the terrain under ankle x ``x_feet`` (the ground or the step's
    top), knees at ``knee``, the thighs leaning forward by knee/2, the body pitched by
    ``pitch``; the hand on the terrain at ``hand_x`` (arm solved) or the arm at ``arm``
    (shoulder, elbow). Newton steps on (pelvis x, pelvis z, ankles[, shoulder, elbow]),
    exact to 1e-12."""
    n = list(system.q_names)
    q = np.zeros(system.nq)
    q[n.index("pelvis_pitch")] = pitch
    for side in SIDES:
        q[n.index(f"{side}_hip")] = -0.5 * knee - pitch
        q[n.index(f"{side}_knee")] = knee
        q[n.index(f"{side}_ankle")] = -0.5 * knee   # the foot's world pitch is zero
    q[n.index("shoulder")], q[n.index("elbow")] = arm
    index = {c.name: c.index for c in system.contacts}
    cols = [n.index(f) for f in ("pelvis_x", "pelvis_z", "left_ankle")]
    if hand_x is not None:
        cols += [n.index("shoulder"), n.index("elbow")]

    def residual(q):
        phi, pts = system.phi(q), contact_points(system, q)
        ankle_x = 0.5 * (pts["left_toe"][0] + pts["left_heel"][0]) - \
            0.5 * (system.parameters.toe - system.parameters.heel)
        r = [phi[index["left_toe"]], phi[index["left_heel"]], ankle_x - x_feet]
        if hand_x is not None:
            r += [pts["hand"][0] - hand_x, phi[index["hand"]]]
        return np.array(r)

    for _ in range(40):
        r = residual(q)
        if np.abs(r).max() < 1e-12:
            break
        Jr = np.empty((len(r), len(cols)))
        for i, c in enumerate(cols):
            dq = np.zeros(system.nq)
            dq[c] = 1e-7
            Jr[:, i] = (residual(q + dq) - residual(q - dq)) / 2e-7
        q[cols] -= np.linalg.lstsq(Jr, r, rcond=None)[0]
        q[n.index("right_ankle")] = q[n.index("left_ankle")]
    else:
        raise ModelError(f"stance_pose: no pose with the feet at x = {x_feet}"
                         + (f" and the hand at x = {hand_x}" if hand_x is not None else "")
                         + f" (residual {np.abs(residual(q)).max():.2e})")
    return q


def contact_points(system, q) -> dict[str, np.ndarray]:
    """World positions of the point contacts, from the body poses (for checks and plots)."""
    pos, R = system.body_poses(q)
    names = [b.name for b in system.tree.bodies]
    out = {}
    for c in system.contacts:
        con = c.constraint
        if isinstance(con, PointContact):
            b = names.index(con.body)
            out[c.name] = pos[b] + R[b] @ np.asarray(con.point, float)
    return out


__all__ = ["FOOT_CONTACTS", "HumanoidParams", "SmoothStep", "contact_points", "crouch_pose",
           "stance_pose",
           "planar_humanoid"]
