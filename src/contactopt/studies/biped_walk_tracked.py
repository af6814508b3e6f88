"""biped-walk-tracked: the biped-walk gait of the 5.4.1 walker (toe/heel feet, passive
ankles, back joint) tracked over four steps by the QP controller (5.19) on the
constrained, jump-Riccati LQR (5.2), executed in the time-stepping simulator.

The gait is the biped-walk half gait (hybrid DIRCON, 5.1.2; see
:mod:`contactopt.studies.biped_walk`), solved here again (coarse gait from its stride
guess, then the graded single-support mesh whose one-step integration error is small: the
earlier uniform 10-knot single support, 0.54, was tracked at +6 % cost of transport over
two steps and +182 % over four). The tracked nominal chains ``steps`` half gaits (mirrored
on odd steps, moved forward by the step), each sampled every 5 ms on DIRCON's cubic
splines with every mode's last knot kept (the knots between the lift-off, swing and
pre-strike modes, where nothing changes, are not duplicated); a half gait ends just
before the right toe's impact and the next begins at the mirrored post-impact state, both
at the same time (a duplicated knot: the jump Riccati equation crosses it with the
linearized impact map). LQR weights of 5.4.1:
Q = 100 on positions, 1 on velocities, R = 0.01. Simulated at h = 0.5 ms with the
controller at 2 kHz and its phase reset at impacts (``resync_window`` = 50 ms: without it
the walker fell after the first step, one of four heel strikes landing; with it all four
land, measured on the earlier gait). ``--quick`` solves the gait on the quick graded mesh
and tracks two steps.

Cost of transport (5.4.1): ∫ Σ_j |u_j q̇_j| dt / (M g d) over the actuated joints, for
the nominal (the chained samples) and for the executed run (the simulator's inputs).
"""
from __future__ import annotations

import time

import numpy as np

from ..control import (Nominal, QPController, cost_of_transport, design_lqr,
                       run_closed_loop, state_weight)
from ..pipeline.gait import gait_spec
from ..robots import build_model
from .biped_walk import KNOTS, QUICK_KNOTS, sample_half_gait, solve_gait
from .contract import Study, StudyRun

DT, H, RATE = 0.005, 5e-4, 2000.0
RESYNC = 0.05                   # s, the QP's phase reset at planned impacts (QPOptions)
Q_POS, Q_VEL, R_IN = 100.0, 1.0, 0.01


def chain(system, gait, steps: int, dt: float = DT) -> Nominal:
    """``steps`` half gaits (see the module docstring), the walk starting at x = 0."""
    spec = gait_spec(system)
    t, Q, V, U, feet = sample_half_gait(gait, dt)
    t = t - t[0]
    period = float(t[-1])
    fwd = system.q_names.index(spec.forward)
    advance = float(gait.q[-1, fwd] - gait.q[0, fwd])   # q is continuous at the impact
    Q = Q.copy()
    Q[:, fwd] -= gait.q[0, fwd]
    M, Mu = spec.mirror_matrix(), spec.input_mirror_matrix()
    parts = {"t": [], "q": [], "v": [], "u": [], "feet": []}
    for i in range(steps):
        Mi, Mui = (M, Mu) if i % 2 else (np.eye(len(M)), np.eye(len(Mu)))
        q = Q @ Mi.T
        q[:, fwd] += i * advance
        parts["t"].append(t + i * period)
        parts["q"].append(q)
        parts["v"].append(V @ Mi.T)
        parts["u"].append(U @ Mui.T)
        parts["feet"] += [tuple(sorted(spec.mirror_foot(f) for f in s)) if i % 2 else s
                          for s in feet]
    return Nominal.build(np.concatenate(parts["t"]), np.vstack(parts["q"]),
                         np.vstack(parts["v"]), np.vstack(parts["u"]), parts["feet"],
                         system=system.name)


def heel_strikes(system, nominal: Nominal, res, tol: float = 5e-3) -> tuple[int, int]:
    """(planned, completed) heel strikes: 10 ms after each planned one the landing heel is
    on the ground (gap below ``tol``) and the pelvis above half its nominal height."""
    index = {c.name: c.index for c in system.contacts}
    z = system.q_names.index("pelvis_z")
    h = res.sim.options["h"]
    planned = done = 0
    for ti in nominal.transition_times():
        new = nominal.active_at(ti + 1e-9).contact_names() - \
            nominal.active_at(ti - 1e-9).contact_names()
        heels = [f for f in new if f.endswith("heel")]
        if not heels:
            continue
        planned += 1
        k = min(int(round((ti - res.t[0]) / h)) + 20, len(res.t) - 1)
        phi = system.phi(res.sim.q[k])
        done += int(all(phi[index[f]] < tol for f in heels)
                    and res.sim.q[k, z] > 0.5 * nominal.q[0, z])
    return planned, done


