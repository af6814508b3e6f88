"""climb-step: the planar humanoid climbs a 0.3 m step with its hand, by hybrid DIRCON
through five contact modes (thesis 5.4.2, method 5.1.2).

The mode sequence (MODELS.md's published schedule of N = [5, 4, 4, 6, 5] knots):

0. ``crouch`` — both feet flat on the ground, the hand on the step's top;
1. ``right_swing`` — the right foot lifts and swings up (left foot and hand hold);
2. ``right_up`` — the right foot lands flat on the step (inelastic impact (5.10)–(5.11));
3. ``left_swing`` — the left foot lifts and swings up (right foot and hand hold);
4. ``stand`` — the left foot lands on the step and the hand lets go; the motion ends at
   rest in static balance (v = 0 and v̇ = 0 at the last knot).

It starts at rest in the model's crouch (:func:`~contactopt.robots.humanoid.crouch_pose`).
Swing clearance (5.4.2 "constraints were used to enforce swing clearance"): early in a
swing the foot is lifted and still behind the step's edge, late in it the toe and heel are
6 cm above the step's top; landed feet and the hand sit at least 5 cm beyond the edge.
Every inactive contact and the knee limits are guards (φ ≥ 0 at knots); while the hand
holds the step the elbow stays bent but not folded, ELBOW_MIN ≤ q_elbow ≤ ELBOW_MAX (a
straight or a folded elbow makes the hand–arm–torso chain singular, a fast mode the mesh
cannot follow). Cost: effort,
∫ 0.01 uᵀu + vᵀv dt (the velocity term regularizes as in the five-link problem); total
duration at most 2.9 s (the thesis: under 3 s); |u| ≤ 300 N·m, |v| ≤ 10.

Transcription choices: friction by the polyhedral cone μλ_N ± λ_T ≥ 0, which in the plane
*is* the friction cone, and which keeps its gradient at λ = 0, where μ²λ_N² ≥ λ_T²
(5.1.1) is degenerate — here the impulses of the two lift-offs are zero and an unloaded
hand would be too (with the quadratic cone IPOPT stalled at a feasible point). A flat
foot holds its toe sticking and its heel by its normal row only (``"heel/normal"``): the
toe's and heel's tangent rows of a flat sole coincide (runs with them did not converge;
not isolated from the other changes). The planning model smooths the step's edge over
5 mm (:func:`planning_model`); the plan is re-evaluated on the sharp step.

The plan (:func:`plan_climb`, :func:`stages`) is solved on a coarse schedule
(4, 3, 3, 4, 4) from q linear between the crouch and a pose on the step, with white-noise
inputs, then on finer meshes, each seeded from the one before: REFINED_KNOTS, FINE_KNOTS
and (full run) FULL_KNOTS, all in TRANSCRIPTION (DirconProblem's options that leave out
the rows linearly dependent at a solution: the lift-offs' impulses, implied λ_N ≥ 0,
guards repeated through ``jump:q``). Each DIRCON mode has one uniform step, so short start
/ end sub-modes of the same active set (steps in END_STEP) resolve the fast transient
before the left touchdown; the fine meshes bound every main mode's step (FINE_STEP,
FULL_STEP), so a mode cannot stretch its few knots over a slow stretch, and are solved
with a limited-memory Hessian (FINE_IPOPT: with the exact one IPOPT's inertia-corrected
steps crept). The refinement stages also unload each contact before its lift-off
(λ_N ≤ UNLOAD at the last knot before it, :func:`unload_liftoffs`): a foot or the hand
let go under load leaves its holding torque on a light free limb, a fast transient no
mesh of this size follows; they also bound |v̇| (ACCEL_MAX) and keep the knees off their
stop (KNEE_MAX). The five contact modes are then six DIRCON modes (:func:`contact_modes`
counts the contact modes). Every stage is checkpointed in the run folder (``--resume``
reloads it). Robustness (5.5, full run only): five solves of the coarse schedule from the
constant crouch and white-noise inputs, each given SEED_MAX_ITER iterations
(``seeds_converged``).
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..robots import build_model
from ..robots.humanoid import (FOOT_CONTACTS, HumanoidParams, contact_points, planar_humanoid,
                               stance_pose)
from ..trajopt.dircon import DirconProblem, Mode
from ._dircon import (check_integration, load_or_solve, piece_state, record_check,
                      record_seed, seed_from_result)
from .contract import Study, StudyRun

KNOTS = (5, 4, 4, 6, 5)              # MODELS.md's published schedule
COARSE_KNOTS = (4, 3, 3, 4, 4)
# the fine meshes after the refinement (quick: FINE_KNOTS; full: then FULL_KNOTS), each
# seeded from the last and with every main mode's step bounded (FINE_STEP, FULL_STEP): with
# free steps a finer mesh spent its knots where the dynamics are slow and stretched the
# few-knot crouch instead (from the refined plan onto (4, 9, 5, (3, 9, 3), 4): crouch
# h 0.13 → 0.27 s, one-step error 2.9 there). The refined plan's remaining errors sat in
# the left swing's first interval (0.115, h = 0.089 s, the swing leg kicked off at
# |v̇| ≈ 140 inside it); on FINE_KNOTS (left swing h 0.037 s) the worst is 0.021 (the
# right swing's last, h 0.07 s; 441 iterations), on FULL_KNOTS (left swing h 0.025 s)
# 0.0044 (the right swing's last, h 0.05 s; 310 iterations; measured, with
# clear_the_edge)
FINE_KNOTS = (6, 12, 5, (0, 20, 3), 5)
FINE_STEP = 0.07
FULL_KNOTS = (8, 16, 5, (0, 28, 3), 6)
FULL_STEP = 0.05
# IPOPT on the fine meshes: a limited-memory Hessian, stopped at its acceptable level
# with the constraints held to 1e-8. With the exact Hessian the fine mesh crept (J −0.01
# per iteration at full steps of ‖d‖ ~ 5e-3: inertia correction at a regularization of
# 0.3–8, 3000 iterations, 739 s); with L-BFGS and the default tol = 1e-9 it crept to
# inf_du 6e-5 at 1700 iterations; with these options it stopped after 260 (41 s). The
# result's residuals are recomputed against 1e-6 as for every solve (a stop at the
# acceptable level counts as solved only then; ``*_solver_status`` records IPOPT's word)
FINE_IPOPT = {"hessian_approximation": "limited-memory", "acceptable_tol": 1e-4,
              "acceptable_iter": 10, "acceptable_constr_viol_tol": 1e-8}
END_STEP = (0.005, 0.015)            # s: the step bounds of a start / end sub-mode
MAX_DURATION = 2.9
CLEARANCE = 0.06
EDGE_MARGIN = 0.05
SMOOTHING = 0.005
SEED_MAX_ITER = 800                  # a white-noise seed "converges" within this many iterations
# rad: the elbow stays bent (q_elbow ≤ ELBOW_MAX) at every knot where the hand holds the
# step. With the hand on the step the arm closes a hand–arm–torso chain, singular where the
# elbow is straight (q_elbow = 0): unbounded, every plan passed the elbow through 0 at the
# end of right_up and kept it within ±0.13 rad through the left swing, the elbow rate hit
# |v| ≤ 10 and the graded plan's one-step integration error was 8.78 there; re-solved with
# this bound the worst was 0.39, and the coarse solve, ITERATION_LIMIT at 3000 iterations
# unbounded, is SOLVED in 1343 (measured; as KNEE_MIN keeps biped-walk's stance knees off
# their straight, singular configuration). A knee bound of 0.3 rad on top of it made the
# coarse solve locally infeasible (measured), so the knees keep the model's limits only
ELBOW_MAX = -0.3
# rad: nor folded (q_elbow ≥ ELBOW_MIN, ~150°, a human elbow's flexion) at those knots: at
# q_elbow = −π the forearm lies back along the upper arm, the chain's other singular
# configuration. Bounded above only, the quick plan's elbow crossed −π twice in the left
# swing (−3.086, −3.221, −3.084 at its knots 1–3, |sin q_elbow| ≤ 0.08), and exactly
# those intervals missed their next knot by 0.39, 0.25, 1.18, 0.50 (shoulder and elbow
# rates), the rest of the swing (|sin| ≥ 0.45) by ≤ 0.08 (measured)
ELBOW_MIN = -2.6
# DirconProblem options of the refinement stages: the rows that are linearly dependent at
# the coarse solution left out (LICQ). There the active Jacobian had rank 677 of 709 rows;
# without the lift-offs' impulses 667 of 685, also without the implied λ_N ≥ 0 667 of 682,
# also without the transition guards 667 of 672 (measured). The five left are the touchdown
# impulses of the contacts already held (zero, at their cone's apex)
TRANSCRIPTION = {"liftoff_continuity": True, "implied_normal_bounds": False,
                 "transition_guards": False}
# the quick run's refinement of the coarse plan: the right and left swings and right_up,
# where the coarse plan's one-step errors sat (right swing 9.7 and 38.4 in two 0.4 s
# intervals, right_up 1.2 and 2.3, the left swing 17.8, 4.7, 1.4; the crouch and the
# stand ≤ 0.01 at 0.067 s), cut to steps of ~0.1 s, with a 3-knot end sub-mode (steps in
# END_STEP) before the left touchdown: with UNLOAD and ACCEL_MAX the left swing's last
# 0.07 s interval missed the touchdown knot by 0.36 (left ankle rate) on (4, 9, 5, 9, 4);
# with the sub-mode the refinement solved (433 iterations) with the worst interval 0.085
# (the right swing's 4th, h = 0.1 s at the mode's duration bound), the left swing's first
# 0.066, the rest ≤ 0.06 (measured, scripts; finer right or left swings (11, 10 knots)
# reached 0.060 but stopped at 3000 iterations)
REFINED_KNOTS = (4, 9, 5, (0, 9, 3), 4)
# N: the refinement stages unload every contact a lift-off leaves, λ_N ≤ UNLOAD at the
# last knot before it (about 1e-3 of the weight: a bound, not a fixed value, so no row of
# the friction cone loses its gradient). Held with its full share of the weight up to the
# lift-off, a foot or the hand is released carrying the ankle or elbow torque that held
# it, and the light free limb (the foot's inertia is 0.01 kg·m²) spins up within the next
# interval: on the quick plan those intervals missed their next knot by 0.65 (right
# ankle), 0.47 (left ankle) and 1.11 (elbow). Unloaded, the same refinement from the same
# coarse plan solved (1313 iterations) with 0.049, 0.093 and 0.033 there, worst 0.36
# (was 1.12; measured)
UNLOAD = 1.0
# rad/s², m/s²: |v̇| ≤ ACCEL_MAX at every knot of the refinement stages. The unloaded plan
# braked its left leg at the touchdown knot itself (v̇ 330 rad/s² on the knee, −252 on
# the ankle; elsewhere the median |v̇| was 47), a deceleration no cubic on a 0.07 s
# interval follows; the bound makes the mesh carry it (measured with REFINED_KNOTS:
# 100 → worst 0.085, 150 → 0.12, 80 → the crouch's steps grew to 0.27 s, 0.97)
ACCEL_MAX = 100.0
# rad: the refinement stages keep both knees at or below KNEE_MAX at every knot after the
# first, a margin below the model's 2.6 rad stop. Without it the quick plan squatted on the
# stop (the stance knee at 2.600 rad for 0.2 s of the right swing, pelvis at z = 0.09 m): a
# joint limit the plan treats as a guard but the simulator engages, and the tracked
# execution left the plan there (0.54 s). With it the quick refinement solved (747
# iterations, J 287.9, worst one-step error 0.115) and climb-step-tracked --quick tracked it
# to 0.019 (measured)
KNEE_MAX = 2.4
# m: how far an inactive contact's spline may dip below the sharp step between the knots
# (the guards hold at the knots only; a landing heel's cubic dips ~1e-4 m before its
# touchdown knot, measured); a swing foot that cuts the edge's corner between two knots
# fails the check (the full plan's toe did by 1.9 cm, and its tracked execution struck
# the edge there)
SPLINE_DIP = 1e-3
# m: the fine stages keep a swing's toe and heel this far behind the step's edge until
# they cross, and the edge's corner this far below their crossing chord
# (:func:`clear_the_edge`)
EDGE_GAP = 0.01
# build_climb's bounds of every refinement stage (the coarse stage has none)
REFINEMENT_BOUNDS = {"unload": UNLOAD, "accel": ACCEL_MAX, "knee_max": KNEE_MAX}
DURATION_GUESS = (0.5, 0.5, 0.3, 0.6, 0.5)   # s per contact mode: the white-noise seeds'
LEFT, RIGHT, HAND = ("left_toe", "left_heel"), ("right_toe", "right_heel"), "hand"


def foot(points) -> tuple[str, str]:
    """A flat foot's active names: the toe sticks, the heel holds only its normal row (a
    flat sole's toe and heel tangent rows coincide; J keeps full row rank)."""
    return points[0], points[1] + "/normal"


