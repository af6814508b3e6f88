"""runner_variants: the ``runner`` study's step and gap strides (thesis 4.2.4, Figures
4-8 and 4-9), stage 3 of :mod:`contactopt.studies.runner`.

One full stride (two half gaits) onto a 0.2 m step, one down a 0.2 m step and one across
a 0.3 m gap under the nominal foothold (solid ground
:class:`~contactopt.robots.runner.SolidGround`, :func:`variant_terrain`), reached by a
continuation over the step height (:func:`continue_variant`, each step first keeping the
previous stride's modes; the gap by lengthening the stride first, then opening the gap,
:func:`continue_gap`), each starting exactly at the optimized gait's first state,
covering at least one stride (the gap 0.4 m more) at ≥ 9 m/s, its final state free
(``VARIANT_BUILD``), warm started from the optimized gait and its mirror image and
staying near it (:func:`build_variant`, :func:`solve_variant`). On flat ground that guess
is an exact solution (each half's own (4.20) pairs, ``pair_segment``; the (4.26) slacks
set, :func:`~contactopt.studies.runner_gait.set_clutch_guess`). A variant succeeds when
its answer at the full change is strictly feasible (:func:`strictly_feasible`: every
group of its program recomputed ≤ 1e-6, whatever IPOPT's status, and re-simulated).
The stride is then brought back onto the gait by
:func:`~contactopt.studies.runner_rejoin.rejoin_gait`.

Why a module of its own: the stride program builds on the gait's
(:func:`~contactopt.studies.runner_gait.gait_problem`) and imports only
:mod:`~contactopt.studies.runner_gait`; the rejoin and the study import it, never the
reverse.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..robots.runner import SolidGround, motor_columns, runner
from ..trajopt import Relaxation
from ..trajopt.clutch import clutch_residuals, clutch_state
from ..trajopt.costs import add_cost_of_transport, symmetry_map
from ..trajopt.solve import IPOPT_WARM
from .runner_gait import (MAX_SPEED_FACTOR, MIRROR_ROWS, SIDES, SWAP, add_tracking,
                          gait_problem, set_clutch_guess)

STEP_HEIGHT, GAP_WIDTH, GAP_STRETCH = 0.2, 0.3, 0.4     # m (chosen here; thesis 20 cm)
GAP_MARGIN = 0.02       # m, the gap's near edge behind the nominal foothold (chosen here)


def toe_tips_x(system, q) -> np.ndarray:
    """World x of the six toe tips at q."""
    p, R = system.body_poses(q)
    names = [b.name for b in system.tree.bodies]
    return np.array([(p[names.index(c.constraint.body)]
                      + R[names.index(c.constraint.body)] @ c.constraint.point)[0]
                     for c in system.contacts[:6]])


def _mirror(system, gait) -> dict:
    """The gait's second half: the first half with legs swapped (4.23), moved forward by
    its travel; blocks of N steps as for a warm start."""
    S = symmetry_map(system, SWAP)
    travel = gait.q[-1, 0] - gait.q[0, 0]
    q = gait.q @ S.T
    q[:, 0] += travel
    rows = MIRROR_ROWS
    assert system.n_contacts == rows.size
    cols = [system.actuator_names.index(n.replace("left", "@").replace("right", "left")
                                        .replace("@", "right"))
            for n in system.actuator_names]
    d = np.r_[6:12, 0:6]                         # λ_D of the toes (2 per contact)
    return {"q": q, "v": gait.v @ S.T, "u": gait.u[:, cols],
            "lambda_n": gait.lambda_n[:, rows], "lambda_d": gait.lambda_d[:, d],
            "gamma": gait.gamma[:, np.r_[3:6, 0:3]], "lambda_eq": gait.lambda_eq,
            "h": gait.h[:, None]}


def stance_steps(lam) -> np.ndarray:
    """The steps (0-based rows of λ) of a half gait's stance: the first run of steps in
    which a toe carries force (a later lone touch, such as the swing foot's toe brushing
    the ground, is not a stance)."""
    on = np.flatnonzero(np.any(np.asarray(lam)[:, :6] > 1e-6, axis=1))
    if not on.size:
        return on
    end = np.flatnonzero(np.diff(on) > 1)
    return on[: end[0] + 1] if end.size else on


def variant_terrain(kind: str, system, gait, fraction: float = 1.0, gap_width=None,
                    gap_stretch=None):
    """Solid ground for a variant over one full stride, and the final state's shift.

    ``up``/``down``: a step of ±0.2 m whose edge lies midway between the last toe that
    carries force on the old ground in the first half (stance or a later touch) and the
    first toe of the second stance (right, on the new ground); the stride's final state
    is raised/lowered with the ground. ``gap``: a gap whose near edge lies
    ``GAP_MARGIN`` behind the second stance's rearmost loaded toe and which opens
    forward to ``GAP_WIDTH``: the nominal footholds fall into it, so the foot must land
    on its far side and the stride lengthen (Figure 4-9); the final state moves at least
    ``GAP_STRETCH`` forward. ``fraction`` scales the step height, the gap and the stretch
    (the continuation of :func:`continue_variant`); ``gap_width``/``gap_stretch``, when
    given, hold the gap's width or its stretch at that fraction instead (the two phases of
    :func:`continue_gap`). The ground is
    :class:`~contactopt.robots.runner.SolidGround`: its φ is continuous across the riser
    and the gap's walls."""
    far = 100.0
    second = _mirror(system, gait)

    def loaded_x(q, lam, steps):
        xs = [toe_tips_x(system, q[k + 1])[lam[k, :6] > 1e-6] for k in steps]
        xs = [x for x in xs if x.size]
        return np.concatenate(xs) if xs else np.array([q[0, 0]])

    land = loaded_x(second["q"], second["lambda_n"], stance_steps(second["lambda_n"]))
    if kind in ("up", "down"):
        first = loaded_x(gait.q, gait.lambda_n, range(gait.N))
        edge = 0.5 * (first.max() + land.min())
        dz = fraction * (STEP_HEIGHT if kind == "up" else -STEP_HEIGHT)
        return SolidGround(((-far, edge, 0.0), (edge, far, dz))), (0.0, dz)
    near = land.min() - GAP_MARGIN
    width = fraction if gap_width is None else gap_width
    stretch = fraction if gap_stretch is None else gap_stretch
    return (SolidGround(((-far, near, 0.0), (near + width * GAP_WIDTH, far, 0.0))),
            (stretch * GAP_STRETCH, 0.0))


