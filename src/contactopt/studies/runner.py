"""runner: a periodic running gait of a FastRunner-class runner at ≥ 9 m/s that minimizes
the mechanical cost of transport, and its step and gap variants (thesis 4.2.4).

Built like ``flamingo-walk``: a half gait under the left/right symmetry (4.23) with a
minimum speed in place of the minimum stride (4.24): ``x_N − x_0 ≥ v_min Σ h_k``, so
speed = stride / period ≥ v_min. Per-step time steps with the pairing (4.20). The knee
clutches (4.25)–(4.26) (:mod:`contactopt.trajopt.clutch`) connect the suspensory spring.

Stages:

1. *initial gait*: a kinematic running half step (left stance over the first part, a
   flight phase, torso at constant height and speed; :func:`kinematic_half_step`) tracked
   by the contact-implicit program (4.1)–(4.7): a dynamically consistent gait whose
   contact sequence comes from the guess, on the quick study's grid (``INITIAL_GRID``)
   in both runs;
2. *optimized gait*: the same program minimizing the mechanical cost of transport (4.22)
   of the two hip motors (the clutch channels are springs, not motors), with the
   backward-Euler contact work charged like actuator work as in ``flamingo-walk``,
   warm started from stage 1;
3. *variants*: one full stride (two half gaits) onto a 0.2 m step, one down a 0.2 m
   step and one across a 0.3 m gap under the nominal foothold (solid ground
   :class:`~contactopt.robots.runner.SolidGround`, reached by a continuation over the
   step height, :func:`continue_variant`, each step first keeping the previous stride's
   modes; the gap by lengthening the stride first, then opening the gap,
   :func:`continue_gap`), each starting exactly at the optimized gait's first state,
   covering at least one stride (the gap 0.4 m more) at ≥ 9 m/s, its final state free
   (``VARIANT_BUILD``), then brought back onto the gait as the thesis's strides are
   (:func:`rejoin_gait`: two strides whose whole final state is the gait's, the end
   penalized on one stride first only as a fallback; ``*_rejoins_gait``), warm started from the optimized gait
   and its mirror image and staying near it (:func:`solve_variant`). On flat ground
   that guess is an exact solution (each half's own (4.20) pairs,
   ``pair_segment``; the (4.26) slacks set, :func:`set_clutch_guess`). A variant
   succeeds when its answer at the full change is strictly feasible
   (:func:`strictly_feasible`: every group of its program recomputed ≤ 1e-6, whatever
   IPOPT's status, and re-simulated).

Checks are independent of the solver: residuals recomputed from the model, inputs
re-simulated by the implicit time-stepping step, clutch conditions, symmetry and speed
read off the answer, the cost of transport recomputed.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..robots.runner import RunnerParams, SolidGround, motor_columns, runner
from ..trajopt import ContactImplicitProblem, Relaxation, Status
from ..trajopt.clutch import add_clutch, clutch_residuals, clutch_state
from ..trajopt.costs import add_cost_of_transport, cost_of_transport, symmetry_map
from ..trajopt.solve import IPOPT_WARM
from ..trajopt.trajectory import worst_check_metrics
from .contract import Study, StudyRun
from .flamingo_walk import check_cost_of_transport, leg_angles

SIDES = ("left", "right")
JOINTS = ("hip", "knee", "front_toe", "middle_toe", "back_toe")
SWAP = {f"left_{j}": f"right_{j}" for j in JOINTS}
FOOT_HEIGHT = 0.09       # shank end above the ground with the toes at rest (chosen here)


def kinematic_half_step(system, n_steps: int, stride: float, *, height: float = 0.88,
                        stance: float = 0.45, reach: float = 0.35, lift: float = 0.15):
    """Knot poses of a running half step (left touchdown to right touchdown): the torso
    moves ``stride`` at ``height``, zero pitch; the left shank end is planted at ``reach``
    ahead of the hip over the first ``stance`` fraction, then lifts behind; the right one
    swings from the trailing pose to touchdown. Toes at rest; first and last poses are
    mirror images, so (4.23) holds exactly."""
    p = system.parameters
    n = system.q_names
    trail = (-reach - (1 - stance) * stride * 0.5, FOOT_HEIGHT + lift)
    qs = []
    for s in np.linspace(0.0, 1.0, n_steps + 1):
        q = np.zeros(system.nq)
        x = stride * s
        q[n.index("torso_x")], q[n.index("torso_z")] = x, height
        planted = reach                   # world x of the left foot in stance
        if s <= stance:
            left = (planted - x, FOOT_HEIGHT)
        else:
            r = (s - stance) / (1 - stance)
            start = planted - stance * stride
            left = (start + r * (trail[0] - start), FOOT_HEIGHT + lift * np.sin(0.5 * np.pi * r))
        right = (trail[0] + s * (reach - trail[0]),
                 trail[1] + s * (FOOT_HEIGHT - trail[1]) + 0.1 * np.sin(np.pi * s))
        for side, (dx, fz) in (("left", left), ("right", right)):
            hip, knee = leg_angles(dx, fz - height, p.thigh_length, p.shank_length)
            q[n.index(f"{side}_hip")], q[n.index(f"{side}_knee")] = hip, knee
        qs.append(q)
    return np.array(qs)


def gait_problem(system, n_steps, speed, duration, *, periodic=True, clutch_cycle=False,
                 max_speed=None, pair_segment=None, step_range=(0.5, 1.5), ground_shift=0.0):
    """Half-gait program: symmetry (4.23) (if ``periodic``), speed ≥ ``speed``, per-step
    h within [0.5, 1.5] × the mean (as flamingo-walk), the two knee clutches, and with
    ``clutch_cycle`` their (4.26) across the cycle boundary (:func:`add_clutch_cycle`).
    ``pair_segment``: the steps within which (4.20) pairs steps (a stride: each half).
    ``ground_shift``: a step's height change; the torso height guide widens by it (up:
    the gait's flight apex, 1.11 m at the quick gait, plus 0.2 m passes the fixed 1.3 m)."""
    h_mean = 0.5 * (duration[0] + duration[1]) / n_steps
    prob = ContactImplicitProblem(system, n_steps, duration=duration, time_steps="per_step",
                                  step_bounds=(step_range[0] * h_mean,
                                               step_range[1] * h_mean),
                                  pair_segment=pair_segment)
    p, N = prob.program, n_steps
    if periodic:
        S = symmetry_map(system, SWAP)
        rows = [i for i, name in enumerate(system.q_names) if name != "torso_x"]
        prob.add_periodicity(q_map=S, v_map=S, q_rows=rows)
    total = ca.sum1(ca.vertcat(*[p.var("h", k) for k in range(1, N + 1)]))
    travel = p.var("q", N)[0] - p.var("q", 0)[0]
    p.add_constraint("speed", travel - speed * total, lower=0.0, upper=np.inf, knots=0)
    if max_speed is not None:
        p.add_constraint("speed_cap", travel - max_speed * total, lower=-np.inf, upper=0.0,
                         knots=0)
    par = system.parameters
    clutches = [add_clutch(prob, f"{side}_knee", stiffness=par.clutch_stiffness,
                           neutral=par.clutch_neutral) for side in SIDES]
    if periodic and clutch_cycle:
        add_clutch_cycle(prob, clutches)
    # keep the torso upright and above the ground (linear guides, as 4.2.4 says helps)
    n = system.q_names
    lo, up = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    lo[n.index("torso_z")] = 0.6 + min(ground_shift, 0.0)
    up[n.index("torso_z")] = 1.3 + max(ground_shift, 0.0)
    lo[n.index("torso_pitch")], up[n.index("torso_pitch")] = -0.5, 0.5
    prob.bound("q", lo, up)
    if periodic:    # the gait is invariant to a shift in x: pin it (x_0 = 0)
        lo[0] = up[0] = 0.0
        prob.bound("q", lo, up, knots=0)
    return prob, clutches