def planning_model(**options):
    """The humanoid with the step's edge smoothed over 5 mm (SmoothStep) for IPOPT; every
    contact of the plan rests ≥ 5 cm (10 widths) from the edge, where the two terrains
    agree to 1e-9 m: :func:`sharp_step_gaps` measures it on the sharp model."""
    return planar_humanoid(HumanoidParams(step_smoothing=SMOOTHING), **options)


def sharp_step_gaps(sharp, result, samples: int = 20) -> tuple[float, float, float]:
    """On the sharp-step model: the worst |φ| of the active contacts and the most
    negative φ of the inactive ones, over the knots of ``result``; and the most negative φ
    of the inactive ones along each mode's cubic splines (``samples`` points per
    interval), where the plan is executed between the knots."""
    index = {c.name: c.index for c in sharp.contacts}
    active_gap, inactive_gap, spline_gap = 0.0, np.inf, np.inf
    for j, piece in enumerate(result.pieces):
        rows = [index[a.split("/")[0]] for a in piece.active]
        others = [c.index for c in sharp.contacts if c.index not in rows]
        for k in piece.knots:
            phi = sharp.phi(result.q[k])
            active_gap = max(active_gap, float(np.abs(phi[rows]).max(initial=0.0)))
            inactive_gap = min(inactive_gap, float(phi[others].min(initial=np.inf)))
        t = np.linspace(result.t[piece.knots[0]], result.t[piece.knots[-1]],
                        samples * (len(piece.knots) - 1) + 1)
        for q in piece_state(result, j, t)[0]:
            spline_gap = min(spline_gap, float(sharp.phi(q)[others].min(initial=np.inf)))
    return active_gap, inactive_gap, spline_gap