def _predict(kind, gait, start, done, fraction, **gap) -> np.ndarray:
    """The continuation's predictor: ``start``'s poses (an answer at fraction ``done`` of
    the change) moved by the change from ``done`` to ``fraction``: unchanged through the
    last knot whose loaded toes stand on the old ground (before the step's edge or the
    gap), fully moved from the first knot whose loaded toes stand beyond it, linearly in
    between (without it a ¼ step down leaves the previous second stance 5 cm above the
    new ground, a step up 5 cm inside it)."""
    q = np.array(start.q, float)
    if done is None or done == fraction:
        return q
    _, (dx, dz) = variant_terrain(kind, gait.system, gait, fraction, **gap)
    ground, (dx0, dz0) = variant_terrain(kind, gait.system, gait, done, **gap)
    (_, near, _), (far, _, _) = ground.blocks
    old, new = [], []
    for k in range(1, start.N + 1):
        x = toe_tips_x(gait.system, q[k])[start.lambda_n[k - 1, :6] > 1e-6]
        if x.size and x.max() <= near + 1e-9:
            old.append(k)
        elif x.size and x.min() >= far - 1e-9:
            new.append(k)
    k_old = max([k for k in old if not new or k < min(new)], default=0)
    k_new = min(new, default=start.N)
    ramp = _ramp(k_old, k_new, start.N)
    q[:, 0] += (dx - dx0) * ramp
    q[:, 1] += (dz - dz0) * ramp
    return q


def _ramp(start: int, end: int, n_knots: int) -> np.ndarray:
    """0 up to knot ``start``, rising linearly to 1 at knot ``end``, 1 after: how the
    variants' guess moves onto the changed ground."""
    return np.clip((np.arange(n_knots + 1) - start) / max(end - start, 1), 0.0, 1.0)


def solve_variant(kind, n_steps, speed, duration, gait, options, fraction=1.0, start=None,
                  objective="track", **build):
    """Build (:func:`build_variant`, keywords ``build``) and solve one variant stride:
    (result, clutches, system, problem)."""
    prob, clutches, system = build_variant(kind, n_steps, speed, duration, gait, fraction,
                                           start, objective, **build)
    return prob.solve(options), clutches, system, prob


# the largest state error of the re-simulated steps a checked answer may show
RESIM_TOL = 1e-4


