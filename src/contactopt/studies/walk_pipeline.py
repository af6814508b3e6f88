"""walk-pipeline: the main job. Discover a gait and its contact sequence by contact-implicit
optimization (chapter 4), refine it by hybrid DIRCON on that sequence (5.1.2), stabilize
it by constrained/jump LQR and the QP controller (5.2–5.3), execute four steps in the
time-stepping simulator (3.7)–(3.13).

Every stage is checked independently: the discovered and refined plans by recomputed
residuals; both plans by the same integration-error measure
(:mod:`contactopt.pipeline.accuracy`: each interval re-integrated by DOP853 in its own
contact mode); the execution by the touchdowns that happened, the torso height, the
tracking error and the executed cost of transport (mechanical, 5.4.1) against the plan's.

Progress of every stage is shown live on one display (:mod:`contactopt.pipeline.progress`)
and kept as the report's convergence history; Ctrl-C keeps the interrupted solve's last
iterate in the folder (``*_last_iterate``), which the command line marks unfinished.
"""
from __future__ import annotations

import numpy as np

from ..control import cost_of_transport
from ..pipeline.accuracy import cito_interval_errors, dircon_interval_errors
from ..pipeline.discover import DiscoverySettings, discover_gait
from ..pipeline.execute import (ExecuteSettings, execute_walk, planned_touchdowns,
                                touchdowns_completed)
from ..pipeline.gait import gait_spec
from ..pipeline.modes import clean_modes, contact_sequence
from ..pipeline.progress import ProgressBoard, keep_last_iterate
from ..pipeline.refine import RefineSettings, refine_gait
from ..robots import build_model
from ..trajopt.solve import SolveInterrupted
from .contract import Study, StudyRun


# Spring Flamingo's light swing leg needs a fine mesh: at 2 knots per discovered step
# (h up to 0.175 s) the refined swing had a one-interval error of 1.8–13, at h ≤ 0.025 s
# 0.0013; mode durations within [0.8, 1.25] × the discovered ones (measured: 257 IPOPT
# iterations from the discovery, against 1368–1712 with [0.5, 2] and the coarse mesh)
REFINE = {"spring-flamingo": RefineSettings(max_step=0.025, duration_range=(0.8, 1.25))}
# --quick: h ≤ 0.035 s (34 knots) took 228 iterations, 35 s at load 4, ×60 against the
# discovery, and tracks (−1.1 % over two half gaits). The mesh is not monotone in effort:
# h ≤ 0.03 s took 598 iterations to a plan of cost of transport 2.57, h ≤ 0.05 s 1394
QUICK_REFINE = {"spring-flamingo": RefineSettings(max_step=0.035,
                                                  duration_range=(0.8, 1.25))}
# ... and R = 0.1. The flat-foot landings arrive at rest: the mode-end boundary layer of
# the Riccati solution (held over one control period, execute.py) had made the QP chatter
# between ±300 N·m at every touchdown (measured, 4 half gaits: with the layer held,
# R = 0.1 −0.00 % CoT, 7/7 touchdowns; R = 0.3 / 0.5 / 1 fall; without the hold R = 0.1
# falls); resetting the clock at early touchdowns (30 ms window) then costs +9 %
EXECUTE = {"spring-flamingo": dict(r_weight=0.1)}