PHASES = ("crouch", "right_swing", "right_up", "left_swing", "stand")


def phase_modes(knots=KNOTS, step_max: float | None = None) -> list[tuple[int, Mode]]:
    """(contact mode, DIRCON mode) pairs of a mesh. ``knots`` has one entry per contact
    mode (PHASES): an int (one DIRCON mode) or (start, main, end) knot counts, a 0 for no
    sub-mode — short sub-modes of the same active set, steps in END_STEP, that grade the
    mesh at the mode changes (each DIRCON mode has one uniform step). ``step_max`` (s):
    every main mode's step h at most this (its duration bound lowered to
    step_max·(knots − 1)), or None."""
    if len(knots) != len(PHASES):
        raise ModelError(f"climb-step: knots need one entry per contact mode {PHASES}, got "
                         f"{knots!r}")
    left, right = foot(LEFT), foot(RIGHT)
    both = left + right
    spec = [(both + (HAND,), (0.2, 0.8)), (left + (HAND,), (0.2, 0.8)),
            (both + (HAND,), (0.1, 0.6)), (right + (HAND,), (0.2, 0.8)), (both, (0.2, 0.8))]
    out = []
    for c, (name, (active, dur), n) in enumerate(zip(PHASES, spec, knots)):
        start, main, end = (0, n, 0) if np.isscalar(n) else map(int, n)
        for label, m in (("start", start), ("", main), ("end", end)):
            if not m:
                continue
            bounds = dur if not label else ((m - 1) * END_STEP[0], (m - 1) * END_STEP[1])
            if step_max is not None and not label:
                bounds = (dur[0], min(dur[1], step_max * (m - 1)))
                if bounds[0] > bounds[1]:
                    raise ModelError(f"climb-step: {name} needs at least {dur[0]} s, more "
                                     f"than {m} knots at steps ≤ {step_max} s allow")
            out.append((c, Mode(f"{name}_{label}" if label else name, active, m, bounds)))
    return out


