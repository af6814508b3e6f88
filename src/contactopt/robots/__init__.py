"""contactopt.robots: the model zoo. Each factory takes one frozen parameter dataclass
(values from MODELS.md where known, "chosen here" otherwise) and returns a ContactSystem.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .biped3d import Biped3DParams, biped3d
from .finger import FingerParams, finger_ellipse
from .glider import GliderParams, perching_glider
from .gripper import GripperParams, gripper_ball
from .humanoid import HumanoidParams, planar_humanoid
from .linkages import (FourBarParams, PendulumParams, four_bar, four_bar_configuration,
                       pendulum_maximal, pendulum_state)
from .simple import (AcrobotParams, BlockParams, CartPoleParams, PointMassParams, acrobot,
                     ball, bean_bag, block, cart_pole, point_mass)
from .runner import RunnerParams, runner
from .toe_heel_biped import ToeHeelBipedParams, toe_heel_biped
from .walkers import FiveLinkParams, FlamingoParams, five_link_biped, spring_flamingo
from .wheels import (BalancingRobotParams, RimlessWheelParams, balancing_robot,
                     rimless_wheel, spoke_tip)


@dataclass(frozen=True)
class ModelEntry:
    factory: Callable
    description: str


_MODELS = {
    "point-mass": ModelEntry(point_mass, "planar point mass on flat ground, pushed along x"),
    "ball": ModelEntry(ball, "ball of radius 5 cm released 1 m above the ground"),
    "bean-bag": ModelEntry(bean_bag, "planar point mass with friction (6.4.1)"),
    "block": ModelEntry(block, "planar box with four corner contacts"),
    "cart-pole": ModelEntry(cart_pole, "cart-pole, force on the cart"),
    "acrobot": ModelEntry(acrobot, "Spong's acrobot, elbow actuated"),
    "pendulum-maximal": ModelEntry(pendulum_maximal,
                                   "rod pendulum in maximal coordinates, pinned (loop closure)"),
    "four-bar": ModelEntry(four_bar, "crank-rocker four-bar linkage (loop closure)"),
    "five-link-biped": ModelEntry(five_link_biped, "RABBIT-like planar biped, point feet"),
    "spring-flamingo": ModelEntry(spring_flamingo, "Spring Flamingo, toe and heel contacts"),
    "toe-heel-biped": ModelEntry(toe_heel_biped, "5.4.1 walker: toe/heel feet, passive "
                                 "ankle springs, back joint (20 states)"),
    "rimless-wheel": ModelEntry(rimless_wheel, "8-spoke rimless wheel on a 0.08 rad slope"),
    "balancing-robot": ModelEntry(balancing_robot, "two fixed legs and an actuated torso"),
    "finger-ellipse": ModelEntry(finger_ellipse, "two-link finger and a free ellipse (4.2.1)"),
    "gripper-ball": ModelEntry(gripper_ball,
                               "planar gripper (5 joints, 3 fingertips) and a ball (4.2.2)"),
    "perching-glider": ModelEntry(perching_glider,
                                  "glider pinned to a wall by its foot after perching (6.4.3)"),
    "planar-humanoid": ModelEntry(planar_humanoid, "5.4.2 climber: planar humanoid with an "
                                  "arm, hand contact, 0.3 m step (22 states)"),
    "biped3d": ModelEntry(biped3d, "Atlas-like 3D biped, 12 leg joints, flat feet (5.4.3)"),
    "runner": ModelEntry(runner, "FastRunner-class planar runner: 13 DOF, 6 toe contacts, "
                         "16 joint limits, knee clutch, 2 hip motors (4.2.4)"),
}

# Chapter 7's centroidal walking models are polynomial capture models, not ContactSystems
_CAPTURE_MODELS = {
    "lipm": ("lipm_capture", "linear inverted pendulum with stepping (7.9)-(7.10)"),
    "variable-height": ("variable_height_capture", "LIPM with height variation (7.11)-(7.12)"),
    "impacts": ("impact_capture", "variable height with massless-leg impacts (7.13)-(7.14)"),
    "height-inertia": ("height_inertia_capture",
                       "variable height and rotational inertia (7.15)-(7.17)"),
}


def all_capture_models() -> dict[str, ModelEntry]:
    """The chapter-7 capture models (imported lazily: they build on contactopt.sos)."""
    from . import capture_models as cm

    return {name: ModelEntry(getattr(cm, factory), text)
            for name, (factory, text) in _CAPTURE_MODELS.items()}


def all_models() -> dict[str, ModelEntry]:
    """Every ContactSystem of the zoo by name, with a one-line description."""
    return dict(_MODELS)


def build_model(name: str, **options):
    """The named model with default parameters; options go to ContactSystem (e.g. jit)."""
    if name not in _MODELS:
        raise KeyError(f"unknown model {name!r}; known models: {', '.join(_MODELS)}")
    return _MODELS[name].factory(**options)


__all__ = ["AcrobotParams", "BalancingRobotParams", "GliderParams", "all_capture_models",
           "GripperParams", "gripper_ball",
           "Biped3DParams", "biped3d", "perching_glider", "BlockParams", "CartPoleParams",
           "FingerParams", "FiveLinkParams", "FlamingoParams", "FourBarParams", "ModelEntry",
           "PendulumParams", "PointMassParams", "RimlessWheelParams", "acrobot", "all_models",
           "balancing_robot", "ball", "bean_bag", "block", "build_model", "cart_pole",
           "finger_ellipse", "five_link_biped", "four_bar", "four_bar_configuration",
           "pendulum_maximal", "pendulum_state", "point_mass", "rimless_wheel", "spoke_tip",
           "spring_flamingo", "ToeHeelBipedParams", "toe_heel_biped",
           "HumanoidParams", "planar_humanoid", "RunnerParams", "runner"]
