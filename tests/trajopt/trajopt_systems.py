"""Small test systems built with the model's builder API (no model zoo needed)."""
from __future__ import annotations

import numpy as np

from contactopt.model import (ContactSystem, FlatTerrain, KinematicTree, PointContact,
                              prismatic, revolute)


def point_mass(mu=0.5, mass=1.0, actuated=("x",), planar=True, name="point-mass"):
    """A point mass on flat ground: (x, z) planar, or (x, y, z) with a 3D contact."""
    tree = KinematicTree("fixed", name=name)
    axes = ("x", "z") if planar else ("x", "y", "z")
    parent = "world"
    for i, a in enumerate(axes):
        body = "mass" if i == len(axes) - 1 else f"carrier_{a}"
        tree.add_body(body, parent=parent, mass=mass if body == "mass" else 0.0,
                      inertia=0.0, joint=prismatic(a, a, gear=1.0 if a in actuated else 0.0))
        parent = body
    contact = PointContact("ground", "mass", (0, 0, 0), mu=mu, terrain=FlatTerrain())
    return ContactSystem(tree, [contact], planar=planar, name=name)


def rotor(upper=0.5, inertia=0.1):
    """One actuated hinge without gravity, with a hard stop at ``upper`` (4.7)."""
    tree = KinematicTree("fixed", gravity=0.0, name="rotor")
    tree.add_body("link", parent="world", mass=1.0, inertia=inertia,
                  joint=revolute("hinge", "y", gear=1.0, upper=upper))
    return ContactSystem(tree, planar=True, name="rotor")


def rotor_into_limit(tau, inertia, upper, h, N):
    """Constant torque into the stop, by cases (the backward-Euler LCP in one dimension)."""
    q, v, qs, lam = 0.0, 0.0, [0.0], []
    for _ in range(N):
        v_free = v + h * tau / inertia
        if q + h * v_free <= upper:
            v, ln = v_free, 0.0
        else:
            v = (upper - q) / h
            ln = inertia * (v_free - v) / h
        q += h * v
        qs.append(q), lam.append(ln)
    return np.array(qs), np.array(lam)