def modes(knots=KNOTS, step_max: float | None = None) -> list[Mode]:
    """The climb's DIRCON modes: crouch, right swing, right foot up, left swing, stand —
    each perhaps graded into start / main / end sub-modes (:func:`phase_modes`)."""
    return [m for _, m in phase_modes(knots, step_max)]


def contact_modes(result) -> int:
    """How many contact modes a result passes through (sub-modes of one active set count
    once)."""
    sets = [tuple(p.active) for p in result.pieces]
    return 1 + sum(a != b for a, b in zip(sets, sets[1:]))


def point_function(system, names) -> ca.Function:
    """q ↦ the world positions (3 × len(names)) of the named point contacts (symbolic)."""
    q = ca.SX.sym("q", system.nq)
    p, R = system.sym.body_poses(q)
    bodies = system.tree.body_names()
    cols = []
    for name in names:
        c = next(c.constraint for c in system.contacts if c.name == name)
        i = bodies.index(c.body)
        cols.append(p[:, i] + ca.mtimes(R[:, 3 * i:3 * i + 3], ca.DM(c.point)))
    return ca.Function("points", [q], [ca.horzcat(*cols)])


def swing_knots(n: int, side: str) -> tuple[list[int], list[int]]:
    """Local knots of a swing mode of ``n`` knots where the foot is lifted and behind the
    edge (early) and clear above the step's top (late). Up to the published schedule's
    count the rules as written for it; a finer swing (FINE_KNOTS, FULL_KNOTS) places them
    at the same fractions of the mode as the published schedule does, the late ones every
    knot between."""
    ref = KNOTS[1] if side == "right" else KNOTS[3]

    def rule(m):
        if side == "right":
            return ([1] if m > 3 else []), [m - 2]
        return [1], list(range(max(2, m - 3), m - 1))

    if n <= ref:
        return rule(n)
    early, late = ([round(k * (n - 1) / (ref - 1)) for k in ks] for ks in rule(ref))
    return early, list(range(min(late), max(late) + 1))


