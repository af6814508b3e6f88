"""climb-step-tracked: the climb of ``climb-step`` executed in the time-stepping simulator
by the QP controller (5.19) on the constrained, jump-Riccati LQR (5.2), as in 5.4.2.

The hybrid DIRCON climb (five modes, see :mod:`contactopt.studies.climb_step`) is sampled
every 5 ms from DIRCON's cubic interpolation, each mode on its own spline with the mode
changes as duplicated knots (impacts at the two touchdowns, lift-offs otherwise), and held
for 0.5 s at its final static pose. The LQR uses 5.4.1's weights ("identical in nature",
5.4.2): Q = 100 on q, 1 on v, R = 0.01. Executed at h = 0.5 ms with the controller at
2 kHz, from the planned initial state. The executed motion is judged on the simulator's
own trajectory: the pelvis height gained, both feet resting on the step at the end, the
tracking error against the nominal, QP solve times and failures. A time step the stepper
cannot solve (after a fall) ends the run there: the motion up to it is judged, and the
``simulated`` check fails (before, the study raised and left no metrics).
"""
from __future__ import annotations

import numpy as np

from ..control import Nominal, QPController, design_lqr, run_closed_loop, state_weight
from ..pipeline.execute import _half_gait_samples
from ..robots import build_model
from ..robots.humanoid import FOOT_CONTACTS, contact_points
from .climb_step import climb_summary, plan_climb, planning_model
from .contract import Study, StudyRun

DT, HOLD = 0.005, 0.5
H, RATE = 5e-4, 2000.0


def climb_nominal(system, climb, dt: float = DT, hold: float = HOLD) -> Nominal:
    """The DIRCON climb as a tracked nominal, plus ``hold`` seconds at its final pose."""
    t, Q, V, U, active = _half_gait_samples(climb, dt)
    extra = np.arange(dt, hold + 1e-9, dt)
    t = np.r_[t, t[-1] + extra]
    Q = np.vstack([Q, np.tile(Q[-1], (len(extra), 1))])
    V = np.vstack([V, np.zeros((len(extra), system.nv))])
    U = np.vstack([U, np.tile(U[-1], (len(extra), 1))])
    active = list(active) + [active[-1]] * len(extra)
    return Nominal.build(t - t[0], Q, V, U, active, system=system.name)


def executed_summary(system, nominal: Nominal, res) -> dict:
    """Final height gain, foot placement and tracking error of an executed climb."""
    par = system.parameters
    z = system.q_names.index("pelvis_z")
    end = contact_points(system, res.sim.q[-1])
    feet = np.array([end[c] for c in FOOT_CONTACTS])
    err = res.position_error()
    return {"final_height_gain": float(res.sim.q[-1, z] - res.sim.q[0, z]),
            "nominal_height_gain": float(nominal.q[-1, z] - nominal.q[0, z]),
            "max_tracking_error": float(np.abs(err).max()),
            "max_base_position_error_m": float(np.abs(err[:, :2]).max()),
            "max_joint_error_rad": float(np.abs(err[:, 2:]).max()),
            "final_tracking_error": float(np.abs(err[-1]).max()),
            "final_feet_gap_max_m": float(np.abs(feet[:, 2] - par.step_height).max()),
            "feet_on_step": bool(np.all(np.abs(feet[:, 2] - par.step_height) < 5e-3)
                                 and np.all(feet[:, 0] > par.step_x)),
            "min_gap_m": res.min_gap(system)}


