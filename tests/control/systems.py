"""Small systems and nominals for the control tests (built here, not in the zoo)."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from contactopt.model import ContactSystem, KinematicTree, LoopClosure, prismatic, revolute

MASS, LENGTH, G = 1.0, 1.0, 9.81
I_CENTRE = MASS * LENGTH ** 2 / 12


def pendulum_minimal() -> ContactSystem:
    """A rod pinned at its end, torque-actuated: the minimal 1-DOF pendulum."""
    tree = KinematicTree("fixed", gravity=G, name="pendulum-minimal")
    tree.add_body("rod", parent="world", joint=revolute("theta", "y", gear=1.0),
                  mass=MASS, com=(0, 0, -LENGTH / 2), inertia=I_CENTRE)
    return ContactSystem(tree, name="pendulum-minimal")


def pendulum_maximal_actuated() -> ContactSystem:
    """The same rod in maximal coordinates (x, z, θ) with a pin (loop closure), like the
    zoo's pendulum-maximal but with a torque on θ (the zoo's has no actuator)."""
    tree = KinematicTree("fixed", gravity=G, name="pendulum-maximal-actuated")
    tree.add_body("cx", parent="world", joint=prismatic("x", "x"), mass=0.0)
    tree.add_body("cz", parent="cx", joint=prismatic("z", "z"), mass=0.0)
    tree.add_body("rod", parent="cz", joint=revolute("theta", "y", gear=1.0), mass=MASS,
                  inertia=I_CENTRE)
    pin = LoopClosure("pivot", "rod", (0, 0, LENGTH / 2), axes=("x", "z"))
    return ContactSystem(tree, bilateral=[pin], name="pendulum-maximal-actuated")


def maximal_of(theta, theta_dot):
    """Maximal coordinates and velocities of the rod at angle θ, rate θ̇."""
    h = LENGTH / 2
    q = np.array([-h * np.sin(theta), -h * np.cos(theta), theta])
    c = np.array([-h * np.cos(theta), h * np.sin(theta), 1.0])
    return q, c * theta_dot


def tangent_map(theta, theta_dot) -> np.ndarray:
    """T with δx_maximal = T δ(θ, θ̇) on the constraint manifold."""
    h = LENGTH / 2
    c = np.array([-h * np.cos(theta), h * np.sin(theta), 1.0])
    dc = np.array([h * np.sin(theta), h * np.cos(theta), 0.0])
    T = np.zeros((6, 2))
    T[:3, 0] = c
    T[3:, 0] = dc * theta_dot
    T[3:, 1] = c
    return T


def pendulum_swing(t, theta0=1.0, torque=lambda t: 0.5 * np.sin(3 * t)):
    """An open-loop swing of the minimal pendulum (a dynamically consistent nominal)."""
    I_pivot = I_CENTRE + MASS * (LENGTH / 2) ** 2

    def f(time, x):
        return [x[1], (-MASS * G * LENGTH / 2 * np.sin(x[0]) + torque(time)) / I_pivot]

    sol = solve_ivp(f, (t[0], t[-1]), [theta0, 0.0], t_eval=t, rtol=1e-11, atol=1e-12)
    return sol.y[0], sol.y[1], np.array([torque(x) for x in t])


def biped_double_support(system, hip=0.25, knee=0.3):
    """The five-link biped standing on both feet: hips ±hip, knees bent, torso upright."""
    from contactopt.control import touch_down
    n = system.q_names
    q = system.nominal_q.copy()
    q[n.index("torso_pitch")] = 0.0
    q[n.index("left_hip")], q[n.index("right_hip")] = -hip, hip
    q[n.index("left_knee")], q[n.index("right_knee")] = knee, knee
    return touch_down(system, q, ["left_foot", "right_foot"], ["torso_z", "right_hip"])
