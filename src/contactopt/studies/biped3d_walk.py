"""biped3d-walk: periodic walking of the Atlas-like 3D biped by hybrid DIRCON (5.4.3).

The half-gait, mirrored onto the other leg by the left/right map M (reflection y → −y):

1. ``left_stance`` — the left foot flat (its four sole corners sticking: 12 active rows of
   rank 6, the rank-deficient Jacobian DIRCON must hold without inverting it); the right
   foot swings, clear of the ground (corners ≥ 3 cm at mid-swing).
2. ``double`` — the right foot lands flat (an inelastic impact (5.10)–(5.11) on every row
   the mode holds) while the left foot pushes off on its two toe corners (its heel lifts:
   ankle push-off), 18 rows of rank 11.

Periodicity: the end of ``double`` is M times the start of ``left_stance`` (the left toe
lifts off there, so no impact). Only the rows not already implied are imposed — the base's
lateral position and yaw (qz) and all twelve joints in q, the twelve joint rates in v: the
flat stance foot fixes the base's height, roll and pitch and all six base velocities, so
imposing them too would make the constraint Jacobian rank deficient. The quaternion's norm
is pinned at the first knot (:mod:`contactopt.trajopt.quaternion`). Speed: the pelvis
moves forward at least ``SPEED`` times the half-period (over 1 m/s, as in the thesis).

Friction: the inscribed four-sided pyramid (5.1.1's polyhedral option; the quadratic cone
has a vanishing gradient at zero force, which degenerates at every lift-off). Guards
(inactive corners and knee limits φ ≥ 0) are added per knot, leaving out the two where
φ = 0 is already implied (:func:`add_guards`).

Cost: effort ∫ uᵀu dt (5.4.3: "the objective was to minimize effort") plus, as for the
5.4.1 walker, a small acceleration penalty (1e-2 ∫ ‖v̇_joints‖² dt: the light feet make the
swing ankle's dynamics fast, and without it the optimal inputs excite them between knots
where collocation cannot follow — measured: one-step re-integration errors of 1e2), and a
small regularization of the knot forces (1e-4 ∫ ‖λ‖² dt) that picks one of the statically
indeterminate corner-force distributions of a flat foot.

Initial guesses: the reported gait starts from a kinematic stepping guess
(:func:`stepping_guess`); robustness (5.5) is measured separately from the constant
standing pose with white-noise inputs (``seeds_converged`` of 1 quick, 5 full seeds).

``--quick`` (8 + 4 knots) also guards φ ≥ 0 at every collocation point
(``QUICK_MIDPOINT_GUARDS``): that is the gait biped3d-tracked executes (its cubic
nominal put the swing corners 1–4 mm below the ground with knot guards only), so the
quick walk, halt and tracked runs share one gait. The stepping-guess gait is saved in
``<out>/checkpoints`` (:func:`planned_gait`); biped3d-halt and biped3d-tracked run with
``--resume`` in a folder holding those checkpoints reload it instead of solving it.
"""
from __future__ import annotations

import time
from pathlib import Path

import casadi as ca
import numpy as np

from ..control.closed_loop import cost_of_transport
from ..robots import build_model
from ..robots.biped3d import corner_contacts, mirror_maps
from ..trajopt.dircon import DirconProblem, Mode
from ..trajopt.quaternion import add_unit_quaternion, quaternion_norm_error
from ._dircon import check_integration, load_or_solve, record_check, record_seed
from .contract import Study, StudyRun

SPEED = 1.1            # m/s, lower bound on the average forward speed
CLEARANCE = 0.03       # m, swing-foot corners at mid-swing
KNOTS = (10, 5)        # knots per mode (full run)
QUICK_KNOTS = (8, 4)
# --quick guards φ ≥ 0 at the collocation points too (add_guards(midpoints=True)): the
# plan biped3d-tracked executes, so the quick walk, halt and tracked runs share one gait
QUICK_MIDPOINT_GUARDS = True
FORCE_REG = 1e-4
ACCEL_PENALTY = 1e-2
JOINT_RATE_LIMIT = 8.0   # rad/s
KNEE_MIN = 0.1           # rad
JOINT_BOUNDS = {"hip_yaw": 0.3, "hip_roll": 0.35, "ankle_roll": 0.35,
                "hip_pitch": 1.2, "ankle_pitch": 0.9}