def run(ctx: StudyRun) -> None:
    system = build_model("planar-humanoid", jit=True)
    # the plan's stages checkpoint in the run folder; ``--resume`` reloads them (a
    # climb-step run's checkpoints copied there are the same plan)
    climb, wall, _ = plan_climb(planning_model(jit=True), ctx.seed, quick=ctx.quick,
                                checkpoints=ctx.checkpoint_dir, resume=ctx.resume)
    climb.save(ctx.out / "climb")
    chk = climb.check(integrate=False)
    planned = climb_summary(system, climb)
    ctx.metric("plan_status", climb.status.value)
    ctx.metric("plan_duration_s", climb.duration)
    ctx.metric("plan_worst_residual", max(chk.residuals.values()))
    ctx.metric("plan_solve_wall_time_s", wall)
    ctx.check("plan_feasible", climb.success and chk.passed and planned["feet_on_step"],
              f"IPOPT {climb.status.value}, recomputed residual "
              f"{max(chk.residuals.values()):.2e}, feet on the step: {planned['feet_on_step']}")
    ctx.parameters.update(knots_per_mode=[len(p.knots) for p in climb.pieces], h=H,
                          control_rate_hz=RATE,
                          sample_dt=DT, hold_s=HOLD, Q="100 (q), 1 (v)", R=0.01)
    nominal = climb_nominal(system, climb)
    nominal.save(ctx.out / "nominal")
    lqr = design_lqr(system, nominal, state_weight(system, 100.0, 1.0), 0.01)
    # a failed time step (after a fall) ends the run with the motion up to it
    res = run_closed_loop(system, QPController(system, lqr), nominal, control_rate=RATE,
                          h=H, keep_failure=True)
    res.save(ctx.out / "executed")
    ctx.metric("simulated_until_s", float(res.t[-1]))
    ctx.check("simulated", res.sim.success,
              f"the time stepper ran {res.t[-1]:.3f} s of {nominal.duration:.3f} s"
              + ("" if res.sim.success else f": {res.sim.message}"))
    out = executed_summary(system, nominal, res)
    for key, value in out.items():
        ctx.metric(key, value)
    st = res.qp_solve_times()
    ctx.metric("qp_solve_time_median_s", float(np.median(st)))
    ctx.metric("qp_solve_time_p99_s", float(np.percentile(st, 99)))
    ctx.metric("qp_failures", int(res.stats["qp_failed"].sum()))
    ctx.metric("qp_unplanned_contact_steps", int(np.sum(res.stats["qp_unplanned"] > 0)))
    ctx.metric("lqr_jumps", len(lqr.jumps))
    ctx.check("climbed", out["feet_on_step"] and out["final_height_gain"] >
              0.9 * out["nominal_height_gain"],
              f"executed pelvis gain {out['final_height_gain']:.3f} m (nominal "
              f"{out['nominal_height_gain']:.3f} m), feet {out['final_feet_gap_max_m']:.1e} m "
              f"off the step's top")
    ctx.check("tracked", out["max_tracking_error"] < 0.1,
              f"max |q − q₀| {out['max_tracking_error']:.3f} (m or rad)")
    ctx.check("no_qp_failure", int(res.stats["qp_failed"].sum()) == 0)
    _plot(ctx, system, nominal, res)


def _plot(ctx, system, nominal, res) -> None:
    import matplotlib.pyplot as plt

    names = system.q_names
    fig, axes = plt.subplots(2, 6, figsize=(18, 5.5), sharex=True)
    for ax, i in zip(axes.ravel(), range(system.nq)):
        ax.plot(nominal.t, nominal.q[:, i], "--", color="0.4", label="nominal")
        ax.plot(res.t, res.sim.q[:, i], color="C0", label="executed")
        for ti in nominal.transition_times():
            ax.axvline(ti, color="k", lw=0.4)
        ax.set_title(names[i], fontsize=9)
    axes.ravel()[-1].axis("off")
    axes[0, 0].legend(fontsize=7)
    ctx.figure(fig, "climb_tracking", "The climb executed: nominal dashed, executed "
               "solid, mode changes as vertical lines.")


STUDY = Study(name="climb-step-tracked",
              description="the climb-step motion executed by constrained/jump LQR + QP "
                          "tracking in the time-stepping simulator (5.4.2)", run=run)