def run(ctx: StudyRun) -> None:
    robot = ctx.robot or "five-link-biped"
    system = build_model(robot, jit=True)
    spec = gait_spec(system)
    discovery = DiscoverySettings(steps=10)
    refine = (ctx.quick and QUICK_REFINE.get(robot)) or REFINE.get(robot, RefineSettings())
    execute = ExecuteSettings(steps=2 if ctx.quick else 4, **EXECUTE.get(robot, {}))
    ctx.parameters.update(robot=robot, stride_m=spec.stride, discovery=discovery.__dict__,
                          refine=refine.__dict__, execute=execute.__dict__)

    board = ProgressBoard()
    cito, t_cito = _stage(ctx, board, "discovery", lambda progress: discover_gait(
        system, spec, discovery, progress=progress))
    board.end("discovery", cito.status.value)
    cito.save(ctx.out / "discovered")
    ctx.metric("cito_time_s", t_cito)
    ctx.metric("cito_status", cito.status.value)
    cito_worst = max(cito.residuals.values(), default=np.inf)
    ctx.check("discovered_gait_feasible", cito.success and cito_worst <= 1e-6,
              f"status {cito.status.value}, worst recomputed residual {cito_worst:.2e}")
    sequence = contact_sequence(system, cito, spec.feet)
    segments = clean_modes(sequence, cito.h)
    ctx.metric("modes_discovered", len(segments))
    ctx.metric("mode_sequence", [list(s.feet) for s in segments])
    ctx.metric("cito_cost_of_transport",
               cost_of_transport(system, cito.t, cito.q, cito.v, cito.u))

    gait, t_dircon = _stage(ctx, board, "dircon", lambda progress: refine_gait(
        system, spec, cito, segments, refine, progress=progress))
    board.end("dircon", gait.status.value)
    gait.save(ctx.out / "refined")
    ctx.metric("dircon_time_s", t_dircon)
    ctx.metric("dircon_status", gait.status.value)
    # residuals are in the model's units: forces here are ~250 N, so 1e-5 N is 4e-8 relative
    # (the friction cone is posed as μ²λ_N² ≥ λ_T², checked as |λ_T| − μλ_N); the
    # integration error is measured below by the measure both plans share, so the check's
    # own DOP853 re-integration (reported nowhere here) is not run
    check = gait.check(tol=1e-5, integrate=False)
    # feasibility is what the controller needs; IPOPT's optimality status is reported
    ctx.check("refined_gait_feasible", check.passed,
              f"status {gait.status.value}, worst recomputed residual "
              f"{max(check.residuals.values()):.2e}")
    ctx.metric("dircon_max_manifold_violation", check.manifold_violation)
    e_cito = cito_interval_errors(system, cito)
    e_dircon = dircon_interval_errors(system, gait)
    ctx.metric("cito_integration_error", float(np.nanmax(e_cito)))
    ctx.metric("dircon_integration_error", float(np.nanmax(e_dircon)))
    ratio = float(np.nanmax(e_cito) / np.nanmax(e_dircon))
    ctx.metric("integration_error_ratio", ratio)
    ctx.check("refinement_10x_more_accurate", ratio >= 10.0,
              f"max one-interval error: discovered {np.nanmax(e_cito):.3g}, refined "
              f"{np.nanmax(e_dircon):.3g} (×{ratio:.0f})")
    if not ctx.checks["refined_gait_feasible"]:
        ctx.notes.append("the refinement failed: nothing to stabilize; last iterate saved")
        return

    board.begin("execute", f"constrained LQR along {execute.steps} half gaits, then the "
                           f"QP controller in the simulator")
    ex = execute_walk(system, spec, gait, execute)
    board.end("execute", "done", f"LQR {ex.design_time_s:.1f} s, closed loop "
                                 f"{ex.run_time_s:.1f} s")
    ctx.metric("lqr_time_s", ex.design_time_s)
    ctx.metric("execute_time_s", ex.run_time_s)
    ex.closed_loop.save(ctx.out / "executed")
    nominal, res = ex.nominal, ex.closed_loop
    # the controller's clock, reset at early touchdowns, may use up the plan before the
    # simulation's end: the run ends there (no reference left), and everything below is
    # measured on what was executed up to then (cost of transport over its own distance)
    clock = res.stats.get("qp_clock", np.zeros(0))
    ctx.metric("executed_duration_s", float(res.t[-1] - res.t[0]))
    ctx.metric("controller_clock_lead_s",
               float(clock[-1] - res.stats["qp_t"][-1]) if len(clock) else 0.0)
    if ex.stopped_at is not None:
        ctx.notes.append(f"the run ended at t = {ex.stopped_at:.3f} s of the plan's "
                         f"{nominal.duration:.3f} s: the controller's clock, reset at "
                         f"early touchdowns, had reached the plan's end")
    cot_plan = cost_of_transport(system, nominal.t, nominal.q, nominal.v, nominal.u[:-1])
    cot_exec = cost_of_transport(system, res.t, res.sim.q, res.sim.v, res.sim.u)
    ctx.metric("dircon_cost_of_transport", cot_plan)
    ctx.metric("executed_cost_of_transport", cot_exec)
    planned = planned_touchdowns(nominal)
    done = touchdowns_completed(system, spec, ex)
    ctx.metric("touchdowns_planned", planned)
    ctx.metric("steps_completed", done)
    z = system.q_names.index(spec.height)
    pitch = system.q_names.index(spec.pitch)
    err = res.position_error()
    ctx.metric("max_pitch_error_rad", float(np.abs(err[:, pitch]).max()))
    ctx.metric("min_torso_height_m", float(res.sim.q[:, z].min()))
    st = res.qp_solve_times()
    ctx.metric("qp_solve_time_median_s", float(np.median(st)))
    ctx.metric("qp_solve_time_p99_s", float(np.percentile(st, 99)))
    ctx.check("all_touchdowns_happened", done == planned and planned > 0,
              f"{done} of {planned} planned touchdowns")
    ctx.check("torso_stays_up", res.sim.q[:, z].min() > 0.8 * nominal.q[:, z].min(),
              f"lowest torso height {res.sim.q[:, z].min():.3f} m")
    ctx.check("executed_cost_of_transport_within_5_percent",
              abs(cot_exec / cot_plan - 1.0) <= 0.05,
              f"plan {cot_plan:.4f}, executed {cot_exec:.4f}")
    _figures(ctx, system, spec, cito, gait, e_cito, e_dircon, nominal, res)
    ctx.animation(system, res.t[::10], res.sim.q[::10], "executed_walk",
                  "the executed walk in the time-stepping simulator")


