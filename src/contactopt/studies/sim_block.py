"""sim-block: time stepping (3.7)–(3.13) against closed forms.

A block sliding on flat ground at v₀ = 2 m/s stops at t* = v₀/(μg) after d* = v₀²/(2μg);
a ball released with its lowest point 1 m above the ground lands at t* = √(2/g) and,
the impact being inelastic, stays there. The first-order scheme must stop the block
within h of t* and d* within v₀h, never let the ball penetrate, and never gain energy.
The hybrid simulator, integrating the sliding mode exactly, is shown beside it.
"""
from __future__ import annotations

import numpy as np

from ..robots import BlockParams, PointMassParams, ball, block
from ..sim import TimeStepper
from ..sim.hybrid import simulate_hybrid
from .contract import Study, StudyRun

V0 = 2.0
DROP = 1.0
PENETRATION_TOL = 1e-9


def _stop(result, axis=0):
    k = int(np.argmax(np.abs(result.v[:, axis]) <= 1e-9))
    return result.t[k], result.q[k, axis] - result.q[0, axis]


def _block_part(ctx, h_list):
    p = BlockParams()
    system = block(p)
    g, mu = p.gravity, p.mu
    t_exact, d_exact = V0 / (mu * g), V0 ** 2 / (2 * mu * g)
    runs = {}
    for h in h_list:
        r = TimeStepper(system, h=h).simulate(system.nominal_q, [V0, 0, 0], 1.5 * t_exact)
        runs[h] = r
    h = h_list[0]
    r = runs[h]
    r.save(ctx.out / "block_timestepping")
    t_stop, dist = _stop(r)
    ctx.metric("block_stop_time_s", t_stop)
    ctx.metric("block_stop_time_closed_form_s", t_exact)
    ctx.metric("block_stop_distance", dist)
    ctx.metric("block_stop_distance_closed_form", d_exact)
    ctx.check("block_stop_time_within_h", abs(t_stop - t_exact) <= h,
              f"|{t_stop:.6f} − {t_exact:.6f}| ≤ h = {h:g}")
    ctx.check("block_stop_distance_within_v0_h", abs(dist - d_exact) <= V0 * h,
              f"|{dist:.6f} − {d_exact:.6f}| ≤ v₀h = {V0 * h:g}")
    errors = [abs(_stop(runs[hh])[1] - d_exact) for hh in h_list]
    ctx.metric("block_stop_distance_error", errors[0])
    ctx.metric("block_stop_distance_error_fine_h", errors[-1])
    ctx.metric("fine_h", h_list[-1])
    if len(h_list) > 1:
        order = np.log(errors[0] / errors[-1]) / np.log(h_list[0] / h_list[-1])
        ctx.metric("block_distance_convergence_order", order)
        ctx.check("block_first_order_convergence", 0.8 <= order <= 1.2,
                  f"observed order {order:.2f} (expected 1)")
    E = r.energy(system)
    ctx.check("block_energy_never_increases", np.diff(E).max() <= 1e-9,
              f"max step energy change {np.diff(E).max():.2e} J")
    hy = simulate_hybrid(system, system.nominal_q, [V0, 0, 0], 1.5 * t_exact)
    stick = [e["t"] for e in hy.events if e["kind"] == "stick"]
    ctx.metric("block_stop_time_hybrid_s", stick[0] if stick else None)
    ctx.check("block_hybrid_stop_time_exact", bool(stick) and abs(stick[0] - t_exact) < 1e-8,
              f"hybrid stick event at {stick[0] if stick else None}")
    return r, hy, t_exact, d_exact, mu * g


def _ball_part(ctx, h):
    p = PointMassParams(radius=0.05, actuated=(), height=DROP)
    system = ball(p)
    t_exact = np.sqrt(2 * DROP / p.gravity)
    r = TimeStepper(system, h=h).simulate(system.nominal_q, [0.0, 0.0], 1.0)
    r.save(ctx.out / "ball_timestepping")
    phi = np.array([system.phi(q)[0] for q in r.q])
    k = int(np.argmax(r.active[:, 0]))
    ctx.metric("ball_impact_time_s", r.t[k])
    ctx.metric("ball_impact_time_closed_form_s", t_exact)
    pen = max(0.0, -phi.min())
    ctx.metric("ball_max_penetration", pen)
    ctx.metric("ball_max_penetration_closed_form", 0.0)
    ctx.check("ball_impact_time_within_2h", abs(r.t[k] - t_exact) <= 2 * h,
              f"|{r.t[k]:.4f} − {t_exact:.4f}| ≤ 2h")
    ctx.check("ball_never_penetrates", pen <= PENETRATION_TOL,
              f"max penetration {pen:.2e} ≤ {PENETRATION_TOL:g} m")
    rest = np.abs(r.v[k + 2:]).max()
    ctx.check("ball_stays_at_rest", rest <= 1e-9, f"max |v| after landing {rest:.2e}")
    E = r.energy(system)
    ctx.check("ball_energy_never_increases", np.diff(E).max() <= 1e-9,
              f"max step energy change {np.diff(E).max():.2e} J")
    return r, phi, t_exact, p.gravity


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    h_list = [1e-3, 1e-4] if not ctx.quick else [1e-3, 2.5e-4]
    ctx.parameters.update(v0=V0, drop_height=DROP, h=h_list[0], h_list=h_list,
                          block=str(BlockParams()))
    r, hy, t_exact, d_exact, decel = _block_part(ctx, h_list)
    rb, phi, tb, g = _ball_part(ctx, h_list[0])
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    t = np.linspace(0, r.t[-1], 400)
    ax = axes[0]
    ax.plot(r.t, r.v[:, 0], label=f"time stepping, h = {h_list[0]:g}")
    ax.plot(hy.t, hy.v[:, 0], "--", label="hybrid (event-driven)")
    ax.plot(t, np.maximum(V0 - decel * t, 0), ":k", label="closed form")
    ax.set(xlabel="t (s)", ylabel="v_x (m/s)", title="sliding block")
    ax.legend()
    ax = axes[1]
    ax.plot(r.t, r.q[:, 0] - r.q[0, 0], label="time stepping")
    xs = np.where(t < t_exact, V0 * t - 0.5 * decel * t ** 2, d_exact)
    ax.plot(t, xs, ":k", label="closed form")
    ax.set(xlabel="t (s)", ylabel="x (m)", title="block position")
    ax.legend()
    ax = axes[2]
    ax.plot(rb.t, phi, label="time stepping: gap φ")
    tt = np.linspace(0, rb.t[-1], 400)
    ax.plot(tt, np.maximum(DROP - 0.5 * g * tt ** 2, 0), ":k", label="closed form")
    ax.axvline(tb, color="gray", lw=0.5)
    ax.set(xlabel="t (s)", ylabel="φ (m)", title="ball dropped from 1 m")
    ax.legend()
    ctx.figure(fig, "block_and_ball", "time stepping against the closed forms")


STUDY = Study(name="sim-block",
              description="time stepping vs closed forms: a sliding block, a dropped ball",
              run=run)
