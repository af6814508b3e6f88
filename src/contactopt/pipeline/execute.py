"""Stages 3 and 4: the refined half gait chained into a walk, stabilized by the
constrained/jump LQR (5.12)–(5.18) and the QP controller (5.19), executed in the
time-stepping simulator (3.7)–(3.13)."""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..control import Nominal, QPController, design_lqr, run_closed_loop, state_weight
from ..control.closed_loop import ClosedLoopResult
from .gait import GaitSpec


@dataclass(frozen=True)
class ExecuteSettings:
    steps: int = 4
    sample_dt: float = 0.005
    h: float = 5e-4
    control_rate: float = 2000.0
    q_weight: float = 100.0
    v_weight: float = 1.0
    r_weight: float = 0.01
    lqr_substeps: int = 1         # RK4 steps of the Riccati sweep per sample interval
    qp: dict = field(default_factory=dict)  # QPOptions changes (e.g. resync_window)
    stop_at_plan_end: bool = True  # end the run when the controller's clock has used the plan


def _half_gait_samples(gait, dt: float):
    """(t, q, v, u, feet) of one half gait: each mode sampled on its own spline, its last
    knot kept exactly (a transition follows at the same time)."""
    t_all, q_all, v_all, u_all, feet = [], [], [], [], []
    for p in gait.pieces:
        ks = list(p.knots)
        t0, t1 = gait.t[ks[0]], gait.t[ks[-1]]
        ts = np.arange(t0, t1 - 1e-9, dt)
        Q, V, U = gait.interpolate(ts) if ts.size else (np.zeros((0, gait.q.shape[1])),) * 3
        t_all += [ts, [t1]]
        q_all += [Q, gait.q[[ks[-1]]]]
        v_all += [V, gait.v[[ks[-1]]]]
        u_all += [U, gait.u[[ks[-1]]]]
        feet += [tuple(p.active)] * (ts.size + 1)
    return (np.concatenate(t_all), np.vstack(q_all), np.vstack(v_all), np.vstack(u_all), feet)


def chain_half_gaits(system, spec: GaitSpec, gait, steps: int, dt: float) -> Nominal:
    """``steps`` half gaits, mirrored on odd ones and moved forward by the stride."""
    t, Q, V, U, feet = _half_gait_samples(gait, dt)
    t = t - t[0]
    period = float(t[-1])
    fwd = system.q_names.index(spec.forward)
    stride = float(gait.q[-1, fwd] - gait.q[0, fwd])
    Q = Q.copy()
    Q[:, fwd] -= gait.q[0, fwd]          # translation invariance: start the walk at x = 0
    M, Mu = spec.mirror_matrix(), spec.input_mirror_matrix()
    parts = {"t": [], "q": [], "v": [], "u": [], "feet": []}
    for i in range(steps):
        keep = slice(None) if i == steps - 1 else slice(0, len(t) - 1)  # end = next start
        Mi, Mui = (M, Mu) if i % 2 else (np.eye(len(M)), np.eye(len(Mu)))
        q = Q @ Mi.T
        q[:, fwd] += i * stride
        parts["t"].append(t[keep] + i * period)
        parts["q"].append(q[keep])
        parts["v"].append((V @ Mi.T)[keep])
        parts["u"].append((U @ Mui.T)[keep])
        fs = [tuple(sorted(spec.mirror_foot(f) for f in s)) if i % 2 else s for s in feet]
        parts["feet"] += fs[keep]
    return Nominal.build(np.concatenate(parts["t"]), np.vstack(parts["q"]),
                         np.vstack(parts["v"]), np.vstack(parts["u"]), parts["feet"],
                         system=system.name)


@dataclass(frozen=True)
class Execution:
    nominal: Nominal
    lqr: object
    closed_loop: object
    design_time_s: float
    run_time_s: float
    stopped_at: float | None = None   # real time the run ended early (None: ran to the end)