def build_climb(system, knots=KNOTS, *, transcription=None,
                unload: float | None = None, accel: float | None = None,
                knee_max: float | None = None, step_max: float | None = None
                ) -> DirconProblem:
    """The problem of the module docstring (not yet seeded); ``transcription``:
    DirconProblem options (e.g.
    TRANSCRIPTION; None: the plain transcription); ``unload``: a bound (N) on the normal
    force of every contact a lift-off leaves, at the last knot before it (UNLOAD), or
    None; ``accel``: |v̇| ≤ accel at every knot (ACCEL_MAX), or None; ``knee_max``: both
    knees ≤ knee_max at every knot after the first (KNEE_MAX), or None; ``step_max``: the
    main modes' steps h ≤ step_max (:func:`phase_modes`), or None."""
    par = system.parameters
    prob = DirconProblem(system, modes(knots, step_max), friction="polyhedral",
                         name="climb step", **(transcription or {}))
    p = prob.program
    prob.set_total_duration(0.5, MAX_DURATION)
    prob.set_initial_state(system.nominal_q, np.zeros(system.nv))
    prob.bound("v", -10.0, 10.0)
    if accel is not None:   # the last knot's rest rows below replace it there
        prob.bound("vdot", -accel, accel)
    # the hand chain kept off its straight and folded singularities; knot 0 is fixed
    hand = [k for j, m in enumerate(prob.modes) if HAND in m.active for k in prob.knots(j)]
    lo, hi = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    lo[system.q_names.index("elbow")], hi[system.q_names.index("elbow")] = ELBOW_MIN, ELBOW_MAX
    prob.bound("q", lo, hi, knots=sorted({k for k in hand if k}))
    if knee_max is not None:   # on top of the elbow's bounds (each knot's upper kept)
        q_block, later = p.block("q"), list(range(1, prob.n_knots))
        knees = [system.q_names.index(f"{side}_knee") for side in ("left", "right")]
        upper = q_block.upper[[q_block.row(k) for k in later]].copy()
        upper[:, knees] = np.minimum(upper[:, knees], knee_max)
        prob.bound("q", None, upper, knots=later)
    beyond = par.step_x + EDGE_MARGIN
    phases = [c for c, _ in phase_modes(knots)]
    # landed feet and the hand beyond the edge: the offsets are the contacts' x (tangent
    # rows), bounded in each contact mode's first DIRCON mode (later sub-modes of the same
    # active set carry the same offsets: bounding them again would duplicate active rows).
    # A held contact's next offset equals its last (q continuous), so the right foot's
    # bound in left_swing and stand repeats right_up's (two dependent rows at the quick
    # plan); bounding each contact only where it is made made the coarse solve stop at
    # 3000 iterations (J 1651; measured), so the repeats stay
    for j, mode in enumerate(prob.modes):
        if j and phases[j - 1] == phases[j]:
            continue
        c = phases[j]
        names = [prob.sets[j].rows[i].source for i in prob.relative[j]]
        on_step = [i for i, n in enumerate(names)
                   if n == HAND or (c >= 2 and n in RIGHT) or (c == 4 and n in LEFT)]
        if on_step:   # a toe beyond the edge by the foot's length keeps its heel there too
            lower = [beyond if names[i] == HAND else beyond + par.toe + par.heel
                     for i in on_step]
            p.add_constraint(f"beyond_edge:{mode.name}", prob.offset(j)[on_step],
                             lower=np.array(lower), upper=np.inf, knots=0)
    pts = point_function(system, LEFT + RIGHT)
    lift, above = 0.05, par.step_height + CLEARANCE
    behind = par.step_x - EDGE_MARGIN

    def swing(j, cols, early, late):
        ks = prob.knots(j)
        for local in early:
            k = ks[local]
            P = pts(p.var("q", k))[:, cols]
            p.add_constraint(f"swing_lift:{k}", P[2, :].T, lower=lift, upper=np.inf, knots=0)
            p.add_constraint(f"swing_behind:{k}", P[0, :].T, lower=-np.inf, upper=behind,
                             knots=0)
        for local in late:
            k = ks[local]
            P = pts(p.var("q", k))[:, cols]
            p.add_constraint(f"swing_clear:{k}", P[2, :].T, lower=above, upper=np.inf,
                             knots=0)

    for j, cols, side in ((prob.mode_index("right_swing"), [2, 3], "right"),
                          (prob.mode_index("left_swing"), [0, 1], "left")):
        swing(j, cols, *swing_knots(prob.modes[j].knots, side))
    # at rest in static balance at the end: v = v̇ = 0 on the base and the arm; the feet's
    # manifold rows then fix the legs (bounding all of v would leave zero-gradient rows)
    last, n = prob.n_knots - 1, system.q_names
    rest = [n.index(c) for c in ("pelvis_x", "pelvis_z", "pelvis_pitch", "shoulder", "elbow")]
    lo, hi = np.full(system.nv, -10.0), np.full(system.nv, 10.0)
    lo[rest] = hi[rest] = 0.0
    prob.bound("v", lo, hi, knots=[last])
    lo, hi = np.full(system.nv, -np.inf), np.full(system.nv, np.inf)
    lo[rest] = hi[rest] = 0.0
    prob.bound("vdot", lo, hi, knots=[last])
    prob.add_running_cost("effort", lambda view: 0.01 * ca.sumsqr(view.u)
                          + ca.sumsqr(view.v))
    if unload is not None:
        unload_liftoffs(prob, unload)
    return prob


def unload_liftoffs(prob: DirconProblem, bound: float) -> None:
    """λ_N ≤ ``bound`` at the last knot of every mode for the contacts the next mode
    releases (a lift-off): the contact is unloaded before it lets go, so the joint that
    held it is not left with its holding torque on a free, light limb."""
    if not bound >= 0:
        raise ModelError(f"climb-step: the unloading bound must be ≥ 0 N, got {bound}")
    for j in range(len(prob.modes) - 1):
        rows, after = prob.sets[j].rows, {r.source for r in prob.sets[j + 1].rows}
        leaving = sorted({r.source for r in rows} - after)
        if not leaving:
            continue
        upper = np.full(len(rows), np.inf)
        upper[[i for i, r in enumerate(rows)
               if r.source in leaving and r.kind == "normal"]] = bound
        prob.program.set_bounds(f"lambda:{j}", None, upper, knots=[prob.knots(j)[-1]])