def strictly_feasible(prob, result, clutches, tol: float = 1e-6) -> tuple[bool, dict]:
    """Whether ``result`` satisfies every constraint of ``prob`` within ``tol``, whatever
    the solver's status: each group recomputed from the program's own expressions
    (``ProgramResult.check``, no solver), the model's dynamics and complementarity residuals
    recomputed with NumPy (``check()``), the re-simulated steps within ``RESIM_TOL``, and the
    clutch conditions (4.25)–(4.26) and torque recomputed. The slacks of (4.26) are
    first set to their tight values |l(q_{k+1})|, |c_{k+1} − c_k| (any feasible slacks
    certify the same (4.26); IPOPT may leave them loose). Returns (ok, the numbers)."""
    values = dict(result.program.values)
    for c in clutches:
        cs = clutch_state(c, result)
        values[f"{c.block}_switch"] = np.c_[np.abs(c.deflection(result.q[2:])),
                                            np.abs(np.diff(cs))]
    ok_prog, res = dataclasses.replace(result.program, values=values).check(prob.program, tol)
    rep = result.check()
    clutch = max(max(clutch_residuals(c, result).values()) for c in clutches)
    resim = rep.resim_max_state_error
    numbers = {"program_worst": max(res.values()), "program_worst_group": max(res, key=res.get),
               "dynamics": rep.dynamics_residual, "complementarity": rep.complementarity_residual,
               "resim": resim, "clutch": clutch, "report": rep}
    ok = (ok_prog and rep.passed and clutch <= tol and resim is not None
          and resim < RESIM_TOL)
    return bool(ok), numbers


# the variants track their guess, so the speed cap that keeps (4.22) bounded is not
# needed; the step range is wider than the gait's (chosen here). The terrain change is
# continued with the stride's end free (measured, quick, from the same gait: with the
# gait's final state fixed the step down stalled at 5 cm, ⅜ failing after 1800
# iterations; free, all three reach it in 4 solves of ≤ 54 iterations each, the quick
# study's variants ≤ 4 s per solve). Moving the end from there onto the gait's state
# (``continue_variant(over="end")``) failed down to 1/16 of the way (docs/trajopt.md)
VARIANT_BUILD = {"max_speed_factor": None, "step_range": (0.3, 2.5), "end": "free"}

# the variants' continuation over the terrain change (chosen here, measured in
# docs/trajopt.md): first step, smallest step after halvings, most solves (quick gap:
# 10 solves reached 0.75 of the change, 885 s)
CONTINUATION = (0.25, 1 / 16, 16)


# the gap's two phases (:func:`continue_gap`): the stride's torso x tracked (weight 1) to
# the guess moved forward by twice the stretch (the stride-length row stays + 0.4 m), so
# the landing clears the gap before it opens (measured, default gait N = 16: with the
# stretch alone the last flight steps absorbed it and the foothold moved 4 cm; tracked
# with lead 1, 21 cm, short of the gap's far edge; with lead 2, 35 cm, beyond it: the gap
# then opened in one solve, 5 solves, 98 s; widening the gap with the stretch, as up and
# down do, failed at 1/4 and 1/8 of it, docs/trajopt.md)
GAP_BUILD = {"track_x": 1.0, "lead": 2.0}


def polish_options(options) -> dict:
    """The polish of an unconverged stride: warm started (IPOPT's warm-start settings),
    ε = 1e-8 and then the tightened ε = 0 NLP on the branch that stage identified
    (measured, quick gap at 1/8: from a stride off by 4e-5 in momentum, 300 + 26
    iterations to residuals 8e-12)."""
    options = dict(options)
    return {**options, "strategy": Relaxation(schedule=(1e-8, 0.0)),
            "plugin_options": {**options.get("plugin_options", {}), **IPOPT_WARM}}


def keep_modes_options(options) -> dict:
    """The first try of each continuation step: the tightened NLP on the warm start's
    branch (``Relaxation(schedule=(0,), tighten_guess=True)``: of each complementarity
    pair the side that is smaller at the predicted start fixed at 0), i.e. the previous
    stride's contact, limit and clutch modes kept, a smooth NLP with the constraint
    qualifications α_i β_i ≤ ε lacks."""
    return {**options, "strategy": Relaxation(schedule=(0.0,), tighten_guess=True)}