def add_clutch_cycle(prob, clutches) -> None:
    """(4.26) across the half gait's end: the next half starts with the legs swapped, so
    each leg's clutch goes from its c_N to the other leg's c_1 while its knee is at the
    other knee's q_1. Posed as the clutch module poses (4.26): s_l ≥ |l|, s_c ≥ |Δc|,
    0 ≤ s_l ⊥ s_c ≥ 0. Posed in both gait stages (``solve_initial``/``solve_efficient``
    ``clutch_cycle=True``). Measured at the quick setup: with it the cost-of-transport
    stage converged only once x_0 was pinned and the speed capped (``gait_problem``);
    the linear form c'_1 = c_N left even the initial gait unconverged (12413
    iterations)."""
    p, N = prob.program, prob.N
    for c, other in zip(clutches, clutches[::-1]):
        block = f"{c.block}_cycle"
        p.add_variables(block, 2, "global", lower=0.0)
        sl, sc = p.var(block)[0], p.var(block)[1]
        l = p.var("q", 1)[other.q_index] - other.neutral
        dc = p.var(other.block, 1) - p.var(c.block, N)
        p.add_constraint(f"clutch:{c.joint}:cycle_bounds",
                         ca.vertcat(sl - l, sl + l, sc - dc, sc + dc), lower=0.0,
                         upper=np.inf, knots=0)
        p.add_complementarity(f"complementarity:clutch:{c.joint}:cycle", sl, sc, knots=0)


