"""Test trees: 3D floating and fixed-base branched models with rotated joint frames."""
import numpy as np

from contactopt.model import KinematicTree, PointContact, fixed, prismatic, revolute
from contactopt.model.spatial import rpy_matrix


def _inertia(rng, scale=0.1):
    A = rng.normal(size=(3, 3))
    return scale * (A @ A.T + 0.5 * np.eye(3))


def quadruped_tree(rng) -> tuple[KinematicTree, list]:
    """3D floating base with two branched 3-joint legs, skew axes and an offset fixed link."""
    tree = KinematicTree("3d", name="quadruped")
    tree.add_floating_base("trunk", mass=8.0, com=(0.02, -0.01, 0.03), inertia=_inertia(rng))
    contacts = []
    for k, (side, y) in enumerate((("a", 0.15), ("b", -0.15))):
        R = rpy_matrix(rng.uniform(-0.5, 0.5, 3))
        tree.add_body(f"{side}_hip", parent="trunk", mass=1.0, com=(0, 0.02, -0.05),
                      inertia=_inertia(rng, 0.01),
                      joint=revolute(f"{side}_haa", "x", xyz=(0.2, y, 0), rotation=R, gear=1))
        tree.add_body(f"{side}_thigh", parent=f"{side}_hip", mass=0.8, com=(0, 0, -0.1),
                      inertia=_inertia(rng, 0.01),
                      joint=revolute(f"{side}_hfe", rng.normal(size=3), xyz=(0, 0.05, -0.05),
                                     gear=1))
        tree.add_body(f"{side}_shank", parent=f"{side}_thigh", mass=0.4, com=(0, 0, -0.1),
                      inertia=_inertia(rng, 0.005),
                      joint=prismatic(f"{side}_kfe", "z", xyz=(0, 0, -0.2), gear=1))
        tree.add_body(f"{side}_foot", parent=f"{side}_shank", mass=0.1, com=(0.01, 0, 0),
                      inertia=_inertia(rng, 0.001),
                      joint=fixed(f"{side}_ankle", xyz=(0.03, 0.0, -0.2),
                                  rotation=rpy_matrix((0.1, 0.2, 0.3))))
        contacts.append(PointContact(f"{side}_toe", f"{side}_foot", (0.05, 0.01, -0.02),
                                     mu=0.8))
    return tree, contacts


def arm_tree(rng) -> tuple[KinematicTree, list]:
    """Fixed-base branched 3D arm: a trunk joint with two 2-joint branches."""
    tree = KinematicTree("fixed", name="arm")
    tree.add_body("base", parent="world", mass=2.0, com=(0, 0, 0.1), inertia=_inertia(rng),
                  joint=revolute("yaw", "z", gear=1))
    contacts = []
    for side in ("l", "r"):
        R = rpy_matrix(rng.uniform(-1, 1, 3))
        tree.add_body(f"{side}_upper", parent="base", mass=1.0, com=(0.1, 0, 0),
                      inertia=_inertia(rng, 0.02),
                      joint=revolute(f"{side}_shoulder", "y", xyz=(0, 0.1, 0.3), rotation=R,
                                     gear=1))
        tree.add_body(f"{side}_lower", parent=f"{side}_upper", mass=0.5, com=(0.1, 0, 0),
                      inertia=_inertia(rng, 0.01),
                      joint=revolute(f"{side}_elbow", rng.normal(size=3), xyz=(0.25, 0, 0),
                                     gear=1))
        contacts.append(PointContact(f"{side}_tip", f"{side}_lower", (0.2, 0, 0.01)))
    return tree, contacts


def random_quaternion(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_state(system, rng):
    q = rng.uniform(-1, 1, system.nq)
    if system.has_quaternion:
        q[3:7] = random_quaternion(rng)
    v = rng.uniform(-2, 2, system.nv)
    return q, v