def _plot(ctx, system, nominal, res) -> None:
    import matplotlib.pyplot as plt

    names = system.q_names
    shown = [2] + list(range(3, system.nq))
    fig, axes = plt.subplots(2, 4, figsize=(15, 6), sharex=True)
    for ax, i in zip(axes.ravel(), shown):
        ax.plot(nominal.t, nominal.q[:, i], "--", color="0.4", label="nominal")
        ax.plot(res.t, res.sim.q[:, i], color="C0", label="executed")
        for ti in nominal.impact_times():
            ax.axvline(ti, color="k", lw=0.4)
        ax.set(title="body pitch" if i == 2 else names[i])
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].set_ylabel("rad")
    axes[1, 0].set_ylabel("rad")
    axes[0, 0].legend(fontsize=7)
    ctx.figure(fig, "walk_tracking", "Body pitch and joint tracking over the steps (cf. "
               "Figure 5-4): nominal dashed, executed solid, impacts as vertical lines.")


def run(ctx: StudyRun) -> None:
    system = build_model("toe-heel-biped", jit=True)
    knots = QUICK_KNOTS if ctx.quick else KNOTS
    steps = 2 if ctx.quick else 4
    ctx.parameters.update(model=system.name, knots=list(knots), h=H, control_rate_hz=RATE,
                          Q=f"{Q_POS:g} (q), {Q_VEL:g} (v)", R=R_IN, steps=steps,
                          sample_dt=DT, resync_window_s=RESYNC)
    for attempt in range(3):          # the biped-walk stride guess, new noise if needed
        gait, wall = solve_gait(system, np.random.default_rng(ctx.seed + attempt),
                                knots=knots, guided=True)
        if gait.success:
            break
    gait.save(ctx.out / "gait")
    worst = max(gait.residuals.values(), default=np.inf)
    ctx.metric("gait_seed_attempts", attempt + 1)
    ctx.metric("gait_solver_status", gait.status.value)
    ctx.metric("gait_solve_wall_time_s", wall)
    ctx.metric("gait_worst_residual", worst)
    ctx.check("gait_dynamically_feasible", gait.success and worst < 1e-6,
              f"status {gait.status.value}, worst constraint residual {worst:.2e}")
    nominal = chain(system, gait, steps)
    nominal.save(ctx.out / "nominal")
    start = time.perf_counter()
    lqr = design_lqr(system, nominal, state_weight(system, Q_POS, Q_VEL), R_IN)
    ctx.metric("lqr_design_time_s", time.perf_counter() - start)
    start = time.perf_counter()
    res = run_closed_loop(system, QPController(system, lqr, resync_window=RESYNC), nominal,
                          control_rate=RATE, h=H)
    ctx.metric("closed_loop_wall_time_s", time.perf_counter() - start)
    res.save(ctx.out / "executed")
    err = res.position_error()
    cot_nom = cost_of_transport(system, nominal.t, nominal.q, nominal.v, nominal.u[:-1])
    cot_exe = cost_of_transport(system, res.t, res.sim.q, res.sim.v, res.sim.u)
    planned, done = heel_strikes(system, nominal, res)
    st = res.qp_solve_times()
    z = system.q_names.index("pelvis_z")
    ctx.metric("steps", steps)
    ctx.metric("distance_nominal_m", float(nominal.q[-1, 0] - nominal.q[0, 0]))
    ctx.metric("distance_executed_m", float(res.sim.q[-1, 0] - res.sim.q[0, 0]))
    ctx.metric("nominal_cost_of_transport", cot_nom)
    ctx.metric("executed_cost_of_transport", cot_exe)
    ctx.metric("cost_of_transport_increase", cot_exe / cot_nom - 1.0)
    ctx.metric("thesis_cost_of_transport", [0.139, 0.143])
    ctx.metric("max_pitch_error_rad", float(np.abs(err[:, 2]).max()))
    ctx.metric("max_joint_error_rad", float(np.abs(err[:, 3:]).max()))
    ctx.metric("steps_completed", done)
    ctx.metric("heel_strikes_planned", planned)
    ctx.metric("qp_failures", int(res.stats["qp_failed"].sum()))
    ctx.metric("qp_relaxed", int(res.stats["qp_relaxed"].sum()))
    ctx.metric("qp_unplanned_contact_steps", int(np.sum(res.stats["qp_unplanned"] > 0)))
    ctx.metric("qp_solve_time_median_s", float(np.median(st)))
    ctx.metric("qp_solve_time_p99_s", float(np.percentile(st, 99)))
    ctx.metric("lqr_jumps", len(lqr.jumps))
    ctx.metric("lqr_manifold_residual", lqr.manifold_residual)
    _plot(ctx, system, nominal, res)
    ctx.check("all_steps_completed", done == planned == steps, f"{done} of {planned} heel "
              f"strikes landed ({steps} steps planned)")
    ctx.check("pelvis_stays_up", res.sim.q[:, z].min() > 0.5 * nominal.q[0, z],
              f"lowest pelvis height {res.sim.q[:, z].min():.3f} m")
    ctx.check("cost_of_transport_within_3_percent", abs(cot_exe / cot_nom - 1) <= 0.03,
              f"nominal {cot_nom:.4f}, executed {cot_exe:.4f} "
              f"({100 * (cot_exe / cot_nom - 1):+.2f}%)")


STUDY = Study(name="biped-walk-tracked",
              description="the 5.4.1 toe/heel passive-ankle gait tracked over four steps by "
                          "QP + constrained/jump LQR in the time-stepping simulator",
              run=run)