def execute_walk(system, spec: GaitSpec, gait, settings: ExecuteSettings = ExecuteSettings()):
    """Chain, design the LQR along the chain, run the QP controller in the simulator."""
    nominal = chain_half_gaits(system, spec, gait, settings.steps, settings.sample_dt)
    start = time.perf_counter()
    # S held over the last control period of every mode: the exact boundary layer there
    # is thinner than a zero-order hold can follow (control.design, ``end_layer``)
    lqr = design_lqr(system, nominal, state_weight(system, settings.q_weight,
                                                   settings.v_weight), settings.r_weight,
                     substeps=settings.lqr_substeps, end_layer=1.0 / settings.control_rate)
    design = time.perf_counter() - start
    start = time.perf_counter()
    res = run_closed_loop(system, QPController(system, lqr, **settings.qp), nominal,
                          control_rate=settings.control_rate, h=settings.h)
    run = time.perf_counter() - start
    stop = plan_end_time(res, nominal) if settings.stop_at_plan_end else None
    if stop is not None:
        res = truncate_closed_loop(res, stop)
    return Execution(nominal, lqr, res, design, run, stop)


def real_time_of(result: ClosedLoopResult, tau: float) -> float | None:
    """The first real time at which the controller's clock (reset at early or late
    touchdowns, :meth:`QPController.clock`) reached the nominal's time ``tau``; None if it
    never did or the run kept no clock records."""
    qt, qc = (np.asarray(result.stats.get(k, ()), float) for k in ("qp_t", "qp_clock"))
    hit = np.flatnonzero(qc >= tau - 1e-12) if qc.size and qc.size == qt.size else ()
    return float(qt[hit[0]]) if len(hit) else None


def plan_end_time(result: ClosedLoopResult, nominal: Nominal) -> float | None:
    """The real time at which the controller's clock reached the end of the nominal, when
    that came before the simulation's end (its clock ran ahead after early touchdowns);
    past it the controller has no reference left, so the run ends there."""
    stop = real_time_of(result, float(nominal.t[-1]))
    return stop if stop is not None and stop < float(result.t[-1]) - 1e-12 else None


def truncate_closed_loop(result: ClosedLoopResult, t_end: float) -> ClosedLoopResult:
    """The run up to real time ``t_end`` (knots with t ≤ t_end, the steps between them,
    controller calls made before it): what stopping the simulation there would have given,
    the time stepper being causal."""
    sim = result.sim
    n = int(np.searchsorted(sim.t, t_end + 1e-12))          # knots kept
    if n < 2:
        raise ValueError(f"cannot stop the run at t = {t_end}: it starts at {sim.t[0]}")
    knots = {k: getattr(sim, k)[:n] for k in ("t", "q", "v")}
    steps = {k: getattr(sim, k)[:n - 1] for k in ("u", "lambda_n", "lambda_t", "active",
                                                    "lcp_iterations", "fallback")}
    calls = np.asarray(result.stats.get("qp_t", ()), float) < t_end - 1e-12
    stats = {k: a[calls] if len(a) == calls.size else a for k, a in result.stats.items()}
    return ClosedLoopResult(replace(sim, **knots, **steps,
                                    message=f"stopped at t = {t_end:.4f} s: the "
                                            f"controller's clock reached the plan's end"),
                            result.q_nominal[:n], result.v_nominal[:n],
                            result.u_nominal[:n], result.control_rate, stats)


def touchdowns_completed(system, spec: GaitSpec, execution: Execution,
                         tol: float = 5e-3) -> int:
    """Planned touchdowns that happened: shortly after each planned mode change where a
    foot lands, that foot is on the ground and the torso is up."""
    res, nominal = execution.closed_loop, execution.nominal
    h = res.sim.options["h"]
    z = system.q_names.index(spec.height)
    index = {c.name: c.index for c in system.contacts}
    done = 0
    for ti in nominal.transition_times():
        # the touchdown as the controller's (reset) clock saw it
        seen = real_time_of(res, ti)
        k = min(int(round(((ti if seen is None else seen) - res.t[0]) / h)) + 20,
                len(res.t) - 1)
        landing = nominal.active_at(ti + 1e-9).contact_names() - \
            nominal.active_at(ti - 1e-9).contact_names()
        phi = system.phi(res.sim.q[k])
        if landing and all(phi[index[f]] < tol for f in landing) and \
                res.sim.q[k, z] > 0.5 * nominal.q[0, z]:
            done += 1
    return done


def planned_touchdowns(nominal: Nominal) -> int:
    """Number of transitions in the nominal at which a contact becomes active."""
    return sum(1 for ti in nominal.transition_times()
               if nominal.active_at(ti + 1e-9).contact_names()
               - nominal.active_at(ti - 1e-9).contact_names())
