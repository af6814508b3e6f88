"""Locomotion costs and constraints on a ContactImplicitProblem (thesis 4.2.3).

- :func:`add_cost_of_transport` — the mechanical cost of transport (4.22),
  ``Σ_k h_k Σ_i |u_k,i · (Bᵀ v_k)_i| / (m g d)`` with d the distance travelled, posed
  smoothly: nonnegative slacks ``s_k,i ≥ ±u_k,i (Bᵀ v_k)_i`` replace the absolute values
  (at an optimum each slack equals its |power|). The thesis writes (4.22) without h_k;
  here it is the work integral, so the number is the unitless cost of transport.
- :func:`cost_of_transport` — the same number evaluated on a trajectory (NumPy).
- :func:`symmetry_map` — the left/right swap S of the half-gait periodicity (4.23).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ModelError


def total_mass(system) -> float:
    """Sum of the bodies' masses (the m of the cost of transport (4.22))."""
    return float(sum(b.mass for b in system.tree.bodies))


def _coordinate(system, name: str) -> int:
    if name not in system.q_names:
        raise ModelError(f"model {system.name!r} has no coordinate {name!r}; its "
                         f"coordinates are {', '.join(system.q_names)}")
    return system.q_names.index(name)


def add_cost_of_transport(problem, coordinate: str, *, weight: float = 1.0,
                          name: str = "cost_of_transport",
                          contact_work: bool = False, actuators=None) -> None:
    """Add (4.22) with nonnegative power slacks; d is ``q_N[coordinate] − q_0[coordinate]``
    (keep it positive, e.g. with the minimum travel (4.24)). ``actuators`` (B column
    indices, default all) selects the motors whose work counts: a channel that carries a
    passive element, such as a clutched spring (:mod:`contactopt.trajopt.clutch`), is no
    motor and does no mechanical work of the robot's actuators.

    ``contact_work`` also charges the positive work of the normal forces,
    ``Σ h_k max(0, λ_N,k ∘ J_N(q_k) v_k)``, as the term ``<name>:contact_work``. A rigid
    contact does none, but backward Euler (4.2) lets a force on a point that moves along a
    curved path within a step do positive work (the chord of the step is not the arc):
    an optimizer of (4.22) alone can walk on that numerical energy.
    """
    s, p, N = problem.system, problem.program, problem.N
    i = _coordinate(s, coordinate)
    steps = range(1, N + 1)
    mg = total_mass(s) * s.tree.gravity
    distance = p.var("q", N)[i] - p.var("q", 0)[i]
    if contact_work and s.n_contacts:
        p.add_variables("contact_work_slack", s.n_contacts, steps, lower=0.0)
        p.add_constraint("contact_work_slack:positive", lambda view: view.contact_work_slack
                         - view.lambda_n * ca.mtimes(problem.terms(view.knot)[3], view.v),
                         lower=0.0, upper=np.inf, knots=steps)
        extra = ca.sum1(ca.vertcat(*[p.var("h", k) * ca.sum1(p.var("contact_work_slack", k))
                                     for k in steps]))
        p.add_cost(f"{name}:contact_work", weight * extra / (mg * distance), knots=0)
    cols = _actuator_columns(s, actuators)
    p.add_variables("power_slack", len(cols), steps, lower=0.0)
    Bt = ca.DM(s.B[:, cols].T)

    def power(view):
        return ca.vertcat(*[view.u[c] for c in cols]) * ca.mtimes(Bt, view.v)

    p.add_constraint("power_slack:positive", lambda view: view.power_slack - power(view),
                     lower=0.0, upper=np.inf, knots=steps)
    p.add_constraint("power_slack:negative", lambda view: view.power_slack + power(view),
                     lower=0.0, upper=np.inf, knots=steps)
    work = ca.sum1(ca.vertcat(*[p.var("h", k) * ca.sum1(p.var("power_slack", k))
                                for k in steps]))
    p.add_cost(name, weight * work / (mg * distance), knots=0)


def _actuator_columns(system, actuators) -> list[int]:
    cols = list(range(system.nu)) if actuators is None else [int(c) for c in actuators]
    bad = [c for c in cols if not 0 <= c < system.nu]
    if bad:
        raise ModelError(f"cost of transport: actuator columns {bad} are outside "
                         f"0…{system.nu - 1} of model {system.name!r}")
    return cols


def cost_of_transport(system, traj, coordinate: str, actuators=None) -> float:
    """(4.22) on a trajectory: Σ h_k Σ_i |u_k,i (Bᵀ v_k)_i| / (m g d) over the selected
    actuator columns (default all)."""
    i = _coordinate(system, coordinate)
    cols = _actuator_columns(system, actuators)
    B = system.B[:, cols]
    work = sum(traj.h[k - 1] * np.sum(np.abs(traj.u[k - 1, cols] * (B.T @ traj.v[k])))
               for k in range(1, traj.N + 1))
    d = traj.q[-1, i] - traj.q[0, i]
    return float(work / (total_mass(system) * system.tree.gravity * d))


def symmetry_map(system, pairs: dict[str, str]) -> np.ndarray:
    """Permutation S (nq × nq) swapping the named coordinates pairwise (left ↔ right)."""
    n = system.nq
    S = np.eye(n)
    for a, b in pairs.items():
        i, j = _coordinate(system, a), _coordinate(system, b)
        S[i, i] = S[j, j] = 0.0
        S[i, j] = S[j, i] = 1.0
    return S