def _stage(ctx, board: ProgressBoard, name: str, solve):
    """Run one solver stage with live progress; its convergence history goes to the report,
    and on Ctrl-C its last iterate is saved before the interrupt travels on."""
    try:
        return solve(board.solver_progress(name))
    except SolveInterrupted as stop:
        board.end(name, "interrupted")
        path = keep_last_iterate(ctx.out, f"{name}_last_iterate", stop.last_iterate)
        raw = getattr(stop.last_iterate, "program", stop.last_iterate)
        ctx.notes.append(f"{name} interrupted after {raw.iterations} iterations; its last "
                         f"iterate is in {path.name}")
        raise
    finally:
        ctx.convergence(name, board.history(name))


def _figures(ctx, system, spec, cito, gait, e_cito, e_dircon, nominal, res) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 3.5))
    for j, foot in enumerate(spec.feet):
        on = np.array([foot in s for s in contact_sequence(system, cito, spec.feet)])
        axes[0].fill_between(cito.t[1:], j - 0.4 * on, j + 0.4 * on, step="pre",
                             label="discovered" if j == 0 else None, alpha=0.6)
        for p in gait.pieces:
            if foot in p.active:
                ks = list(p.knots)
                axes[0].plot([gait.t[ks[0]], gait.t[ks[-1]]], [j + 0.45] * 2, "k-", lw=3)
    axes[0].set_yticks(range(len(spec.feet)), spec.feet)
    axes[0].set(xlabel="t [s]", title="contact sequence: discovered (fill), refined (bars)")
    axes[1].semilogy(cito.t[1:], e_cito, "o-", label="contact-implicit (discovered)")
    axes[1].semilogy(gait.t[1:], e_dircon, "s-", label="hybrid DIRCON (refined)")
    axes[1].set(xlabel="t [s]", ylabel="one-interval state error",
                title="integration error of each plan")
    axes[1].legend()
    ctx.figure(fig, "discovery_and_refinement", "the discovered contact sequence and the "
               "integration error of both plans (same measure)")
    fig, axes = plt.subplots(1, system.nq - 2, figsize=(3.2 * (system.nq - 2), 3),
                             sharex=True)
    for ax, i in zip(np.atleast_1d(axes), range(2, system.nq)):
        ax.plot(nominal.t, nominal.q[:, i], "--", color="0.4", label="plan")
        ax.plot(res.t, res.sim.q[:, i], label="executed")
        ax.set(title=system.q_names[i], xlabel="t [s]")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    ctx.figure(fig, "tracking", "pitch and joints: plan (dashed) and executed (cf. Figure 5-4)")


STUDY = Study(name="walk-pipeline",
              description="discover (CITO) → refine (hybrid DIRCON) → stabilize (LQR + QP) "
                          "→ execute: the main job", run=run)
