"""runner_gait: the runner's periodic half gait (thesis 4.2.4), the program of the first two
stages of the ``runner`` study (:mod:`contactopt.studies.runner`).

Built like ``flamingo-walk``: a half gait under the left/right symmetry (4.23) with a
minimum speed in place of the minimum stride (4.24): ``x_N − x_0 ≥ v_min Σ h_k``, so
speed = stride / period ≥ v_min. Per-step time steps with the pairing (4.20). The knee
clutches (4.25)–(4.26) (:mod:`contactopt.trajopt.clutch`) connect the suspensory spring,
and (4.26) is posed across the cycle boundary too (:func:`add_clutch_cycle`). Stage 1
(:func:`solve_initial`) tracks a kinematic running half step
(:func:`kinematic_half_step`) with the contact-implicit program (4.1)–(4.7); stage 2
(:func:`solve_efficient`) minimizes the hips' mechanical cost of transport (4.22). The
discrete modes of 4.2.4 are read off an answer by :func:`active_modes`,
:func:`touching_modes` and :func:`cycle_modes`.

Layout of the study: four modules, each importing only those before it, so none imports
back: this one (the gait program: no study context, no terrain);
:mod:`~contactopt.studies.runner_variants` (the step and gap strides built on
:func:`gait_problem`: terrain, program, strict feasibility, continuation);
:mod:`~contactopt.studies.runner_rejoin` (a stride brought back onto the gait);
:mod:`~contactopt.studies.runner` (the study: runs the stages, checks and reports them,
``STUDY``).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..robots.runner import motor_columns
from ..trajopt import ContactImplicitProblem
from ..trajopt.clutch import add_clutch, clutch_state
from ..trajopt.costs import add_cost_of_transport, symmetry_map
from .flamingo_walk import leg_angles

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
    add_tracking(prob, q_nom, system)
    return prob.solve(options), clutches, q_nom


def add_tracking(prob, q_ref, system, track_x: float = 0.0) -> None:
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
