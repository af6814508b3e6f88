"""runner: a periodic running gait of a FastRunner-class runner at ≥ 9 m/s that minimizes
the mechanical cost of transport, and its step and gap variants (thesis 4.2.4).

This module is the study: it runs the stages, checks and reports them (``run``,
:func:`run_variants`, figures, ``STUDY``). The programs live in three modules it imports,
none of which imports it back: :mod:`~contactopt.studies.runner_gait` (the half gait,
stages 1–2), :mod:`~contactopt.studies.runner_variants` (the step and gap strides and
their continuation, stage 3) and :mod:`~contactopt.studies.runner_rejoin` (the strides
brought back onto the gait).

Stages:

1. *initial gait*: a kinematic running half step (left stance over the first part, a
   flight phase, torso at constant height and speed;
   :func:`~contactopt.studies.runner_gait.kinematic_half_step`) tracked
   by the contact-implicit program (4.1)–(4.7): a dynamically consistent gait whose
   contact sequence comes from the guess, on the quick study's grid (``INITIAL_GRID``)
   in both runs;
2. *optimized gait*: the same program minimizing the mechanical cost of transport (4.22)
   of the two hip motors (the clutch channels are springs, not motors), with the
   backward-Euler contact work charged like actuator work as in ``flamingo-walk``,
   warm started from stage 1;
3. *variants*: one full stride onto a 0.2 m step, one down a 0.2 m step and one across a
   0.3 m gap, each from the optimized gait's first state, reached by a continuation over
   the change (:func:`continue_variant`, :func:`continue_gap`), then brought back onto
   the gait (:func:`rejoin_gait`; ``*_rejoins_gait``); a variant succeeds when its answer
   at the full change is strictly feasible (:func:`strictly_feasible`).

Checks are independent of the solver: residuals recomputed from the model, inputs
re-simulated by the implicit time-stepping step, clutch conditions, symmetry and speed
read off the answer, the cost of transport recomputed.
"""
from __future__ import annotations

import numpy as np

from ..robots.runner import motor_columns, runner
from ..trajopt import Relaxation, Status
from ..trajopt.clutch import clutch_residuals, clutch_state
from ..trajopt.costs import cost_of_transport, symmetry_map
from ..trajopt.solve import IPOPT_WARM
from ..trajopt.trajectory import worst_check_metrics
from .contract import Study, StudyRun
from .flamingo_walk import check_cost_of_transport, discretization_energy, \
    vertical_impulse_ratio
from .runner_gait import (GUESSES, MAX_SPEED_FACTOR, SWAP, active_modes,
                          clutch_cycle_residual, cycle_modes, solve_efficient,
                          solve_initial, touching_modes)
from .runner_rejoin import REJOIN_TOL, end_state_gap, rejoin_gait
from .runner_variants import (CONTINUATION, GAP_BUILD, GAP_WIDTH, RESIM_TOL, VARIANT_BUILD,
                              continue_gap, continue_variant, strictly_feasible,
                              variant_terrain)


