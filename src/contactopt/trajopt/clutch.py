"""Binary clutch variables on a contact-implicit program (thesis 4.2.4, (4.25)–(4.26)).

A clutch connects a massless spring of stiffness K to a joint: engaged (c = 1) it
applies ``τ = −K (q_j − q_neutral)``, disengaged (c = 0) nothing. The spring acts
through a transmission column of the model's B (a channel that is not a motor, e.g.
the runner's knees): :func:`add_clutch` binds that channel's input to the clutched
spring torque at every knot, ``u_k,a + c_k K l(q_k) = 0`` with ``l(q) = q_j − q_neutral``
the spring's deflection (zero in its neutral state), so the torque enters the
backward-Euler dynamics (4.2) through the existing ``B u`` term and the re-simulation
replays it unchanged. Then

- (4.25) ``c_k² − c_k = 0``: c_k binary. Posed either literally (``binary="equality"``)
  or, by default, as the equivalent complementarity ``0 ≤ c_k ⊥ 1 − c_k ≥ 0`` so the
  program's complementarity strategy (ε-relaxation by default) relaxes and then tightens
  it with the contact conditions: at ε = 0 it is exactly (4.25) on [0, 1]. The literal
  equality keeps c at whichever root it starts near (its gradient 2c − 1 never vanishes
  there), so the solver cannot move the switching knots.
- (4.26) ``l(q_{k+1}) (c_{k+1} − c_k) = 0``: the clutch may change state only when the
  spring is neutral. Posed literally with ``binary="equality"``; by default as the
  equivalent complementarity ``0 ≤ s_l ⊥ s_c ≥ 0`` with slacks ``s_l ≥ |l(q_{k+1})|``,
  ``s_c ≥ |c_{k+1} − c_k|`` (at a solution s_l s_c = 0 forces |l| |Δc| = 0, and any
  solution of (4.26) gives one), so the schedule relaxes it too: with ε > 0 the clutch
  may slip near neutral, at ε = 0 the condition is exact.

Measured (tests/trajopt/test_clutch.py): with the complementarity forms the solver
places the switching knot from a guess of c = 0 or 0.5 when the schedule starts at
ε ≥ 1/4 (then c(1 − c) ≤ ε does not bind, e.g. ``Relaxation(schedule=(1, 0.1, 1e-2,
1e-4, 0))``); starting at the default ε = 1e-2 it cannot move c between the roots and
reports the switch infeasible.

:func:`clutch_residuals` recomputes the three conditions from a result with NumPy.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError

BINARY_FORMS = ("complementarity", "equality")


@dataclass(frozen=True)
class Clutch:
    """Where one clutch lives: its joint and B column, spring, and the program's names."""

    joint: str
    q_index: int
    actuator: int
    stiffness: float
    neutral: float
    block: str          # the variable block of c_k (knots 1 … N)

    def deflection(self, q) -> np.ndarray:
        """l(q) = q_j − q_neutral (per knot for a 2-D array of states)."""
        return np.asarray(q)[..., self.q_index] - self.neutral


