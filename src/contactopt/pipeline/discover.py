"""Stage 1: a periodic half gait discovered by contact-implicit optimization (chapter 4).

No contact schedule is given: from a standing initial guess (the nominal pose at every
knot, the base moved uniformly by one stride, zero forces), the program (4.1)–(4.7)
with the half-gait symmetry (4.23) and the minimum stride (4.24) minimizes the effort
cost ∫ (10 uᵀu / u_max² + 0.01 vᵀv) dt, with per-step time steps (4.20). The
complementarity constraints are handled by the exact penalty with ρ = 100 then 1000,
warm-started (measured here: one to two orders of magnitude faster than the ε-relaxation
on this problem, with the same strict feasibility check at the end).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..trajopt import ContactImplicitProblem, ExactPenalty
from .gait import GaitSpec


@dataclass(frozen=True)
class DiscoverySettings:
    steps: int = 14
    duration: tuple[float, float] = (0.4, 1.0)
    penalties: tuple[float, ...] = (100.0, 1000.0)
    max_iter: int = 1500


def half_gait_problem(system, spec: GaitSpec, settings: DiscoverySettings):
    """The discovery program: a contact-implicit half gait with mirror periodicity (4.23),
    minimum travel (4.24), effort cost, pitch and input bounds, from a standing guess."""
    N = settings.steps
    h_mean = float(np.mean(settings.duration)) / N
    prob = ContactImplicitProblem(system, N, duration=settings.duration, time_steps="per_step",
                                  step_bounds=(0.4 * h_mean, 2.5 * h_mean))
    M = spec.mirror_matrix()
    forward = system.q_names.index(spec.forward)
    rows = [i for i in range(system.nq) if i != forward]
    prob.add_periodicity(q_map=M, v_map=M, q_rows=rows)
    prob.add_min_travel(spec.forward, spec.stride)
    p = prob.program
    umax = spec.effort_limit
    p.add_cost("effort", lambda v: v.h * (10.0 * ca.sumsqr(v.u) / umax ** 2
                                         + 0.01 * ca.sumsqr(v.v)), knots=range(1, N + 1))
    lo, hi = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    pitch = system.q_names.index(spec.pitch)
    lo[pitch], hi[pitch] = -spec.pitch_limit, spec.pitch_limit
    p.set_bounds("q", lo, hi)
    p.set_bounds("u", -umax, umax)
    q = np.tile(system.nominal_q, (N + 1, 1))
    q[:, forward] += np.linspace(0.0, spec.stride, N + 1)
    prob.set_initial_guess(q=q, h=np.full(N, h_mean))
    return prob


def discover_gait(system, spec: GaitSpec, settings: DiscoverySettings = DiscoverySettings(),
                  progress=False):
    """Solve the half-gait program; returns (ContactImplicitResult, wall time)."""
    prob = half_gait_problem(system, spec, settings)
    start = time.perf_counter()
    result = prob.solve({"raise_on_failure": False, "max_iter": settings.max_iter,
                         "strategy": ExactPenalty(schedule=settings.penalties),
                         "progress": progress})
    return result, time.perf_counter() - start
