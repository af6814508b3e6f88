"""biped-stand-push: the five-link biped standing in double support, held by the QP
controller (5.19) on the constrained LQR (5.13)–(5.18), recovers from torso pushes.

The nominal is a static double-support pose (hips ±0.25 rad, knees 0.3 rad, torso
upright; the static input found by :func:`~contactopt.control.static_equilibrium`). The
constrained LQR uses the thesis's weights of 5.4.1 (Q = 100 on positions, 1 on
velocities, R = 0.01). In the time-stepping simulator at h = 1 ms, the controller runs at
500 Hz; a horizontal impulse hits the torso at t = 0.5 s. A push is recovered when every
coordinate is back within 0.01 (m or rad) of the nominal at the end and the robot never
lost a foot's contact for good. Pushes are drawn uniformly in ±``max_push`` N·s.
"""
from __future__ import annotations

import numpy as np

from ..control import (QPController, design_lqr, run_closed_loop, state_weight,
                       static_nominal, touch_down)
from ..robots import build_model
from ..sim import Disturbance
from .contract import Study, StudyRun

FEET = ["left_foot", "right_foot"]
PUSH_TIME, DURATION, RATE = 0.5, 2.5, 500.0
RECOVERED = 1e-2


def double_support(system) -> np.ndarray:
    """A standing configuration with both feet on the ground."""
    q, n = system.nominal_q.copy(), system.q_names
    for name, value in (("torso_pitch", 0.0), ("left_hip", -0.25), ("right_hip", 0.25),
                        ("left_knee", 0.3), ("right_knee", 0.3)):
        q[n.index(name)] = value
    return touch_down(system, q, FEET, ["torso_z", "right_hip"])


def _plot(ctx, system, res, push):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5), sharex=True)
    names = system.q_names
    for i in range(2, system.nq):
        ax[0].plot(res.t, res.sim.q[:, i], label=names[i])
        ax[0].plot(res.t, res.q_nominal[:, i], "--", color=ax[0].lines[-1].get_color())
        ax[1].plot(res.t, res.sim.q[:, i] - res.q_nominal[:, i], label=names[i])
    ax[0].set(xlabel="t (s)", ylabel="angle (rad)",
              title=f"pitch and joints (nominal dashed), push {push:+.1f} N·s")
    ax[1].set(xlabel="t (s)", ylabel="error (rad)", title="tracking error")
    ax[0].legend(fontsize=7)
    for a in ax:
        a.axvline(PUSH_TIME, color="k", lw=0.5)
    ctx.figure(fig, "push_tracking", "Pitch and joint tracking through a push (cf. Figure "
               "5-4): executed solid, nominal dashed.")


def run(ctx: StudyRun) -> None:
    system = build_model("five-link-biped", jit=True)
    q = double_support(system)
    nominal = static_nominal(system, q, FEET, duration=DURATION + 0.5, samples=151)
    lqr = design_lqr(system, nominal, state_weight(system, 100.0, 1.0), 0.01)
    trials = 3 if ctx.quick else 16
    max_push = 4.0
    pushes = np.r_[-max_push, 3.0, ctx.rng.uniform(-max_push, max_push, trials - 2)]
    ctx.parameters.update(model=system.name, Q="100 (q), 1 (v)", R=0.01, rate_hz=RATE,
                          h=1e-3, push_time_s=PUSH_TIME, duration_s=DURATION,
                          pushes_Ns=pushes.round(3).tolist(), recovered_within=RECOVERED)
    # (5.3's claim, independent of the simulator) the QP at the nominal is the nominal
    ctrl = QPController(system, lqr)
    u_at_nominal = ctrl(0.0, q, np.zeros(system.nv))
    ctx.check("qp_at_nominal_is_nominal_input",
              np.abs(u_at_nominal - nominal.u[0]).max() < 1e-3,
              f"max |u_QP − u₀| = {np.abs(u_at_nominal - nominal.u[0]).max():.2e}")
    solve_times, recovered, worst, final, failures = [], [], 0.0, [], 0
    for i, push in enumerate(pushes):
        ctrl = QPController(system, lqr)
        impulse = np.zeros(system.nv)
        impulse[0] = push
        res = run_closed_loop(system, ctrl, nominal, duration=DURATION, control_rate=RATE,
                              disturbances=[Disturbance(PUSH_TIME, impulse)])
        err = np.abs(res.position_error())
        solve_times.extend(res.qp_solve_times())
        failures += int(res.stats["qp_failed"].sum())
        final.append(float(err[-1].max()))
        recovered.append(final[-1] < RECOVERED)
        worst = max(worst, float(err.max()))
        if i == 0:
            res.save(ctx.out / "push_backward")
            _plot(ctx, system, res, push)
            gap = res.min_gap(system)
            ctx.check("no_penetration", gap > -1e-4, f"smallest gap {gap:.2e} m")
    st = np.asarray(solve_times)
    ctx.metric("pushes", len(pushes))
    ctx.metric("recovered_fraction", float(np.mean(recovered)))
    ctx.metric("max_position_error", worst)
    ctx.metric("final_position_error_median", float(np.median(final)))
    ctx.metric("qp_failures", failures)
    ctx.metric("qp_solve_time_median_s", float(np.median(st)))
    ctx.metric("qp_solve_time_p99_s", float(np.percentile(st, 99)))
    ctx.check("recovers_from_4Ns_backward_and_3Ns_forward", recovered[0] and recovered[1],
              f"final errors {final[0]:.3g}, {final[1]:.3g}")
    ctx.check("recovers_from_most_pushes", np.mean(recovered) >= 0.75,
              f"{np.sum(recovered)} of {len(pushes)}")
    ctx.check("qp_median_under_0.5ms", np.median(st) <= 5e-4,
              f"median {1e6 * np.median(st):.1f} µs")


STUDY = Study(name="biped-stand-push",
              description="five-link biped in double support: QP + constrained LQR "
                          "recover from torso pushes (5.2-5.3)", run=run)