def add_clutch(problem, joint: str, *, stiffness: float, neutral: float = 0.0,
               actuator: str | None = None, binary: str = "complementarity",
               engaged=None) -> Clutch:
    """Add a clutch on ``joint`` (4.25)–(4.26) to a ContactImplicitProblem.

    ``actuator`` names the B column the spring acts through (default: the joint's own);
    ``engaged`` optionally gives the guess of c per step (N values in [0, 1]).
    """
    s, p, N = problem.system, problem.program, problem.N
    if joint not in s.q_names:
        raise ModelError(f"clutch: model {s.name!r} has no joint {joint!r}; its "
                         f"coordinates are {', '.join(s.q_names)}")
    actuator = joint if actuator is None else actuator
    if actuator not in s.actuator_names:
        raise ModelError(f"clutch on {joint!r}: model {s.name!r} has no transmission "
                         f"{actuator!r} for the spring to act through; its B columns are "
                         f"{', '.join(s.actuator_names) or '(none)'}")
    if binary not in BINARY_FORMS:
        raise ModelError(f"clutch: binary must be one of {BINARY_FORMS}, got {binary!r}")
    if not stiffness > 0:
        raise ModelError(f"clutch on {joint!r}: stiffness must be positive, got {stiffness}")
    clutch = Clutch(joint, s.q_names.index(joint), s.actuator_names.index(actuator),
                    float(stiffness), float(neutral), f"clutch_{joint}")
    steps = range(1, N + 1)
    guess = 0.0 if engaged is None else np.asarray(engaged, float).reshape(N, 1)
    p.add_variables(clutch.block, 1, steps, lower=0.0, upper=1.0, guess=guess)
    # the transmission carries only the spring: its effort bound must not clip it
    u = p.block("u")
    u.lower[:, clutch.actuator], u.upper[:, clutch.actuator] = -np.inf, np.inf

    def deflection(k):
        return p.var("q", k)[clutch.q_index] - clutch.neutral

    def torque(view):
        return view.u[clutch.actuator] + view[clutch.block] * clutch.stiffness \
            * deflection(view.knot)

    p.add_constraint(f"clutch:{joint}:torque", torque, knots=steps)
    if binary == "equality":
        p.add_constraint(f"clutch:{joint}:binary", lambda view: view[clutch.block] ** 2
                         - view[clutch.block], knots=steps)
    else:
        p.add_complementarity(f"complementarity:clutch:{joint}:binary",
                              lambda view: view[clutch.block],
                              lambda view: 1 - view[clutch.block], knots=steps)
    if N < 2:
        return clutch
    between = range(1, N)
    if binary == "equality":
        p.add_constraint(f"clutch:{joint}:switch",
                         lambda view: deflection(view.knot + 1)
                         * (view.next(clutch.block) - view[clutch.block]), knots=between)
        return clutch
    # (4.26) as 0 ≤ s_l ⊥ s_c ≥ 0 with s_l ≥ |l(q_{k+1})|, s_c ≥ |c_{k+1} − c_k|
    p.add_variables(f"{clutch.block}_switch", 2, between, lower=0.0)

    def bounds(view):
        s_l, s_c = view[f"{clutch.block}_switch"][0], view[f"{clutch.block}_switch"][1]
        l, dc = deflection(view.knot + 1), view.next(clutch.block) - view[clutch.block]
        return ca.vertcat(s_l - l, s_l + l, s_c - dc, s_c + dc)

    p.add_constraint(f"clutch:{joint}:switch_bounds", bounds, lower=0.0, upper=np.inf,
                     knots=between)
    p.add_complementarity(f"complementarity:clutch:{joint}:switch",
                          lambda view: view[f"{clutch.block}_switch"][0],
                          lambda view: view[f"{clutch.block}_switch"][1], knots=between)
    return clutch


def clutch_state(clutch: Clutch, result) -> np.ndarray:
    """c_k for k = 1 … N read from a result's program values."""
    values = result.program.values
    if clutch.block not in values:
        raise ModelError(f"the result holds no clutch {clutch.block!r}; it has "
                         f"{', '.join(values)}")
    return np.asarray(values[clutch.block], float).ravel()


def clutch_residuals(clutch: Clutch, result) -> dict:
    """(4.25), (4.26) and the torque binding recomputed with NumPy from a result."""
    c = clutch_state(clutch, result)
    lq = clutch.deflection(result.q[1:])
    return {"binary": float(np.max(np.abs(c * c - c), initial=0.0)),
            "switch": float(np.max(np.abs(lq[1:] * np.diff(c)), initial=0.0)),
            "torque": float(np.max(np.abs(result.u[:, clutch.actuator]
                                          + c * clutch.stiffness * lq), initial=0.0))}


__all__ = ["BINARY_FORMS", "Clutch", "add_clutch", "clutch_residuals", "clutch_state"]
