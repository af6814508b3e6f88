"""The integration-error audit of contact-implicit gaits (flamingo-walk, runner):
``discretization_energy`` and ``vertical_impulse_ratio`` against closed forms."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.model import ContactSystem, KinematicTree, revolute
from contactopt.studies.flamingo_walk import discretization_energy, vertical_impulse_ratio

from .trajopt_systems import point_mass


def _trajectory(q, v, lambda_n, h, nu=0, n_directions=0):
    N = len(h)
    return SimpleNamespace(q=np.asarray(q, float).reshape(N + 1, -1),
                           v=np.asarray(v, float).reshape(N + 1, -1),
                           u=np.zeros((N, nu)), lambda_n=np.asarray(lambda_n, float).reshape(N, -1),
                           lambda_d=np.zeros((N, n_directions)), h=np.asarray(h, float), N=N)


def test_damper_losses_are_not_counted_as_the_steps_own():
    """A free damped hinge (no gravity): backward Euler v_k = v_k−1 / (1 + h b / I). The
    damper takes h b v_k² per step; what is left, ΔE + h b v_k², is the scheme's own loss,
    −½ I (v_k − v_k−1)² per step in closed form."""
    inertia, b = 0.3, 0.7
    tree = KinematicTree("fixed", gravity=0.0, name="damped-hinge")
    tree.add_body("link", parent="world", mass=1.0, inertia=inertia,
                  joint=revolute("hinge", "y", damping=b))
    system = ContactSystem(tree, planar=True, name="damped-hinge")
    h = np.array([0.05, 0.1, 0.02, 0.08])
    v = [2.0]
    for hk in h:
        v.append(v[-1] / (1 + hk * b / inertia))
    q = np.r_[0.0, np.cumsum(h * np.array(v[1:]))]
    traj = _trajectory(q, v, np.zeros((len(h), 0)), h)
    closed_form = -0.5 * inertia * np.sum(np.diff(v) ** 2)
    assert discretization_energy(system, traj) == pytest.approx(closed_form, rel=1e-12)
    damper = np.sum(h * b * np.array(v[1:]) ** 2)
    assert 0.5 * inertia * (v[-1] ** 2 - v[0] ** 2) == pytest.approx(closed_form - damper)
    assert damper > 5 * abs(closed_form)      # the damper's share, far larger, is left out


def test_vertical_impulse_ratio_is_one_when_the_ground_carries_the_weight():
    """A point mass resting on the ground (λ_N = m g every step) gives 1; half the force,
    0.5; a coordinate the model lacks is refused by name."""
    system = point_mass(mass=2.0)
    N, g = 5, system.tree.gravity
    h = np.full(N, 0.1)
    n_dir = 2                              # planar friction: ± along the tangent
    rest = _trajectory(np.zeros((N + 1, 2)), np.zeros((N + 1, 2)), np.full((N, 1), 2.0 * g),
                       h, nu=1, n_directions=n_dir)
    assert vertical_impulse_ratio(system, rest, "z") == pytest.approx(1.0, abs=1e-14)
    rest.lambda_n = rest.lambda_n / 2
    assert vertical_impulse_ratio(system, rest, "z") == pytest.approx(0.5, abs=1e-14)
    with pytest.raises(ModelError, match="torso_z"):
        vertical_impulse_ratio(system, rest)