def run_variants(ctx, system, best, n_steps, speed, duration, variant, continuation,
                 reports, rejoin=None) -> tuple[int, float]:
    """The step up, step down and gap strides of ``run`` from the optimized gait
    ``best``: the continuation over the terrain change (:func:`continue_variant`, the
    stride's end free, ``VARIANT_BUILD``), then back onto the gait (:func:`rejoin_gait`:
    two strides ending on the gait's whole state, checked as ``*_rejoins_gait``; when it
    fails the one-stride answer is reported, with ``*_end_state_gap``), checks, metrics
    (``*_success``: the full change strictly feasible, whether or not it rejoins;
    ``rejoin``: the options of :func:`rejoin_gait`, ``variant``'s if None),
    figures; their CheckReports go into ``reports``. Returns (iterations, solve time
    in s)."""
    iterations, solve_time = 0, 0.0
    motors = motor_columns(system)
    for kind in ("up", "down", "gap"):
        if kind == "gap":
            good, done, last, log, _ = continue_gap(
                n_steps, speed, duration, best, variant, continuation=continuation,
                **VARIANT_BUILD, **GAP_BUILD)
        else:
            good, done, last, log = continue_variant(
                kind, n_steps, speed, duration, best, variant, continuation=continuation,
                **VARIANT_BUILD)
        end = VARIANT_BUILD["end"]
        if done == 1.0:         # then back onto the gait
            ok, two, one, rlog = rejoin_gait(
                kind, n_steps, speed, duration, best, rejoin or variant, last,
                **VARIANT_BUILD, **(GAP_BUILD if kind == "gap" else {}))
            log += rlog
            ctx.metric(f"{kind}_free_end_state_gap", end_state_gap(best, good, kind)[0])
            if one is not last:     # the fallback's penalized stride
                ctx.metric(f"{kind}_penalized_end_state_gap",
                           end_state_gap(best, one[0], kind)[0])
            end = "gait state" if ok else ("free (penalized)" if one is not last else "free")
            last = two if ok else one
            good = last[0]
        for entry in log:
            iterations, solve_time = iterations + entry[2], solve_time + entry[4]
        ctx.metric(f"{kind}_continuation", _log_metric(log))
        ctx.metric(f"{kind}_fraction_reached", done)
        # the answer, or the failed attempt, checked against the program it solves (the
        # last attempt is the answer when the full change was reached)
        res, cl, vsys, vprob = last
        assert done < 1.0 or res is good
        res.save(ctx.out / f"runner_{kind}")
        if good is not None and done < 1.0:
            good.save(ctx.out / f"runner_{kind}_partial")
        _, (dx, dz) = variant_terrain(kind, system, best, done)
        ctx.metric(f"{kind}_change_reached_m", abs(dz) if kind != "gap" else done * GAP_WIDTH)
        ctx.metric(f"{kind}_end", end)
        feasible, num = strictly_feasible(vprob, res, cl)
        reports[kind] = num["report"]
        ctx.metric(f"{kind}_status", res.status.value)
        full = ctx.check(f"variant {kind}: the full change reached, strictly feasible "
                         "(every program group, dynamics, complementarity and clutch "
                         "≤ 1e-6 recomputed; re-simulated < 1e-4)", done == 1.0 and feasible,
                         f"fraction {done:g}; solver {res.status.value}; worst group "
                         f"{num['program_worst']:.1e} ({num['program_worst_group']}), dynamics "
                         f"{num['dynamics']:.1e}, complementarity {num['complementarity']:.1e}, "
                         f"clutch {num['clutch']:.1e}, re-simulation {num['resim']}")
        _, (dx, dz) = variant_terrain(kind, system, best)
        start_gap = np.max(np.abs(np.r_[res.q[0] - best.q[0], res.v[0] - best.v[0]]))
        end_gap, pose_gap, rate_gap = end_state_gap(best, res, kind)
        ctx.metric(f"{kind}_end_state_gap", end_gap)
        ctx.metric(f"{kind}_end_pose_gap", pose_gap)
        ctx.metric(f"{kind}_end_rate_gap", rate_gap)
        travel = res.q[-1, 0] - res.q[0, 0]
        strides = res.N // (2 * best.N)
        ctx.metric(f"{kind}_strides", strides)
        starts = ctx.check(f"variant {kind}: starts on the gait; travel ≥ the gait's "
                           f"{strides} stride(s) + {dx:g} m", start_gap < 1e-6
                           and travel >= 2 * strides * (best.q[-1, 0] - best.q[0, 0]) + dx
                           - 1e-6, f"max state gap {start_gap:.1e}, travel {travel:.3f} m")
        fast = ctx.check(f"variant {kind}: speed ≥ {speed} m/s", travel / np.sum(res.h)
                         >= speed - 1e-6, f"{travel / np.sum(res.h):.3f} m/s")
        ctx.metric(f"{kind}_success", bool(full and starts and fast))
        rejoins = ctx.check(f"variant {kind}: ends on the gait's whole state (but x; z with "
                            f"the ground) within {REJOIN_TOL:g}, recomputed", end_gap
                            <= REJOIN_TOL, f"end {end}; max |state − gait's| {end_gap:.1e} "
                            f"(pose {pose_gap:.1e}, rates {rate_gap:.1e})")
        ctx.metric(f"{kind}_rejoins_gait", bool(full and starts and fast and rejoins))
        ctx.metric(f"{kind}_speed_mps", travel / np.sum(res.h))
        ctx.metric(f"{kind}_cost_of_transport",
                   cost_of_transport(vsys, res, "torso_x", motors))
        ctx.figure(_frames_figure(vsys, res, f"variant {kind}"), f"runner_{kind}_frames",
                   f"Variant {kind}: the stride over the changed terrain (Figures 4-8, 4-9).")
    return iterations, solve_time