def clear_the_edge(prob: DirconProblem, gap: float = EDGE_GAP) -> int:
    """After seeding: every free toe and heel stays, at each knot of its swing, on one side
    of the step's edge — ``gap`` behind it (x ≤ step_x − gap) until the first knot at which
    the seed has it at or above the step's top, on or above the top (z ≥ step_height) from
    there to its touchdown knot (left out: the point lands beyond the edge,
    ``beyond_edge``) — and crosses with the edge's corner ``gap`` below the chord from its
    last knot behind to its first above: (z₁ − z_c − gap)(x₂ − x₁) + (z₂ − z₁)(x_c − x₁)
    ≥ 0. Either side is valid on the sharp step; the seed picks where the swing crosses,
    as a warm start keeps its contact modes. Returns how many rows it added.

    Why: the smoothed step has a steep face, not a corner. Between a swing's lifted-behind
    and clear-above knots (:func:`swing_knots`) a fine mesh has knots that nothing else
    keeps off it: on FINE_KNOTS the left toe sat on the face at one (x 4.5 mm past the
    edge, z 4.3 cm below the top: φ = 0 on the smoothed step, −0.043 on the sharp one).
    With the sides alone the full plan's toe went from (x_c, z_c − 1.9 cm) to 2.7 cm past
    the edge in one step, its spline 1.9 cm inside the sharp step between them, and the
    tracked execution struck the edge there (measured)."""
    system, p = prob.system, prob.program
    par = system.parameters
    corner = (par.step_x, par.step_height)
    names = LEFT + RIGHT
    pts = point_function(system, names)
    guess = np.asarray(p.block("q").guess).reshape(prob.n_knots, -1)
    seed_z = np.array([pts(q).full()[2] for q in guess])       # (knots, points)
    held = [{r.source for r in a.rows} for a in prob.sets] + [set()]
    added = 0
    for i, name in enumerate(names):
        above, last = False, None   # along the knots in order: a swing starts behind
        for j in range(len(prob.modes)):
            if name in held[j]:
                above, last = False, None
                continue
            for k in prob.knots(j):
                if name in held[j + 1] and k == prob.knots(j)[-1]:
                    continue
                P = pts(p.var("q", k))[:, i]
                crossing = not above and seed_z[k, i] >= par.step_height
                if crossing and last is not None:
                    (x1, z1), (x2, z2) = (last[0], last[2]), (P[0], P[2])
                    p.add_constraint(f"edge_cross:{name}:{k}",
                                     (z1 - corner[1] - gap) * (x2 - x1)
                                     + (z2 - z1) * (corner[0] - x1),
                                     lower=0.0, upper=np.inf, knots=0)
                    added += 1
                above = above or crossing
                if above:
                    p.add_constraint(f"edge_above:{name}:{k}", P[2], lower=par.step_height,
                                     upper=np.inf, knots=0)
                else:
                    p.add_constraint(f"edge_behind:{name}:{k}", P[0], lower=-np.inf,
                                     upper=par.step_x - gap, knots=0)
                added += 1
                last = P
    return added


def final_guess(system) -> np.ndarray:
    """A guess of the end pose: standing on the step's top, the arm lowered."""
    return stance_pose(system, x_feet=system.parameters.step_x + 0.17, knee=0.6, pitch=0.2,
                       arm=(0.0, -0.3))


def seed_climb(prob: DirconProblem, rng, noise: float = 1.0, *,
               interpolate: bool = False) -> None:
    """Constant crouch (5.5) — or, with ``interpolate``, q linear from the crouch to
    :func:`final_guess` — white-noise inputs, the weight shared by the stance contacts."""
    s = prob.system
    prob.seed(rng, noise=noise, durations=[
        DURATION_GUESS[PHASES.index(m.name)] if m.name in PHASES else np.mean(m.bounds())
        for m in prob.modes])
    if interpolate:
        prob.program.set_guess("q", np.linspace(s.nominal_q, final_guess(s), prob.n_knots))
    weight = s.parameters.gravity * s.parameters.total_mass
    for j in range(len(prob.modes)):
        normals = [i for i, r in enumerate(prob.sets[j].rows) if r.kind == "normal"]
        for block in (f"lambda:{j}", f"lambda_c:{j}"):
            g = np.zeros(prob.program.block(block).size)
            g[normals] = weight / len(normals)
            prob.program.set_guess(block, g)


def seed_from(prob: DirconProblem, coarse) -> None:
    """Mesh refinement: seed every block from a solved coarser climb — q, v from its cubic
    splines per mode at the new knots, u, v̇ and the knot forces from first-order holds,
    the steps from its mode durations, offsets and impulses as they were
    (:func:`~contactopt.studies._dircon.seed_from_result`). A climb of one DIRCON mode
    per contact mode seeds a graded mesh: each start / end sub-mode cut from its contact
    mode at the middle of its duration bounds, the main mode the rest."""
    if len(coarse.pieces) == len(prob.modes):
        seed_from_result(prob, coarse)
        return
    if len(coarse.pieces) != len(PHASES):
        raise ModelError(f"seed_from: a climb of {len(coarse.pieces)} modes cannot seed "
                         f"one of {len(prob.modes)}")
    names = [m.name for m in prob.modes]
    spans = []
    for c, phase in enumerate(PHASES):
        piece = coarse.pieces[c]
        T = piece.h * (len(piece.knots) - 1)
        start = (np.mean(prob.modes[names.index(f"{phase}_start")].bounds()) / T
                 if f"{phase}_start" in names else 0.0)
        end = (np.mean(prob.modes[names.index(f"{phase}_end")].bounds()) / T
               if f"{phase}_end" in names else 0.0)
        cuts = [(0.0, start)] * bool(start) + [(start, 1 - end)] + [(1 - end, 1.0)] * bool(end)
        spans += [(c, a, b) for a, b in cuts]
    seed_from_result(prob, coarse, spans)