def continue_variant(kind, n_steps, speed, duration, gait, options, *,
                     continuation=CONTINUATION, resume=None, keep_modes=True, over="terrain",
                     **build):
    """Reach the full change of ``kind`` by continuation: solve at a fraction of it,
    warm started from the last strictly feasible stride (:func:`strictly_feasible`);
    after a failure halve the step, after a success double it (at most the first).
    Each step first keeps the warm start's modes (:func:`keep_modes_options`, with
    ``keep_modes``), then relaxes (``options``); an attempt that is still not strictly
    feasible is polished once (:func:`polish_options`, objective ``"stay"``) before it
    counts as failed. ``over``: ``"terrain"`` moves the step height or gap width (the
    final state as ``build`` says); ``"end"`` keeps the full terrain change and moves the
    final state from that of ``resume``'s answer (a free-end stride) to the gait's
    (``build_variant(end=s)``). ``resume``: (fraction, result) to go on from (required
    for ``"end"``). Returns (last strictly feasible result or None, the fraction it
    reached, the final attempt's (result, clutches, system, problem), a log of
    (fraction, status, iterations, feasible, solve time in s))."""
    if over not in ("terrain", "end") or (over == "end" and resume is None):
        raise ModelError(f"continue_variant: over must be 'terrain' or 'end' (with resume), "
                         f"got {over!r}")
    first, smallest, most = continuation
    done, good = resume if resume is not None else (0.0, None)
    if over == "end":
        done, end_from = 0.0, (good.q[-1].copy(), good.v[-1].copy())

    def at(f, start_fraction):
        if over == "terrain":
            return {**build, "fraction": f, "start_fraction": start_fraction}
        return {**build, "fraction": 1.0, "start_fraction": 1.0, "end": f,
                "end_from": end_from}

    step, log, last = first, [], None
    while done < 1.0 and len(log) < most:
        f = min(1.0, done + step)
        iters, secs, ok = 0, 0.0, False
        tries = [keep_modes_options(options)] if keep_modes else []
        for opts in tries + [options]:
            last = solve_variant(kind, n_steps, speed, duration, gait, opts, start=good,
                                 **at(f, done))
            ok, _ = strictly_feasible(last[3], last[0], last[1])
            iters += last[0].program.iterations
            secs += last[0].program.solve_time_s
            if ok:
                break
        if not ok:      # polish: stay near the attempt, tighten on its branch
            last = solve_variant(kind, n_steps, speed, duration, gait, polish_options(options),
                                 start=last[0], objective="stay", **at(f, None))
            ok, _ = strictly_feasible(last[3], last[0], last[1])
            iters += last[0].program.iterations
            secs += last[0].program.solve_time_s
        log.append((round(f, 4), last[0].status.value, iters, ok, secs))
        if ok:
            done, good = f, last[0]
            step = min(first, 2 * step)
        else:
            step *= 0.5
            if step < smallest:
                break
    return good, done, last, log


def continue_gap(n_steps, speed, duration, gait, options, *, continuation=CONTINUATION,
                 **build):
    """The gap in two phases (a :func:`continue_variant` each): first the stride
    lengthens by ``GAP_STRETCH`` on unbroken ground (``gap_width=0``: the landing moves
    forward with the modes kept), then the gap opens under the old foothold, first in one
    step (``gap_stretch=1``). Returns what :func:`continue_variant` does for the second
    phase (its fraction is the gap's width; 0 with the answer of the first if that
    phase did not finish), the two logs joined (the first's fractions as
    ``"stretch f"``), and the build keywords of the program last solved."""
    first, smallest, most = continuation
    good, done, last, log = continue_variant("gap", n_steps, speed, duration, gait, options,
                                             continuation=continuation, gap_width=0.0,
                                             **build)
    log = [(f"stretch {e[0]:g}",) + tuple(e[1:]) for e in log]
    if done < 1.0:
        return None, 0.0, last, log, {**build, "gap_width": 0.0}
    good2, done2, last2, log2 = continue_variant(
        "gap", n_steps, speed, duration, gait, options, continuation=(1.0, smallest, most),
        resume=(0.0, good), gap_stretch=1.0, **build)
    return good2, done2, last2, log + log2, {**build, "gap_stretch": 1.0}


# subsets of the final state a variant may be held to (``build_variant(end_rows=)``):
# ``state`` every row but the torso's x (the thesis's strides end on the gait);
# ``pose`` the configuration only, all rates free; ``actuated`` the configuration and
# the rates of the torso and the hips (the motors), the passive knees' and toes' free
END_ROWS = ("state", "pose", "actuated")


