"""biped3d-halt: the 3D biped stops from mid-swing within half a stride (5.4.3).

The start is the walking gait's state at mid-swing (the middle knot of its left stance,
solved here first by :mod:`contactopt.studies.biped3d_walk`), fixed. Two modes follow:

1. ``swing`` — left foot flat, the right leg thrown forward;
2. ``stop`` — the right foot lands flat (impact (5.10)–(5.11)) and the robot comes to
   rest on the forward foot and the rear (left) toe, as in the thesis's Figure 5-6.

At the last knot the twelve joint rates and accelerations are zero; with the forward foot
flat and sticking that makes the whole state rest (v = 0) and an equilibrium (v̇ = 0)
without adding rows the manifold already implies. The whole motion must take at most the
gait's half-period: half a stride. Cost as for the walk (effort, a small joint-acceleration
penalty, force regularization); the initial guess is the constant start pose with
white-noise inputs.

``--quick`` plans the gait and the halt with φ ≥ 0 also at the collocation points (as
biped3d-walk's ``QUICK_MIDPOINT_GUARDS``; the plan biped3d-tracked executes). Both are
checkpointed in ``<out>/checkpoints`` (:func:`planned_halt`); with ``--resume`` in a
folder holding an earlier run's checkpoints (biped3d-walk's gait, or this study's gait
and halt) they are reloaded instead of solved, and every check is still made here.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..robots import build_model
from ..robots.biped3d import corner_contacts
from ..trajopt.dircon import DirconProblem, Mode
from . import biped3d_walk as walk
from ._dircon import check_integration, load_or_solve, record_check
from .contract import Study, StudyRun

KNOTS = (6, 8)
QUICK_KNOTS = (8, 5)


def halt_modes(knots=KNOTS, max_duration: float = 0.5) -> list[Mode]:
    """The halt's modes: left-foot swing, then a stop with the left toe and right foot down."""
    left_toe = ("left_toe_out", "left_toe_in")
    return [Mode("swing", corner_contacts("left"), knots[0], (0.02, max_duration)),
            Mode("stop", left_toe + corner_contacts("right"), knots[1],
                 (0.05, max_duration))]