def solve_climb(system, rng, *, knots=KNOTS, interpolate: bool = False, coarse=None,
                options=None, transcription=None, unload=None, accel=None,
                knee_max=None, step_max=None, clear_edge: bool = False):
    """One solve; ``coarse``: a solved climb to refine (see :func:`seed_from`);
    ``clear_edge``: the seed's side of the step's edge kept (:func:`clear_the_edge`)."""
    prob = build_climb(system, knots, transcription=transcription,
                       unload=unload, accel=accel, knee_max=knee_max, step_max=step_max)
    seed_climb(prob, rng, interpolate=interpolate)
    if coarse is not None:
        seed_from(prob, coarse)
    if clear_edge:
        clear_the_edge(prob)
    t0 = time.perf_counter()
    result = prob.solve({"raise_on_failure": False, "max_iter": 3000, **(options or {})})
    return result, time.perf_counter() - t0


def climb_summary(system, result) -> dict:
    """Independent numbers from the knots: heights, where the feet and hand are."""
    par = system.parameters
    first, last = contact_points(system, result.q[0]), contact_points(system, result.q[-1])
    feet_end = np.array([last[c] for c in FOOT_CONTACTS])
    feet_start = np.array([first[c] for c in FOOT_CONTACTS])
    z = system.q_names.index("pelvis_z")
    return {"final_height_gain": float(result.q[-1, z] - result.q[0, z]),
            "feet_height_gain": float(feet_end[:, 2].mean() - feet_start[:, 2].mean()),
            "feet_on_step": bool(np.all(np.abs(feet_end[:, 2] - par.step_height) < 1e-6)
                                 and np.all(feet_end[:, 0] > par.step_x)),
            "hand_x": float(first[HAND][0]),
            "final_foot_x": feet_end[:, 0].tolist()}


class Stage(NamedTuple):
    """One mesh of the plan: its knots (:func:`phase_modes`), DirconProblem options, the
    main modes' step bound (s), IPOPT options over the defaults, and whether the seed's
    side of the step's edge is kept (:func:`clear_the_edge`)."""
    name: str
    knots: tuple
    transcription: dict
    step_max: float | None = None
    ipopt: dict | None = None
    clear_edge: bool = False


def stages(quick: bool) -> list[Stage]:
    """The plan's meshes, each seeded from the one before: the coarse solve in the plain
    transcription (from the interpolated seed the LICQ options ended in IPOPT's
    restoration phase, measured), the refinement onto REFINED_KNOTS with TRANSCRIPTION and
    REFINEMENT_BOUNDS, then the fine meshes (FINE_KNOTS; the full run also FULL_KNOTS)
    with bounded steps, the seed's side of the step's edge kept, solved with FINE_IPOPT."""
    plan = [Stage("coarse", COARSE_KNOTS, {}),
            Stage("refined", REFINED_KNOTS, TRANSCRIPTION),
            Stage("fine", FINE_KNOTS, TRANSCRIPTION, FINE_STEP, FINE_IPOPT, True)]
    return plan if quick else plan + [Stage("full", FULL_KNOTS, TRANSCRIPTION, FULL_STEP,
                                            FINE_IPOPT, True)]


def plan_climb(system, seed: int, *, quick: bool, checkpoints=None, resume: bool = False):
    """The plan (:func:`stages`): the coarse schedule COARSE_KNOTS from q seeded linearly
    from the crouch to a pose on the step (white-noise inputs), then each finer mesh
    seeded from the last iterate of the one before. With ``checkpoints`` (a folder) every
    stage's result is saved there, and with ``resume`` a stage saved by an earlier run is
    loaded instead of solved. Returns (result, wall time, {stage: result})."""
    rng = np.random.default_rng(seed)
    out, wall = {}, 0.0
    # each stage only seeds the next: its last iterate does so even when IPOPT stopped at
    # its iteration limit (the last stage's result is what is checked)
    previous = None
    for stage in stages(quick):
        path = None if checkpoints is None else Path(checkpoints) / f"climb_{stage.name}"
        result, w = load_or_solve(path, system, lambda: solve_climb(
            system, rng, knots=stage.knots, interpolate=previous is None,
            coarse=previous, transcription=stage.transcription,
            step_max=stage.step_max, clear_edge=stage.clear_edge,
            options=stage.ipopt and {"plugin_options": stage.ipopt},
            **({} if previous is None else REFINEMENT_BOUNDS)), resume)
        wall += 0.0 if w is None else w
        out[stage.name] = previous = result
    return previous, wall, out