def walk_modes(knots=KNOTS) -> list[Mode]:
    """The half gait's modes: left flat-foot stance, then double support after right touchdown.
    The half gait's modes: left flat-foot stance, then double support after right touchdown."""
    left_toe = ("left_toe_out", "left_toe_in")
    return [Mode("left_stance", corner_contacts("left"), knots[0], (0.2, 0.6)),
            Mode("double", left_toe + corner_contacts("right"), knots[1], (0.04, 0.2))]


def bound_joints(prob: DirconProblem, extra=None) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds on the leg joints (knees ≥ KNEE_MIN: a straightening stance knee locked
    against its limit within one coarse interval, one-step error 1.2 rad/s), the base's
    roll/pitch/yaw quaternion entries and the joint rates (|q̇_j| ≤ JOINT_RATE_LIMIT: without it the halt spun the light hip-yaw and
    ankle links at 30–45 rad/s between coarse knots)."""
    s = prob.system
    lo, hi = np.full(s.nq, -np.inf), np.full(s.nq, np.inf)
    for i, n in enumerate(s.q_names):
        for key, b in {**JOINT_BOUNDS, **(extra or {})}.items():
            if n.endswith(key):
                lo[i], hi[i] = -b, b
    for side in ("left", "right"):  # keep the knees off the straight-leg singularity
        lo[s.q_names.index(f"{side}_knee")] = KNEE_MIN
    for n in ("pelvis_qx", "pelvis_qy", "pelvis_qz"):
        i = s.q_names.index(n)
        lo[i], hi[i] = -0.2, 0.2
    prob.program.set_bounds("q", lo, hi)
    vmax = np.r_[np.full(6, np.inf), np.full(s.nv - 6, JOINT_RATE_LIMIT)]
    prob.program.set_bounds("v", -vmax, vmax)
    return lo, hi


def add_force_regularization(prob: DirconProblem, weight: float = FORCE_REG) -> None:
    """A small cost on the contact forces of every mode (keeps flat-foot forces unique)."""
    p = prob.program
    for j in range(len(prob.modes)):
        if prob.sets[j].size:
            p.add_cost(f"force_reg:{prob.modes[j].name}",
                       lambda view, j=j: weight * p.var(f"h:{j}")
                       * ca.sumsqr(view[f"lambda:{j}"]), knots=prob.knots(j))


def add_guards(prob: DirconProblem, implied: dict, *, midpoints: bool = False) -> None:
    """φ ≥ 0 for every inactive unilateral constraint (swing corners, knee limits) at every
    knot whose q is free, except where φ = 0 is implied by the equalities already (given
    in ``implied``: knot ↦ contact names): such an inequality is degenerate (its gradient
    lies in the span of the equalities'), and IPOPT's multipliers grow without bound.
    ``midpoints``: also at every interval's collocation point q_c (the cubic Hermite
    spline's midpoint, which the tracked nominal samples)."""
    s, p = prob.system, prob.program
    for j, m in enumerate(prob.modes):
        inactive = prob.sets[j].inactive_unilateral()
        if midpoints and inactive:
            p.add_constraint(f"guard:mid:{m.name}", lambda view, rows=inactive:
                             s.sym.phi(prob._interval(view.knot)["view"].q)[rows],
                             lower=0.0, upper=np.inf, knots=prob.knots(j)[:-1])
        for k in prob.knots(j):
            if prob._fixed("q", k):
                continue
            skip = {c.index for c in s.contacts if c.name in implied.get(k, ())}
            rows = [i for i in inactive if i not in skip]
            if rows:
                p.add_constraint(f"guard:{m.name}:{k}", lambda view, rows=rows:
                                 s.sym.phi(view.q)[rows], lower=0.0, upper=np.inf, knots=k)


def guard_violation(system, result) -> float:
    """max over knots of the penetration −min φ of the inactive constraints (NumPy)."""
    worst = 0.0
    for piece in result.pieces:
        inactive = [c.index for c in system.contacts if c.name not in piece.active]
        for k in piece.knots:
            worst = max(worst, -float(np.min(system.phi(result.q[k])[inactive])))
    return max(worst, 0.0)


def swing_clearance(prob: DirconProblem, mode: int, side: str, height: float) -> None:
    """Swing-foot corners at least ``height`` above the ground at the mode's middle knot."""
    s, p = prob.system, prob.program
    rows = [c.index for c in s.contacts if c.name in corner_contacts(side)]
    ks = prob.knots(mode)
    mid = ks[len(ks) // 2]
    p.add_constraint(f"clearance:{prob.modes[mode].name}",
                     lambda view: s.sym.phi(view.q)[rows], lower=height, upper=np.inf,
                     knots=mid)


def build_walk(system, *, knots=KNOTS, speed: float = SPEED,
               midpoint_guards: bool = False) -> DirconProblem:
    """The periodic half-gait problem of the module docstring (not yet seeded)."""
    prob = DirconProblem(system, walk_modes(knots), friction="polyhedral", guards=False,
                         step_bounds=(0.01, 0.1), name="biped3d walk")
    p, n = prob.program, system.q_names
    prob.set_total_duration(0.3, 0.7)
    lo, hi = bound_joints(prob)
    x = n.index("pelvis_x")
    lo[x] = hi[x] = 0.0
    p.set_bounds("q", lo, hi, knots=0)
    add_unit_quaternion(prob, knots=(0,))
    last = prob.n_knots - 1
    total = sum((m.knots - 1) * p.var(f"h:{j}") for j, m in enumerate(prob.modes))
    p.add_constraint("speed", p.var("q", last)[x] - p.var("q", 0)[x] - speed * total,
                     lower=0.0, upper=np.inf, knots=0)
    Mq, Mv = mirror_maps(system)
    q_rows = [n.index("pelvis_y"), n.index("pelvis_qz")] + list(range(7, system.nq))
    v_rows = list(range(6, system.nv))
    prob.add_periodicity("mirror", q_map=Mq, v_map=Mv, q_rows=q_rows, v_rows=v_rows,
                         first=0, last=last)
    implied = {0: corner_contacts("right")[:2],           # = the left toe at the end
               prob.knots(1)[0]: corner_contacts("left")[2:]}  # the heel just left flat
    add_guards(prob, implied, midpoints=midpoint_guards)
    swing_clearance(prob, 0, "right", CLEARANCE)
    add_effort_cost(prob)
    return prob


def add_effort_cost(prob: DirconProblem) -> None:
    """∫ uᵀu + ACCEL_PENALTY ‖v̇_joints‖² dt (Simpson) and the force regularization."""
    prob.add_running_cost("effort", lambda v: ca.sumsqr(v.u)
                          + ACCEL_PENALTY * ca.sumsqr(v.vdot[6:]))
    add_force_regularization(prob)


def seed_walk(prob: DirconProblem, rng, noise: float = 1.0, speed: float = SPEED) -> None:
    """The constant standing pose, white-noise inputs (5.5), forces at body weight."""
    durations = [np.mean(m.bounds()) for m in prob.modes]
    prob.seed(rng, noise=noise, durations=durations)
    seed_forces(prob)


def seed_forces(prob: DirconProblem) -> None:
    """Knot and collocation forces guessed as the weight shared by the active normals."""
    s = prob.system
    weight = s.parameters.total_mass * s.parameters.gravity
    for j in range(len(prob.modes)):
        a = prob.sets[j]
        normals = [i for i, r in enumerate(a.rows) if r.kind == "normal"]
        for block in (f"lambda:{j}", f"lambda_c:{j}"):
            g = np.zeros(prob.program.block(block).size)
            g[normals] = weight / len(normals)
            prob.program.set_guess(block, g)


def stepping_guess(prob: DirconProblem, speed: float = SPEED) -> np.ndarray:
    """A kinematic guess for q at every knot (not dynamically consistent): the pelvis
    moving at ``speed``, the stance leg swept back under it with the foot flat, the swing
    leg carried forward from behind with the knee lifted at mid-swing; the end pose is the
    mirror image of the start. Used as the alternative to the constant-pose seed."""
    s = prob.system
    T = sum(np.mean(m.bounds()) for m in prob.modes)
    d = speed * T
    n, p = s.q_names, s.parameters
    leg = p.thigh_length + p.shin_length
    N = prob.n_knots
    Mq, _ = mirror_maps(s)

    def pose(x, left_dx, right_dx, lift=0.0):
        q = np.array(s.nominal_q, float)
        q[0] = x
        for side, dx, extra in (("left", left_dx, 0.0), ("right", right_dx, lift)):
            knee = 0.5 + extra
            hip = -np.arcsin(np.clip(dx / leg, -0.9, 0.9)) - knee / 2
            q[n.index(f"{side}_hip_pitch")] = hip
            q[n.index(f"{side}_knee")] = knee
            q[n.index(f"{side}_ankle_pitch")] = -(hip + knee)
        return q

    start = pose(0.0, 0.3 * d, -0.7 * d)
    end = Mq @ start
    end[0] = d
    Q = np.array([(1 - w) * start + w * end for w in np.linspace(0, 1, N)])
    swing = prob.knots(0)
    for i, k in enumerate(swing):
        w = i / (len(swing) - 1)
        Q[k, n.index("right_knee")] += 0.6 * np.sin(np.pi * w)
        Q[k, n.index("right_hip_pitch")] -= 0.3 * np.sin(np.pi * w)
    # the left sole on the ground in stance; in double support the lowest corner
    for k in range(N):
        Q[k, 2] -= np.min(s.phi(Q[k])[:4] if k in swing else s.phi(Q[k])[:8])
    return Q


def solve_walk(system, rng, *, knots=KNOTS, options=None, speed: float = SPEED,
               guess: str = "constant", midpoint_guards: bool = False):
    """Build, seed (``guess``: "constant" pose with white-noise inputs, 5.5, or the
    kinematic "stepping" guess) and solve; returns the result and (wall, CPU) seconds."""
    prob = build_walk(system, knots=knots, speed=speed, midpoint_guards=midpoint_guards)
    seed_walk(prob, rng, speed=speed)
    if guess == "stepping":
        Q = stepping_guess(prob, speed)
        T = sum(np.mean(m.bounds()) for m in prob.modes)
        V = np.zeros((prob.n_knots, system.nv))
        V[:, 6:] = np.gradient(Q[:, 7:], T / (prob.n_knots - 1), axis=0)
        V[:, 0] = speed
        prob.set_initial_guess(q=Q, v=V)
    t0, c0 = time.perf_counter(), time.process_time()
    result = prob.solve({"raise_on_failure": False, "max_iter": 3000, **(options or {})})
    return result, (time.perf_counter() - t0, time.process_time() - c0)


def checkpoint_name(kind: str, seed: int, knots, midpoint_guards: bool) -> str:
    """The checkpoint stem of a biped3d plan: what was solved (seed, knots per mode, guard
    placement) is in the name, so a run reloads only the program it would solve."""
    return (f"biped3d_{kind}_seed{seed}_{'x'.join(str(k) for k in knots)}"
            f"{'_midpoint_guards' if midpoint_guards else ''}")


def planned_gait(system, seed: int, *, knots=KNOTS, midpoint_guards: bool = False,
                 checkpoints=None, resume: bool = False):
    """The gait from the kinematic stepping guess (:func:`solve_walk`, generator seeded
    with ``seed``). With ``checkpoints`` (a folder) it is saved there; with ``resume`` a
    gait an earlier biped3d run saved there for the same seed, knots and guards is loaded
    instead of solved. Returns (result, (wall, CPU) s, or None when loaded)."""
    path = None if checkpoints is None else Path(checkpoints) / checkpoint_name(
        "gait", seed, knots, midpoint_guards)
    return load_or_solve(path, system, lambda: solve_walk(
        system, np.random.default_rng(seed), knots=knots, guess="stepping",
        midpoint_guards=midpoint_guards), resume)


def solved_times(ctx, result, wall, what: str) -> tuple:
    """``wall`` ((wall, CPU) s of :func:`planned_gait` or ``planned_halt``), or, for a
    plan loaded from the checkpoints (``wall`` None), the build and solve time the run that
    solved it recorded (CPU unknown: nan), said in the report's notes."""
    if wall is not None:
        return wall
    ctx.notes.append(f"{what} was loaded from the checkpoints; its times are those of the "
                     "run that solved it")
    return result.program.build_time_s + result.program.solve_time_s, float("nan")


def gait_numbers(system, result, samples: int = 400) -> dict:
    """Speed and the mechanical cost of transport (5.4.1: ∫|work| dt / (M g d)) on the
    cubic interpolation, and the quaternion norm error at the knots."""
    t = np.linspace(result.t[0], result.t[-1], samples)
    Q, V, U = result.interpolate(t)
    d = result.q[-1, 0] - result.q[0, 0]
    return {"speed_mps": float(d / result.duration),
            "cost_of_transport": cost_of_transport(system, t, Q, V, U[:-1]),
            "quaternion_norm_error": quaternion_norm_error(system, result.q),
            "half_period_s": float(result.duration),
            "step_length_m": float(d)}


def run(ctx: StudyRun) -> None:
    system = build_model("biped3d")
    n_seeds = 1 if ctx.quick else 5
    knots = QUICK_KNOTS if ctx.quick else KNOTS
    mid = QUICK_MIDPOINT_GUARDS and ctx.quick
    ctx.parameters.update(knots_per_mode=list(knots), min_speed_mps=SPEED, seeds=n_seeds,
                          midpoint_guards=mid,
                          cost="∫ uᵀu + 1e-2 ‖v̇_joints‖² dt + 1e-4 ∫ ‖λ‖² dt",
                          friction="polyhedral, 4 directions, μ = 1",
                          clearance_m=CLEARANCE, modes="left flat stance; right flat + "
                          "left toe double support; mirrored")
    # the stepping-guess gait is checkpointed: biped3d-halt and biped3d-tracked reload it
    # with --resume from a folder holding this run's checkpoints
    best, wall = planned_gait(system, ctx.seed, knots=knots, midpoint_guards=mid,
                              checkpoints=ctx.checkpoint_dir, resume=ctx.resume)
    wall = solved_times(ctx, best, wall, "the stepping-guess gait")
    results = [(best, wall)]
    for seed in range(n_seeds):
        r, w = solve_walk(system, np.random.default_rng(ctx.seed + 1 + seed), knots=knots,
                          midpoint_guards=mid)
        results.append((r, w))
        record_seed(ctx, seed, r)
    converged = [r for r, _ in results[1:] if r.success]
    ctx.metric("seeds_converged", len(converged))
    ctx.metric("seeds_tried", n_seeds)
    ctx.metric("stepping_guess_cost", best.objective)
    ctx.check("seeds_converged", len(converged) >= 1,
              f"{len(converged)} of {n_seeds} constant-pose, white-noise seeds converged")
    ok = [rw for rw in results if rw[0].success]
    best, wall = min(ok or results[:1], key=lambda rw: rw[0].objective)
    report_gait(ctx, system, best, wall, knots)
    best.save(ctx.out / "gait")


def report_gait(ctx, system, best, wall, knots) -> None:
    """Metrics and independent checks shared by the walk and the halt."""
    if not best.success:
        best.save(ctx.out / "failed_last_iterate")
    chk = best.check()
    g = gait_numbers(system, best)
    for k, v in g.items():
        ctx.metric(k, v)
    ctx.metric("cost", best.objective)
    record_check(ctx, best, chk)
    ctx.metric("solve_wall_time_s", wall[0])
    ctx.metric("build_and_solve_cpu_s", wall[1])
    ctx.check("solved", best.success, f"IPOPT status {best.status.value}")
    ctx.metric("guard_violation", guard_violation(system, best))
    ctx.check("guards", guard_violation(system, best) < 1e-6,
              f"max penetration of inactive corners and knee limits at knots "
              f"{guard_violation(system, best):.1e}")
    fine = min(knots) >= min(KNOTS)
    ctx.check("quaternion_norm", g["quaternion_norm_error"] < (1e-4 if fine else 1e-3),
              f"max |‖quat‖ − 1| at knots {g['quaternion_norm_error']:.2e} (pinned at "
              f"knot 0, O(h⁴) elsewhere)")
    # quick (8 + 4 knots, h ≈ 0.04 s): measured 0.076
    check_integration(ctx, chk, 2e-2 if fine else 0.1)
    _plot(ctx, best)


def _plot(ctx, result) -> None:
    import matplotlib.pyplot as plt

    t = np.linspace(result.t[0], result.t[-1], 300)
    Q, _, U = result.interpolate(t)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    names = result.q_names
    for i in (0, 1, 2):
        axes[0].plot(t, Q[:, i], label=names[i])
    for i, n in enumerate(names):
        if n.startswith("left"):
            axes[1].plot(t, Q[:, i], label=n)
    for i in range(U.shape[1]):
        axes[2].plot(t, U[:, i], lw=0.8)
    axes[0].set(xlabel="t (s)", ylabel="m", title="pelvis position")
    axes[1].set(xlabel="t (s)", ylabel="rad", title="left leg joints (cubic spline)")
    axes[2].set(xlabel="t (s)", ylabel="N·m", title="inputs (first-order hold)")
    for ax in axes:
        for p in result.pieces[1:]:
            ax.axvline(result.t[p.knots[0]], color="k", lw=0.5, ls=":")
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=6)
    ctx.figure(fig, "gait", "one half-period; dotted lines are the mode switches")


STUDY = Study(name="biped3d-walk",
              description="periodic 3D biped walking over 1 m/s by hybrid DIRCON (5.4.3)",
              run=run)