def set_clutch_guess(prob, clutch, c, q) -> None:
    """Guess c_k (k = 1 … N) and the slacks of (4.26) that go with it, s_l = |l(q_{k+1})|
    and s_c = |c_{k+1} − c_k| (left at 0 they violate s_l ≥ |l| by the spring's
    deflection: measured 1.6 on the runner's flat stride)."""
    c = np.asarray(c, float).ravel()
    prob.program.set_guess(clutch.block, c[:, None])
    l = np.abs(clutch.deflection(np.asarray(q)[2:]))
    prob.program.set_guess(f"{clutch.block}_switch", np.c_[l, np.abs(np.diff(c))])


def clutch_cycle_residual(clutches, result) -> float:
    """|(c'_1 − c_N) l'(q_1)| of :func:`add_clutch_cycle`, recomputed from the answer."""
    worst = 0.0
    for c, other in zip(clutches, clutches[::-1]):
        dc = clutch_state(other, result)[0] - clutch_state(c, result)[-1]
        worst = max(worst, abs(dc * (result.q[1, other.q_index] - other.neutral)))
    return float(worst)


GUESSES = ("rolling", "even")


def guess_from_poses(system, prob, q_nom, duration, stance, forces="even"):
    """Initial guess from kinematic poses: finite-difference velocities and the body's weight
    on the left toes over the stance steps: ``"even"`` shares it among the three toes at
    every stance step; ``"rolling"`` puts it on one toe at a time, back, middle, then
    front, over thirds of the stance (the foot rolling forward, a different contact
    sequence for the solver to start from)."""
    if forces not in GUESSES:
        raise ModelError(f"guess_from_poses: forces must be one of {GUESSES}, got {forces!r}")
    N = prob.N
    h = duration / N
    v = np.vstack([np.diff(q_nom, axis=0)[:1] / h, np.diff(q_nom, axis=0) / h])
    lam = np.zeros((N, system.n_contacts))
    weight = sum(b.mass for b in system.tree.bodies) * system.tree.gravity
    on = np.flatnonzero(np.arange(1, N + 1) <= stance * N)
    if forces == "even":
        lam[on, :3] = weight / (3 * stance)       # the left toes carry the stance impulse
    else:                                         # toes 0, 1, 2: front, middle, back
        lam[on, 2 - np.minimum(2, (3 * np.arange(on.size)) // max(on.size, 1))] = \
            weight / stance
    prob.set_initial_guess(q=q_nom, v=v, lambda_n=lam, h=np.full(N, h))


# unilateral rows with legs swapped: toe contacts 0–5 and limits 6–21, left ↔ right
MIRROR_ROWS = np.r_[3:6, 0:3, 14:22, 6:14]


def active_modes(result, tol: float = 1e-6) -> list[tuple[bool, ...]]:
    """Per step: which of the 22 unilateral rows (6 toe contacts, 16 joint limits) carry
    force: the discrete mode of 4.2.4."""
    return [tuple(bool(x) for x in row) for row in result.lambda_n > tol]


def touching_modes(system, result, tol: float = 1e-6) -> list[tuple[bool, ...]]:
    """Per step: which rows are closed (gap φ ≤ ``tol`` at the step's end, from the
    model's distance functions): the mode read off distances instead of forces."""
    return [tuple(bool(x) for x in system.phi(result.q[k]) <= tol)
            for k in range(1, result.N + 1)]


def cycle_modes(modes) -> set:
    """The distinct modes of the whole periodic cycle: the half gait's and, by (4.23),
    the same with legs swapped (the second half of the cycle)."""
    return set(modes) | {tuple(np.asarray(m)[MIRROR_ROWS]) for m in modes}


def solve_initial(system, n_steps, speed, duration, stance, options, clutch_cycle=True,
                  forces="even"):
    """Stage 1: track a kinematic running half step to get a dynamically feasible gait
    (``forces``: the force guess of :func:`guess_from_poses`)."""
    T = 0.5 * (duration[0] + duration[1])
    q_nom = kinematic_half_step(system, n_steps, speed * T, stance=stance)
    prob, clutches = gait_problem(system, n_steps, speed, duration, clutch_cycle=clutch_cycle)
    guess_from_poses(system, prob, q_nom, T, stance, forces)
    _add_tracking(prob, q_nom, system)
    return prob.solve(options), clutches, q_nom


def _add_tracking(prob, q_ref, system, track_x: float = 0.0) -> None:
    """Σ_k ‖W^½ (q_k − q_ref,k)‖² (torso x weighted ``track_x``, by default free, height
    and pitch weighted 10) plus a small effort term: the objective of the tracking
    solves."""
    Q = ca.DM(np.asarray(q_ref)[1:].T)
    p = prob.program
    W = np.r_[track_x, 10.0, 10.0, np.ones(system.nq - 3)]
    p.add_cost("track", lambda view: ca.sumsqr(ca.DM(np.sqrt(W))
                                               * (view.q - Q[:, view.knot - 1])),
               knots=range(1, prob.N + 1))
    p.add_cost("effort", lambda view: 1e-5 * view.h * ca.sumsqr(view.u),
               knots=range(1, prob.N + 1))


# the cost of transport divides by the travel d: without a cap IPOPT lowers it by letting
# x run away while violating the kinematics (measured: "Diverging_Iterates" at a speed of
# 1.5e5 m/s after 34 iterations). The cap binds: (4.22) falls with speed here (quick:
# 13.5 m/s, every h_k at a bound, at a cap of 1.5 × 9; 9.9 m/s at 1.1 × 9)
MAX_SPEED_FACTOR = 1.1


def solve_efficient(system, n_steps, speed, duration, start, options, clutch_cycle=True):
    """Stage 2: minimize the hips' cost of transport (plus contact work) from ``start``
    (stage 1's gait, or a gait on a coarser grid: resampled to ``n_steps``)."""
    prob, clutches = gait_problem(system, n_steps, speed, duration, clutch_cycle=clutch_cycle,
                                  max_speed=MAX_SPEED_FACTOR * speed)
    prob.set_initial_guess(start)           # resampled in time if start.N ≠ n_steps
    steps = np.minimum((np.arange(n_steps) + 0.5) * start.N / n_steps, start.N - 1)
    for c in clutches:
        prob.program.set_guess(c.block, clutch_state(c, start)[steps.astype(int), None])
    add_cost_of_transport(prob, "torso_x", contact_work=True,
                          actuators=motor_columns(system))
    prob.program.add_cost("regularization", lambda view: 1e-6 * view.h * ca.sumsqr(view.u),
                          knots=range(1, n_steps + 1))
    return prob.solve(options), clutches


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
    ramped in after the first stance) with :func:`_add_tracking`; ``"cost_of_transport"``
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
        _add_tracking(prob, guess["q"], system, track_x)
    elif objective == "stay" and start is not None:
        _add_tracking(prob, start.q, system)
    else:
        raise ModelError(f"solve_variant: objective must be 'track', 'stay' (with a start) "
                         f"or 'cost_of_transport', got {objective!r}")
    return prob, clutches, system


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


def end_state_gap(gait, result, kind) -> tuple[float, float, float]:
    """max |state − the gait's first state (z moved with the ground)| at the variant's
    end (the gait's state any whole number of strides on: x excluded), over the whole
    state, the pose and the rates."""
    _, (_, dz) = variant_terrain(kind, gait.system, gait)
    dq = result.q[-1, 1:] - gait.q[0, 1:] - np.r_[dz, np.zeros(gait.system.nq - 2)]
    dv = result.v[-1] - gait.v[0]
    return (float(np.max(np.abs(np.r_[dq, dv]))), float(np.max(np.abs(dq))),
            float(np.max(np.abs(dv))))


def append_gait_stride(gait, result, dz: float = 0.0):
    """``result`` (a stride from the gait's first state) followed by one stride of the
    gait moved to start where ``result`` ends (x) on ground ``dz`` higher: a warm start of
    a longer variant, exact but at the junction (what ``result``'s end misses of the gait's
    state). The clutch states go along (the gait's: c, then the other leg's)."""
    shift = np.zeros(gait.system.nq)
    shift[0], shift[1] = result.q[-1, 0] - gait.q[0, 0], dz
    tail = gait_strides(gait, 1, shift)
    blocks = {name: np.vstack([getattr(result, name), tail[name][1:] if name in ("q", "v")
                               else tail[name]]) for name in tail if name != "h"}
    h = np.r_[result.h, tail["h"].ravel()]
    values = dict(result.program.values)
    for side, other in zip(SIDES, SIDES[::-1]):
        key = f"clutch_{side}_knee"
        values[key] = np.r_[result.program.values[key].ravel(),
                            gait.program.values[key].ravel(),
                            gait.program.values[f"clutch_{other}_knee"].ravel()][:, None]
    return dataclasses.replace(result, t=np.r_[0.0, np.cumsum(h)], h=h,
                               program=dataclasses.replace(result.program, values=values),
                               **blocks)


# the return onto the gait (:func:`rejoin_gait`, chosen here, measured in docs/trajopt.md):
# the strides' longest duration × DURATION_FACTOR (the quick gait's half period sits at
# its bound 0.26 s, so the gap's 0.4 m longer stride had to run 10.67 m/s and could not
# end at the gait's 9.9 m/s: with the factor 1 its two strides failed, with 1.2 they
# rejoin); the fallback's end-state penalty weights; the whole final state within
# REJOIN_TOL (it is posed as bounds, so it holds to rounding)
DURATION_FACTOR = 1.2
REJOIN_WEIGHTS = (1e4,)
REJOIN_TOL = 1e-6


def rejoin_gait(kind, n_steps, speed, duration, gait, options, good, **build):
    """Bring the free-end stride ``good`` (the full change; its attempt (result,
    clutches, system, problem)) back onto the periodic gait, as the thesis's strides are
    ("initial and final states ... constrained to precisely match the nominal running
    gait", 4.2.4): two strides, ``good``'s followed by the gait's own one on the new
    ground (:func:`append_gait_stride`, the warm start exact but at the junction), whose
    whole final state but x is the gait's first state (z moved with the ground), i.e.
    x_N = x_0 under the periodic map (4.23) applied twice; modes kept
    (:func:`keep_modes_options`), then the polish (:func:`polish_options`) if not
    strictly feasible. If that fails too, the fallback: one stride with the end state
    penalized (``build_variant(end_weight=w)``, w over ``REJOIN_WEIGHTS``, modes kept),
    then the two strides from it. All with the duration × ``DURATION_FACTOR``. Returns
    (strictly feasible, the last two-stride attempt, the last strictly feasible
    one-stride attempt (``good`` unless the fallback ran), a log of (label, status,
    iterations, feasible, s))."""
    kw = {**build, "fraction": 1.0, "start_fraction": 1.0,
          "duration_factor": DURATION_FACTOR}
    kept, log, one = keep_modes_options(options), [], good
    _, (_, dz) = variant_terrain(kind, gait.system, gait)
    two = {"strides": 2, "end": "gait", "end_rows": "state"}

    def solve(label, opts, start, **extra):
        attempt = solve_variant(kind, n_steps, speed, duration, gait, opts, start=start,
                                **{**kw, **extra})
        ok, _ = strictly_feasible(attempt[3], attempt[0], attempt[1])
        r = attempt[0]
        log.append((label, r.status.value, r.program.iterations, ok, r.program.solve_time_s))
        return ok, attempt

    def two_strides(tag):
        ok, attempt = solve(f"rejoin 2 strides{tag}", kept,
                            append_gait_stride(gait, one[0], dz), **two)
        if not ok:
            ok, attempt = solve(f"rejoin 2 strides{tag} polish", polish_options(options),
                                attempt[0], objective="stay", **two)
        return ok, attempt

    ok, attempt = two_strides("")
    if not ok:
        for w in REJOIN_WEIGHTS:
            done, penalized = solve(f"rejoin 1 stride w {w:g}", kept, one[0], end="free",
                                    end_weight=w)
            if done:
                one = penalized
        if one is not good:
            ok, attempt = two_strides(" from the penalized")
    return ok, attempt, one, log


def run_variants(ctx, system, best, n_steps, speed, duration, variant, continuation,
                 reports) -> tuple[int, float]:
    """The step up, step down and gap strides of ``run`` from the optimized gait
    ``best``: the continuation over the terrain change (:func:`continue_variant`, the
    stride's end free, ``VARIANT_BUILD``), then back onto the gait (:func:`rejoin_gait`:
    two strides ending on the gait's whole state, checked as ``*_rejoins_gait``; when it
    fails the one-stride answer is reported, with ``*_end_state_gap``), checks, metrics
    (``*_success``: the full change strictly feasible, whether or not it rejoins),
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
                kind, n_steps, speed, duration, best, variant, last,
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


# knots and half-period bounds of the initial gait, the quick study's grid in both runs
INITIAL_GRID = (10, (0.18, 0.26))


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
    ctx.metric("clutch_engaged_steps", {c.joint: int(np.sum(clutch_state(c, best) > 0.5))
                                        for c in clutches2})
    iterations += best.program.iterations
    solve_time += best.program.solve_time_s
    it, secs = run_variants(ctx, system, best, n_steps, speed, duration, variant,
                            continuation, reports)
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