def end_state_rows(system, end_rows: str) -> tuple[np.ndarray, np.ndarray]:
    """The q rows and v rows of a variant's final state that ``end_rows`` fixes."""
    if end_rows not in END_ROWS:
        raise ModelError(f"end_rows must be one of {END_ROWS}, got {end_rows!r}")
    q = np.arange(1, system.nq)
    if end_rows == "state":
        return q, np.arange(system.nv)
    if end_rows == "pose":
        return q, np.arange(0)
    names = ("torso_x", "torso_z", "torso_pitch") + tuple(f"{s}_hip" for s in SIDES)
    return q, np.array([system.v_names.index(n) for n in names])


def gait_strides(gait, strides: int = 1, shift=None) -> dict:
    """``strides`` strides of the periodic gait (the half gait, then its mirror image by
    (4.23), repeated) as warm-start blocks (q, v on the 4N·strides + 1 knots…, the rest
    per step), the poses moved by ``shift`` (an offset of q)."""
    second = _mirror(gait.system, gait)
    stride = 2 * (gait.q[-1, 0] - gait.q[0, 0])
    shift = np.zeros(gait.system.nq) if shift is None else np.asarray(shift, float)
    halves = []
    for j in range(2 * strides):
        half = dict(second if j % 2 else gait.resampled(gait.N))
        half["q"] = half["q"] + np.eye(gait.system.nq)[0] * stride * (j // 2) + shift
        halves.append(half)
    return {name: np.vstack([halves[0][name]] + [h[name][1:] if name in ("q", "v")
                                                 else h[name] for h in halves[1:]])
            for name in second}


def build_variant(kind, n_steps, speed, duration, gait, fraction=1.0, start=None,
                  objective="track", max_speed_factor=MAX_SPEED_FACTOR,
                  step_range=(0.5, 1.5), strides=1, start_fraction=None,
                  end="gait", end_from=None, gap_width=None, gap_stretch=None,
                  track_x=0.0, lead=1.0, end_rows="state", duration_factor=1.0,
                  end_weight=0.0):
    """``strides`` full strides (two half gaits each, 2N steps) from the optimized gait's
    first state to the same state that many strides on, moved onto the new ground
    (:func:`variant_terrain` at ``fraction`` of the change, which lies in the first
    stride), warm started from ``start`` (an earlier variant) or else from the gait and
    its mirror image, repeated.

    ``end``: ``"gait"``: the final pose and velocity are the gait's (z shifted with the
    ground) except the torso's x (measured, a half gait alone cannot change height — its
    stance comes first and a ballistic flight with a fixed final velocity drops at most
    v²/(2g)·… (about 5 cm here) — so the second stance, on the new ground, has to do
    it); ``"free"``: no final-state rows; a number s in [0, 1]: the final state blended
    from ``end_from`` = (q, v) (s = 0) to the gait's (s = 1). Always x_N ≥ the gait's
    x_N (``gap``: + 0.4 m). ``end_rows``: which rows of that final state are fixed
    (:data:`END_ROWS`; the rest stay free).

    ``objective``: ``"track"`` (default) stays near the guess (the two halves, the change
    ramped in after the first stance) with :func:`add_tracking`; ``"cost_of_transport"``
    minimizes (4.22) as stage 2 does; ``"stay"`` tracks ``start``'s own poses (the polish
    of :func:`continue_variant`). Measured (quick, ``down``): on flat ground (fraction
    0) tracking solved (1048 iterations), the cost of transport stopped at the limit.
    ``track_x``: the tracking weight on the torso's x (default 0: free); ``lead``: the
    guess's forward shift after the first stance is ``lead`` × the stride's required
    lengthening (``GAP_BUILD``). ``gap_width``, ``gap_stretch``: see
    :func:`variant_terrain`. ``duration_factor``: the stride's longest duration × this
    (≥ 1; the step bounds stay those of the unscaled duration): the gait runs at its
    longest half period, so a longer stride (the gap's) cannot slow to the gait's speed
    without it (:func:`rejoin_gait`). ``end_weight``: a cost w ‖(q_N, v_N) − the final
    state above‖² (x excluded), the end as a penalty instead of a constraint."""
    gap = {"gap_width": gap_width, "gap_stretch": gap_stretch}
    terrain, (dx, dz) = variant_terrain(kind, gait.system, gait, fraction, **gap)
    system = runner(terrain=terrain)
    N = 2 * n_steps * strides
    if not duration_factor >= 1.0:
        raise ModelError(f"build_variant: duration_factor must be ≥ 1, got {duration_factor!r}")
    # the step bounds stay those of the unscaled duration (they are relative to its mean)
    scale = (duration[0] + duration[1]) / (duration[0] + duration[1] * duration_factor)
    step_range = (step_range[0] * scale, step_range[1] * scale)
    prob, clutches = gait_problem(system, N, speed, (N // n_steps * duration[0],
                                                     N // n_steps * duration[1]
                                                     * duration_factor),
                                  periodic=False, pair_segment=n_steps,
                                  max_speed=(None if max_speed_factor is None
                                             else max_speed_factor * speed),
                                  step_range=step_range, ground_shift=dz)
    guess = gait_strides(gait, strides)
    x_end = guess["q"][-1, 0]
    q_end = guess["q"][-1].copy()
    q_end[1] += dz
    prob.set_initial_state(q=gait.q[0], v=gait.v[0])
    v_end = guess["v"][-1].copy()
    if end != "free":
        s = 1.0 if end == "gait" else (float(end) if isinstance(end, (int, float)) else -1.0)
        if not 0.0 <= s <= 1.0 or (s < 1.0 and end_from is None):
            raise ModelError(f"build_variant: end must be 'gait', 'free' or a blend in "
                             f"[0, 1] with end_from, got {end!r}")
        if s < 1.0:
            q_end = (1 - s) * np.asarray(end_from[0]) + s * q_end
            v_end = (1 - s) * np.asarray(end_from[1]) + s * v_end
        if end_rows == "state":
            prob.set_final_state(v=v_end)
            lo, up = q_end.copy(), q_end.copy()
            lo[0], up[0] = -np.inf, np.inf
            prob.bound("q", lo, up, knots=N)
        else:
            for block, value, rows in zip(("q", "v"), (q_end, v_end),
                                          end_state_rows(system, end_rows)):
                b = prob.program.block(block)
                lo, up = b.lower[b.row(N)].copy(), b.upper[b.row(N)].copy()
                lo[rows] = up[rows] = np.asarray(value)[rows]
                prob.bound(block, lo, up, knots=N)
    if end_weight > 0.0:
        target = ca.DM(np.r_[q_end[1:], v_end])
        prob.program.add_cost("end_state", lambda view: end_weight * ca.sumsqr(
            ca.vertcat(view.q[1:], view.v) - target), knots=[N])
    # at least the gait's strides, and for the gap dx longer (measured: with the end
    # free and no such row the quick step up ran 3.8 cm short of one stride)
    prob.program.add_constraint("stride_length", prob.program.var("q", N)[0],
                                lower=x_end + dx, upper=np.inf, knots=0)
    stance = stance_steps(gait.lambda_n)
    k_lift = int(stance.max()) + 1 if stance.size else 0
    guess["q"][:, 0] += lead * dx * _ramp(k_lift, n_steps, N)
    # down: lowered before the first half's last touch (the swing toe brushing the old
    # ground at the quick gait's step 9) the guess would put that toe 0.17 m into it
    touches = np.flatnonzero(np.any(gait.lambda_n[:, :6] > 1e-6, axis=1))
    k_down = int(touches.max()) + 1 if dz < 0 and touches.size else k_lift
    guess["q"][:, 1] += dz * _ramp(k_down, n_steps, N)
    if start is not None:
        prob.set_initial_guess(start, q=_predict(kind, gait, start, start_fraction, fraction,
                                                    **gap))
        for c in clutches:
            set_clutch_guess(prob, c, clutch_state(c, start), start.q)
    else:
        prob.set_initial_guess(**guess)
        for c, other in zip(clutches, clutches[::-1]):
            set_clutch_guess(prob, c, np.tile(np.r_[clutch_state(c, gait),
                                                    clutch_state(other, gait)], strides),
                             guess["q"])
    if objective == "cost_of_transport":
        add_cost_of_transport(prob, "torso_x", contact_work=True,
                              actuators=motor_columns(system))
    elif objective == "track":
        add_tracking(prob, guess["q"], system, track_x)
    elif objective == "stay" and start is not None:
        add_tracking(prob, start.q, system)
    else:
        raise ModelError(f"solve_variant: objective must be 'track', 'stay' (with a start) "
                         f"or 'cost_of_transport', got {objective!r}")
    return prob, clutches, system