def run(ctx: StudyRun) -> None:
    system = planning_model(jit=True)
    sharp = build_model("planar-humanoid")
    knots = stages(ctx.quick)[-1].knots
    n_seeds = 0 if ctx.quick else 5
    ctx.parameters.update(knots_per_mode=[m.knots for m in modes(knots)],
                          coarse_knots=list(COARSE_KNOTS),
                          transcription=dict(TRANSCRIPTION),
                          modes=[m.name for m in modes(knots)], seeds=n_seeds,
                          refinement_unload_n=UNLOAD, refinement_accel_max=ACCEL_MAX,
                          refinement_knee_max_rad=KNEE_MAX,
                          seed_max_iter=SEED_MAX_ITER, end_step_s=list(END_STEP),
                          max_duration=MAX_DURATION, cost="∫ 0.01 uᵀu + vᵀv dt",
                          friction="polyhedral μλ_N ± λ_T ≥ 0 (exact in the plane)",
                          step=f"{system.parameters.step_height} m at x = "
                               f"{system.parameters.step_x} m", edge_smoothing_m=SMOOTHING)
    best, wall, solved = plan_climb(system, ctx.seed, quick=ctx.quick,
                                    checkpoints=ctx.checkpoint_dir, resume=ctx.resume)
    for name, r in solved.items():
        ctx.metric(f"{name}_status", r.status.value)
        ctx.metric(f"{name}_iterations", r.program.iterations)
        ctx.metric(f"{name}_solve_time_s", r.program.solve_time_s)
        ctx.metric(f"{name}_solver_status",
                   r.program.stages[-1].solver_status if r.program.stages else None)
    # robustness (5.5): constant crouch, white-noise inputs, on the coarse schedule, each
    # given SEED_MAX_ITER iterations
    converged = 0
    for seed in range(n_seeds):
        r, w = solve_climb(system, np.random.default_rng(ctx.seed + 1 + seed),
                           knots=COARSE_KNOTS, options={"max_iter": SEED_MAX_ITER})
        converged += int(r.success)
        record_seed(ctx, seed, r)
        ctx.metric(f"seed_{seed}_wall_time_s", w)
    ctx.metric("seeds_converged", converged)
    ctx.metric("seeds_tried", n_seeds)
    if not best.success:
        best.save(ctx.out / "failed_last_iterate")
    chk = best.check()
    summary = climb_summary(system, best)
    ctx.metric("modes", contact_modes(best))
    ctx.metric("dircon_modes", len(best.pieces))
    ctx.metric("duration_s", best.duration)
    ctx.metric("cost", best.objective)
    for key, value in summary.items():
        ctx.metric(key, value)
    record_check(ctx, best, chk)
    ctx.metric("solve_wall_time_s", wall)
    active_gap, inactive_gap, spline_gap = sharp_step_gaps(sharp, best)
    ctx.metric("sharp_step_active_gap_m", active_gap)
    ctx.metric("sharp_step_min_inactive_gap_m", inactive_gap)
    ctx.metric("sharp_step_min_spline_gap_m", spline_gap)
    ctx.check("solved", best.success, f"IPOPT status {best.status.value}")
    ctx.check("five_modes", contact_modes(best) == 5,
              f"{contact_modes(best)} contact modes ({len(best.pieces)} DIRCON modes)")
    ctx.check("under_3_s", best.duration < 3.0, f"duration {best.duration:.3f} s")
    ctx.check("hand_used", summary["hand_x"] > system.parameters.step_x,
              f"hand on the step's top at x = {summary['hand_x']:.3f} m")
    ctx.check("feet_on_step", summary["feet_on_step"],
              f"final toe/heel x {np.round(summary['final_foot_x'], 3).tolist()}, "
              f"feet raised {summary['feet_height_gain']:.4f} m")
    ctx.check("valid_on_sharp_step", active_gap < 1e-6 and inactive_gap > -1e-6
              and spline_gap > -SPLINE_DIP,
              f"re-evaluated on the sharp step: at the knots active |φ| ≤ "
              f"{active_gap:.1e} m, inactive φ ≥ {inactive_gap:.1e} m; along the splines "
              f"inactive φ ≥ {spline_gap:.1e} m (bound −{SPLINE_DIP:g} m)")
    tol = 5e-2 if ctx.quick else 1e-2
    check_integration(ctx, chk, tol)
    best.save(ctx.out / "climb")
    _plot(ctx, system, best)


def _plot(ctx, system, result) -> None:
    import matplotlib.pyplot as plt

    par = system.parameters
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    ax.plot([-1.0, par.step_x, par.step_x, 1.2], [0, 0, par.step_height, par.step_height],
            "k", lw=2)
    frames = np.linspace(result.t[0], result.t[-1], 9)
    Q, _, _ = result.interpolate(frames)
    for i, q in enumerate(Q):
        pos, R = system.body_poses(q)
        color = plt.cm.viridis(i / (len(Q) - 1))
        for b, body in enumerate(system.tree.bodies):
            for shape in body.shapes:
                if shape[0] != "segment":
                    continue
                a = pos[b] + R[b] @ np.asarray(shape[1], float)
                e = pos[b] + R[b] @ np.asarray(shape[2], float)
                ax.plot([a[0], e[0]], [a[2], e[2]], color=color, lw=1.5)
    ax.set(aspect="equal", xlabel="x (m)", ylabel="z (m)",
           title="key frames (dark: start, light: end)")
    t = np.linspace(result.t[0], result.t[-1], 300)
    Qs, _, _ = result.interpolate(t)
    for i, n in enumerate(system.q_names):
        axes[1].plot(t, Qs[:, i], label=n, lw=1)
    for piece in result.pieces[1:]:
        axes[1].axvline(result.t[piece.knots[0]], color="k", lw=0.5, ls=":")
    axes[1].set(xlabel="t (s)", ylabel="m, rad", title="coordinates; dotted: mode changes")
    axes[1].legend(fontsize=6, ncol=2)
    ctx.figure(fig, "climb", "The climb (cf. Figure 5-5): key frames and coordinates.")


STUDY = Study(name="climb-step",
              description="planar humanoid climbs a 0.3 m step with a hand contact through "
                          "5 contact modes by hybrid DIRCON (5.4.2)", run=run)
