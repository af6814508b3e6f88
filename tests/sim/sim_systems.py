"""Small systems for the simulator's tests, built with the model builder directly."""
import numpy as np

from contactopt.model import ContactSystem, KinematicTree, PointContact, prismatic, revolute


def planar_block(mu=0.5, half=0.1, mass=1.0):
    tree = KinematicTree("planar", name="test-block")
    tree.add_floating_base("box", mass=mass, inertia=mass * (2 * half) ** 2 / 6)
    corners = [(-half, 0, -half), (half, 0, -half), (half, 0, half), (-half, 0, half)]
    return ContactSystem(tree, [PointContact(f"c{i}", "box", c, mu=mu)
                                for i, c in enumerate(corners)], name="test-block")


def ball_3d(radius=0.05, mu=0.5):
    """A 3D floating ball (quaternion base) of radius 0.05 m."""
    tree = KinematicTree("3d", name="test-ball")
    tree.add_floating_base("ball", mass=1.0, inertia=0.4 * radius ** 2)
    return ContactSystem(tree, [PointContact("ground", "ball", (0, 0, 0), mu=mu,
                                             radius=radius)], name="test-ball")


def cube_3d(mu=0.5, half=0.1):
    tree = KinematicTree("3d", name="test-cube")
    tree.add_floating_base("cube", mass=1.0, inertia=(2 * half) ** 2 / 6)
    corners = [(sx * half, sy * half, -half) for sx in (-1, 1) for sy in (-1, 1)]
    return ContactSystem(tree, [PointContact(f"c{i}", "cube", c, mu=mu)
                                for i, c in enumerate(corners)], name="test-cube")


def limited_pendulum(lower=-0.5, upper=0.5, stiffness=0.0, damping=0.0, gear=0.0):
    tree = KinematicTree("fixed", name="test-pendulum")
    tree.add_body("rod", parent="world", mass=1.0, com=(0, 0, -0.5), inertia=1 / 12,
                  joint=revolute("pivot", "y", lower=lower, upper=upper,
                                 stiffness=stiffness, damping=damping, gear=gear,
                                 effort=100.0))
    return ContactSystem(tree, name="test-pendulum")


def slider(stiffness=100.0, damping=2.0, effort=np.inf):
    """A 1 kg mass on a horizontal spring-damper (no gravity along x), force-actuated."""
    tree = KinematicTree("fixed", name="test-slider")
    tree.add_body("mass", parent="world", mass=1.0,
                  joint=prismatic("x", "x", stiffness=stiffness, damping=damping, gear=1.0,
                                  effort=effort))
    return ContactSystem(tree, name="test-slider")