def mid_swing(result, mode: int = 0) -> tuple[int, np.ndarray, np.ndarray]:
    """The knot in the middle of ``mode`` of a gait result, and its state."""
    ks = result.pieces[mode].knots
    k = ks[len(ks) // 2]
    return k, result.q[k], result.v[k]


def build_halt(system, q0, v0, max_duration: float, *, knots=KNOTS,
               midpoint_guards: bool = False) -> DirconProblem:
    """The halt program from the walk's mid-swing state (q0, v0): come to rest within
    ``max_duration``; ``midpoint_guards`` as in :func:`biped3d_walk.add_guards`."""
    prob = DirconProblem(system, halt_modes(knots, max_duration), friction="polyhedral",
                         guards=False, step_bounds=(0.005, 0.1), name="biped3d halt")
    p = prob.program
    prob.set_total_duration(0.05, max_duration)
    walk.bound_joints(prob)
    prob.set_initial_state(q0, v0)
    walk.add_guards(prob, {prob.knots(1)[0]: corner_contacts("left")[2:]},
                    midpoints=midpoint_guards)
    last = prob.n_knots - 1
    nv = system.nv
    lo, hi = np.full(nv, -np.inf), np.full(nv, np.inf)
    lo[6:], hi[6:] = 0.0, 0.0
    p.set_bounds("v", lo, hi, knots=last)
    p.set_bounds("vdot", lo, hi, knots=last)
    walk.add_effort_cost(prob)
    return prob


def seed_halt(prob: DirconProblem, q0, rng, noise: float = 1.0) -> None:
    """The constant start pose, white-noise inputs (5.5), forces at body weight."""
    prob.seed(rng, q=q0, noise=noise)
    walk.seed_forces(prob)


def solve_halt(system, gait, rng, *, knots=KNOTS, options=None,
               midpoint_guards: bool = False):
    """The halt from ``gait``'s mid-swing, within its half-period."""
    _, q0, v0 = mid_swing(gait)
    prob = build_halt(system, q0, v0, gait.duration, knots=knots,
                      midpoint_guards=midpoint_guards)
    seed_halt(prob, q0, rng)
    t0, c0 = time.perf_counter(), time.process_time()
    result = prob.solve({"raise_on_failure": False, "max_iter": 3000, **(options or {})})
    return result, (time.perf_counter() - t0, time.process_time() - c0)


def planned_halt(system, gait, seed: int, *, gait_name: str, knots=KNOTS,
                 midpoint_guards: bool = False, checkpoints=None, resume: bool = False):
    """:func:`solve_halt` from ``gait`` (generator seeded with ``seed``), checkpointed as
    :func:`biped3d_walk.planned_gait` is; ``gait_name`` (the gait's checkpoint stem) is
    part of the halt's, since the halt starts from that gait's mid-swing."""
    path = None if checkpoints is None else Path(checkpoints) / (
        walk.checkpoint_name("halt", seed, knots, midpoint_guards) + "_from_" + gait_name)
    return load_or_solve(path, system, lambda: solve_halt(
        system, gait, np.random.default_rng(seed), knots=knots,
        midpoint_guards=midpoint_guards), resume)


def run(ctx: StudyRun) -> None:
    system = build_model("biped3d")
    gait_knots = walk.QUICK_KNOTS if ctx.quick else walk.KNOTS
    knots = QUICK_KNOTS if ctx.quick else KNOTS
    mid = walk.QUICK_MIDPOINT_GUARDS and ctx.quick
    ctx.parameters.update(gait_knots=list(gait_knots), knots_per_mode=list(knots),
                          midpoint_guards=mid,
                          start="the gait's mid-swing knot",
                          end="joint rates and accelerations zero, forward foot flat and "
                          "rear toe down", limit="total duration ≤ the gait's half-period")
    # with --resume, the gait (and the halt) an earlier biped3d run checkpointed in the
    # folder are reloaded instead of solved (biped3d-walk --quick saves this gait)
    gait, gait_wall = walk.planned_gait(system, ctx.seed, knots=gait_knots,
                                        midpoint_guards=mid, checkpoints=ctx.checkpoint_dir,
                                        resume=ctx.resume)
    ctx.metric("gait_loaded", gait_wall is None)    # from the checkpoints, not solved
    ctx.metric("gait_status", gait.status.value)
    ctx.metric("gait_half_period_s", gait.duration)
    ctx.check("gait_solved", gait.success, f"the walking gait: {gait.status.value}")
    _, q0, v0 = mid_swing(gait)
    ctx.metric("start_speed_mps", float(np.linalg.norm(v0[:3])))
    halt, wall = planned_halt(
        system, gait, ctx.seed + 100, knots=knots, midpoint_guards=mid,
        gait_name=walk.checkpoint_name("gait", ctx.seed, gait_knots, mid),
        checkpoints=ctx.checkpoint_dir, resume=ctx.resume)
    wall = walk.solved_times(ctx, halt, wall, "the halt")
    chk = halt.check()
    ctx.metric("halt_status", halt.status.value)
    ctx.metric("halt_duration_s", halt.duration)
    ctx.metric("halt_distance_m", float(halt.q[-1, 0] - halt.q[0, 0]))
    ctx.metric("final_speed_mps", float(np.abs(halt.v[-1]).max()))
    ctx.metric("final_acceleration", float(np.abs(halt.vdot[-1]).max()))
    ctx.metric("cost", halt.objective)
    ctx.metric("solve_wall_time_s", wall[0])
    record_check(ctx, halt, chk, manifold=False)
    ctx.check("halt_solved", halt.success, f"IPOPT status {halt.status.value}")
    ctx.check("within_half_stride", halt.duration <= gait.duration + 1e-9,
              f"halt took {halt.duration:.3f} s, the gait's half-period is "
              f"{gait.duration:.3f} s")
    ctx.check("at_rest", np.abs(halt.v[-1]).max() < 1e-6 and np.abs(halt.vdot[-1]).max()
              < 1e-6, f"final |v|∞ = {np.abs(halt.v[-1]).max():.1e}, |v̇|∞ = "
              f"{np.abs(halt.vdot[-1]).max():.1e}")
    ctx.check("guards", walk.guard_violation(system, halt) < 1e-6,
              f"max penetration of inactive corners and knee limits at knots "
              f"{walk.guard_violation(system, halt):.1e}")
    check_integration(ctx, chk, 1e-1)
    if not halt.success:
        halt.save(ctx.out / "failed_last_iterate")
    halt.save(ctx.out / "halt")
    gait.save(ctx.out / "gait")
    walk._plot(ctx, halt)


STUDY = Study(name="biped3d-halt",
              description="3D biped halting from mid-swing within half a stride (5.4.3)",
              run=run)
