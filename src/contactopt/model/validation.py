"""Independent checks of a ContactSystem: mass-matrix definiteness and energy conservation.

``passive_energy_drift`` integrates the contact-free, unactuated dynamics with classical
RK4 (loop closures held by the index-1 constrained dynamics of ``forward_dynamics``) and
reports the relative drift ``max |E(t) − E(0)| / max T(t)``: energy change measured
against the kinetic energy the motion reaches (the total energy has an arbitrary zero).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .system import ContactSystem


@dataclass(frozen=True)
class EnergyDrift:
    relative_drift: float
    max_kinetic_energy: float
    steps: int
    final_constraint_violation: float
    t: np.ndarray      # recorded sample times (every ``record_every`` steps)
    q: np.ndarray      # recorded configurations


def mass_matrix_symmetric_pd(system: ContactSystem, q) -> bool:
    """True when H(q) is symmetric and positive definite."""
    H = system.mass_matrix(q)
    symmetric = np.allclose(H, H.T, atol=1e-12 * max(1.0, np.abs(H).max()))
    return bool(symmetric and np.linalg.eigvalsh(0.5 * (H + H.T)).min() > 0)


def consistent_velocity(system: ContactSystem, q, v) -> np.ndarray:
    """v projected onto the null space of the loop-closure Jacobian (J v = 0)."""
    if not system.n_bilateral:
        return np.asarray(v, float)
    J = system.bilateral_J(q)
    return v - np.linalg.pinv(J) @ (J @ v)


def passive_energy_drift(system: ContactSystem, q0, v0, *, duration: float = 2.0,
                         h: float = 1e-3, record_every: int = 20) -> EnergyDrift:
    """RK4 of the passive dynamics (u = 0; dampers as the system has them)."""
    def f(q, v):
        return system.qdot(q, v), system.forward_dynamics(q, v)

    q, v = np.array(q0, float), consistent_velocity(system, q0, v0)
    E0 = system.energy(q, v)
    steps = int(round(duration / h))
    worst, T_max = 0.0, system.kinetic_energy(q, v)
    times, path = [0.0], [q.copy()]
    for k in range(steps):
        k1q, k1v = f(q, v)
        k2q, k2v = f(q + 0.5 * h * k1q, v + 0.5 * h * k1v)
        k3q, k3v = f(q + 0.5 * h * k2q, v + 0.5 * h * k2v)
        k4q, k4v = f(q + h * k3q, v + h * k3v)
        q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        worst = max(worst, abs(system.energy(q, v) - E0))
        T_max = max(T_max, system.kinetic_energy(q, v))
        if (k + 1) % record_every == 0:
            times.append((k + 1) * h)
            path.append(q.copy())
    violation = float(np.abs(system.bilateral_phi(q)).max()) if system.n_bilateral else 0.0
    return EnergyDrift(worst / max(T_max, 1e-12), T_max, steps, violation, np.array(times),
                       np.array(path))


def without_dampers(system: ContactSystem) -> ContactSystem:
    """The same system with every joint damper removed (springs kept)."""
    import copy
    from dataclasses import replace

    tree = copy.copy(system.tree)
    tree.bodies = [replace(b, joint=replace(b.joint, damping=0.0)) for b in system.tree.bodies]
    return ContactSystem(tree, **system._options)