def _modes_figure(system, initial, best):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=False)
    names = [c.name.replace("limit:", "") for c in system.contacts]
    for ax, r, title in ((axes[0], initial, "initial gait"), (axes[1], best, "optimized gait")):
        pat = r.lambda_n > 1e-6
        ax.imshow(pat.T, aspect="auto", interpolation="nearest", cmap="Greys",
                  extent=(r.t[0], r.t[-1], len(names) - 0.5, -0.5))
        ax.set_yticks(range(len(names)), names, fontsize=6)
        ax.set(xlabel="t [s]", title=f"{title}: {len(set(active_modes(r)))} distinct modes in the "
                                     f"half gait, {len(cycle_modes(active_modes(r)))} in "
                                     "the cycle (black: row carries force)")
    fig.tight_layout()
    return fig


def _frames_figure(system, result, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..viz.model_plot import draw_model

    fig, ax = plt.subplots(figsize=(12, 3.4))
    for k in range(0, result.N + 1, max(1, result.N // 8)):
        draw_model(system, result.q[k], ax=ax, show_contacts=False)
    ax.set_aspect("equal")
    x = result.q[:, 0]
    ax.set(title=title, xlabel="x [m]", ylabel="z [m]", xlim=(x.min() - 1.0, x.max() + 1.0),
           ylim=(-0.4, 1.6))
    fig.tight_layout()
    return fig


def _check_result(ctx, system, label, result, clutches, report):
    solved = result.success and report.passed
    ctx.check(f"{label}: solved, residuals ≤ 1e-6 (recomputed)", solved,
              f"status {result.status.value}; dynamics "
              f"{report.dynamics_residual:.1e}, complementarity "
              f"{report.complementarity_residual:.1e}")
    resim = report.resim_max_state_error is not None and \
        report.resim_max_state_error < RESIM_TOL
    ctx.check(f"{label}: re-simulated steps reproduce the states", resim,
              report.resim_note)
    worst = max(max(clutch_residuals(c, result).values()) for c in clutches)
    ctx.check(f"{label}: clutch (4.25)-(4.26) and spring torque hold (recomputed)",
              worst <= 1e-6, f"worst {worst:.1e}")
    return solved and resim and worst <= 1e-6


def _log_metric(log) -> list:
    return [f"{f if isinstance(f, str) else format(f, 'g')}: {st}, {it} it, "
            f"{'feasible' if ok else 'infeasible'}, {t:.0f} s"
            for f, st, it, ok, t in log]


# knots and half-period bounds of the initial gait, the quick study's grid in both runs
INITIAL_GRID = (10, (0.18, 0.26))
QUICK_REJOIN_MAX_ITER = 100


def run(ctx: StudyRun) -> None:
    speed, stance = 9.0, 0.45
    n_steps, duration = INITIAL_GRID if ctx.quick else (16, (0.16, 0.30))
    ctx.parameters.update(n_steps=n_steps, min_speed_mps=speed, duration_bounds_s=duration,
                          max_speed_mps=MAX_SPEED_FACTOR * speed, initial_grid=INITIAL_GRID,
                          model="FastRunner-class runner built here (no public model)")
    system = runner()
    # the cold start relaxes from ε = 1 (clutches free to switch, test_clutch.py); warm
    # starts from a strictly feasible gait need only a short schedule (measured: the full
    # one took > 13 min for the cost-of-transport stage, ε = 1e-3 → 0 about 35 s)
    cold = {"raise_on_failure": False, "progress": not ctx.quick,
            "strategy": Relaxation(schedule=(1.0, 0.1, 1e-2, 1e-4, 0.0))}
    warm = {**cold, "strategy": Relaxation(schedule=(1e-3, 0.0)), "max_iter": 1500}
    polish = {**warm, "strategy": Relaxation(schedule=(1e-6, 0.0))}
    # the variants: from a strictly feasible warm start (IPOPT's warm-start settings, or
    # its bound push breaks complementarity), ε = 1e-6 then 0 (measured: from 1e-3 or
    # 1e-4 the relaxed stage drifts to natural residuals 1e-2, see docs/trajopt.md)
    variant = {**warm, "strategy": Relaxation(schedule=(1e-6, 0.0)), "max_iter": 300,
               "plugin_options": dict(IPOPT_WARM)}
    continuation = CONTINUATION
    # the rolling-foot force guess first, the even one if its initial gait fails (measured:
    # quick, rolling 9 modes and cost of transport 0.79 against even 5 and 1.72; at N = 16
    # the rolling initial gait is infeasible after 2848 iterations, the even one solves).
    # The initial gait is always solved on the quick grid (INITIAL_GRID) and the
    # cost-of-transport stage resamples it (measured, N = 16 from the quick rolling gait:
    # solved in 1571 iterations, 11 modes and cost of transport 0.520, against 5 and
    # 0.639 from the even N = 16 initial gait)
    iterations, solve_time = 0, 0.0
    for forces in GUESSES:
        initial, clutches, _ = solve_initial(system, INITIAL_GRID[0], speed, INITIAL_GRID[1],
                                             stance, cold, forces=forces)
        iterations += initial.program.iterations
        solve_time += initial.program.solve_time_s
        if initial.success:
            break
    ctx.metric("initial_force_guess", forces)
    best, clutches2 = solve_efficient(system, n_steps, speed, duration, initial, warm)
    if best.status is not Status.SOLVED:
        # feasible but uncertified (IPOPT's restoration failed at ε = 0): its power slacks
        # need not be tight, so solve once more from it (measured, quick: Restoration_Failed
        # with the slack form off the recomputed cost; from it, 588 iterations, solved)
        iterations += best.program.iterations
        solve_time += best.program.solve_time_s
        best, clutches2 = solve_efficient(system, n_steps, speed, duration, best, polish)
    ctx.metric("optimized_gait_status", best.status.value)
    initial.save(ctx.out / "runner_initial")
    best.save(ctx.out / "runner_min_cot")
    reports = {"initial gait": initial.check(), "optimized gait": best.check()}
    S = symmetry_map(system, SWAP)
    for (label, r), cl in zip((("initial gait", initial), ("optimized gait", best)),
                              (clutches, clutches2)):
        _check_result(ctx, system, label, r, cl, reports[label])
        gap = np.r_[r.q[-1] - S @ r.q[0], r.v[-1] - S @ r.v[0]]
        gap[0] = 0.0
        ctx.check(f"{label}: half-gait symmetry (4.23) holds", np.max(np.abs(gap)) < 1e-6,
                  f"max gap {np.max(np.abs(gap)):.1e}")
        v = (r.q[-1, 0] - r.q[0, 0]) / np.sum(r.h)
        ctx.check(f"{label}: speed ≥ {speed} m/s (stride / period)", v >= speed - 1e-6,
                  f"{v:.3f} m/s")
        cyc = clutch_cycle_residual(cl, r)
        ctx.check(f"{label}: clutches switch only at neutral across the cycle boundary "
                  "(4.26, recomputed)", cyc <= 1e-6, f"|Δc·l| {cyc:.1e}")
    motors = motor_columns(system)
    cot0, cot = check_cost_of_transport(ctx, system, initial, best, "the initial gait", motors)
    modes0, modes = active_modes(initial), active_modes(best)
    ctx.metric("speed_mps", (best.q[-1, 0] - best.q[0, 0]) / np.sum(best.h))
    ctx.metric("stride_m", 2 * (best.q[-1, 0] - best.q[0, 0]))
    ctx.metric("period_s", 2 * float(np.sum(best.h)))
    # counted from the solution's normal forces and limit forces (λ_N > 1e-6), over the
    # whole cycle (the half gait and its mirror image, 4.23); cross-checked by distances
    ctx.metric("distinct_modes_visited", len(cycle_modes(modes)))
    ctx.metric("half_gait_distinct_modes", len(set(modes)))
    ctx.metric("distinct_modes_by_distance", len(cycle_modes(touching_modes(system, best))))
    ctx.metric("initial_distinct_modes_visited", len(cycle_modes(modes0)))
    ctx.metric("modes_shared_with_initial", len(cycle_modes(modes) & cycle_modes(modes0)))
    ctx.metric("mode_steps_differing_from_initial",
               int(sum(a != b for a, b in zip(modes0, modes))))
    ctx.metric("possible_modes", 2 ** system.n_contacts)
    ctx.metric("contact_positive_work_cost",
               best.program.costs.get("cost_of_transport:contact_work", 0.0))
    # the integration error of (4.2) on the gait (chapter 5's motivation): the energy the
    # steps remove or add on their own, and the share of the weight the ground carries
    for label, r in (("", best), ("initial_", initial)):
        ctx.metric(f"{label}discretization_energy_J", discretization_energy(system, r))
        ctx.metric(f"{label}vertical_impulse_ratio", vertical_impulse_ratio(system, r))
    ctx.metric("clutch_engaged_steps", {c.joint: int(np.sum(clutch_state(c, best) > 0.5))
                                        for c in clutches2})
    iterations += best.program.iterations
    solve_time += best.program.solve_time_s
    # --quick caps the rejoin's two strides at QUICK_REJOIN_MAX_ITER iterations: it only
    # has to be strictly feasible, which the quick strides are well before 300 (measured,
    # load 1-3: down and gap stop at the cap of 100 with end gaps 1.2e-12, as at 300, in
    # 6-16 s of solve instead of 43-54 s; up solves in 62)
    rejoin = {**variant, "max_iter": QUICK_REJOIN_MAX_ITER} if ctx.quick else variant
    it, secs = run_variants(ctx, system, best, n_steps, speed, duration, variant,
                            continuation, reports, rejoin)
    iterations, solve_time = iterations + it, solve_time + secs
    for name, value in worst_check_metrics(reports.values()).items():
        ctx.metric(name, value)
    gait_reports = [reports["initial gait"], reports["optimized gait"]]
    for name, value in worst_check_metrics(gait_reports).items():
        ctx.metric(f"gait_{name}", value)     # the two periodic gaits without the variants
    ctx.metric("iterations", iterations)
    ctx.metric("solve_time_s", solve_time)
    ctx.figure(_frames_figure(system, best, "optimized half gait"), "runner_frames",
               "Motion frames of the optimized half gait (cf. Figure 4-6).")
    ctx.figure(_modes_figure(system, initial, best), "runner_modes",
               "Active contacts and joint limits per step, initial vs optimized (Figure 4-7).")
    ctx.animation(system, best.t, best.q, "runner_gait", "The optimized half gait.")
    ctx.notes.append("FastRunner-class model built here (no public model); the four-bar "
                     "legs are serial chains. Thesis: over 20 mph, 15 of over 4 million "
                     "modes visited.")


STUDY = Study(name="runner",
              description="FastRunner-class runner: periodic gait at ≥ 9 m/s minimizing "
                          "cost of transport, step and gap variants (4.2.4)",
              run=run)
