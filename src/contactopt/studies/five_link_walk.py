"""five-link-walk: a periodic walking gait of the five-link biped by hybrid DIRCON (5.1.2).

The problem of MODELS.md: three modes (left stance, right stance, left stance), 10 knots
each, every time step in [0.01, 0.3] s, total duration in [1, 2] s, step length 0.3 m
(the stance foot's relative x offset moves 0.3 m at the first touchdown), |u| ≤ 150,
torso pitch within ±0.05 rad, cost ∫ uᵀ(10 I)u + vᵀv dt. Touchdowns are inelastic impacts
(5.10)–(5.11); the swing foot and the knee limits are guards (φ ≥ 0).

Periodicity by the left/right map M (swap the legs' joints, keep z and pitch; x free): the
post-impact state of each mode is M times the previous mode's, and the last mode ends in M
times the second mode's end. These three conditions are independent; a fourth (end of
mode 0 against end of mode 1) would be implied by them through the symmetric impact law and
make the constraint Jacobian rank deficient.

Robustness (5.5): every solve starts from the constant nominal pose and white-noise inputs.

IPOPT runs with a limited-memory (L-BFGS) Hessian (``IPOPT_OPTIONS``): with the exact SX
Hessian (1.5 M instructions, ~8 ms per evaluation, 3–4 s to build symbolically) IPOPT
needed 2–3 inertia-correcting factorizations per iteration (the equality Jacobian has
10 dependent rows at the optimum, 4 at the guess: the mirror closures repeat the stance
rows of the touchdown knots; leaving the implied base rows out of the closures made the
exact-Hessian solve diverge) and took 56–212 iterations at ~28 ms of CPU each; L-BFGS takes 188–216 iterations
at ~17 ms to the same optimum (J = 688.47 on seeds 0–2), and no Hessian is built.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..robots import build_model
from ..trajopt.dircon import DirconProblem, Mode
from ._dircon import check_integration, record_check, record_seed
from .contract import Study, StudyRun

STEP_LENGTH = 0.3
KNOTS = 10
# measured in the module docstring (bench/collocation.py --five-link repeats it)
IPOPT_OPTIONS = {"hessian_approximation": "limited-memory"}


def mirror_map(system) -> np.ndarray:
    """The left/right map M on q (and v): legs swapped, base unchanged."""
    names = list(system.q_names)
    M = np.zeros((len(names), len(names)))
    for i, n in enumerate(names):
        other = n.replace("left", "@").replace("right", "left").replace("@", "right")
        M[i, names.index(other)] = 1.0
    return M


def build_gait(system, *, knots: int = KNOTS, friction: str = "cone") -> DirconProblem:
    """The three-mode periodic gait problem of the module docstring (not yet seeded)."""
    modes = [Mode("left_stance", ("left_foot",), knots, (0.1, 1.0)),
             Mode("right_stance", ("right_foot",), knots, (0.1, 1.0)),
             Mode("left_stance_2", ("left_foot",), knots, (0.1, 1.0))]
    prob = DirconProblem(system, modes, friction=friction, step_bounds=(0.01, 0.3),
                         name="five-link walk")
    prob.set_total_duration(1.0, 2.0)
    p = prob.program
    p.set_bounds("offset:0", 0.0, 0.0)
    p.add_constraint("step_length", prob.offset(1) - prob.offset(0), lower=STEP_LENGTH,
                     upper=STEP_LENGTH, knots=0)
    p.set_bounds("u", -150.0, 150.0)
    pitch = system.q_names.index("torso_pitch")
    lo, hi = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    lo[pitch], hi[pitch] = -0.05, 0.05
    p.set_bounds("q", lo, hi)
    M = mirror_map(system)
    rows = [i for i, n in enumerate(system.q_names) if n != "torso_x"]
    first = [prob.knots(j)[0] for j in range(3)]
    last = [prob.knots(j)[-1] for j in range(3)]
    for name, a, b in (("symmetry:start:1", first[0], first[1]),
                       ("symmetry:start:2", first[1], first[2]),
                       ("symmetry:end:2", last[1], last[2])):
        prob.add_periodicity(name, q_map=M, v_map=M, q_rows=rows, first=a, last=b)
    prob.add_running_cost("effort", lambda v: 10.0 * ca.sumsqr(v.u) + ca.sumsqr(v.v))
    return prob


def seed_gait(prob: DirconProblem, rng, noise: float = 1.0) -> None:
    """Constant nominal pose, white-noise inputs, stance forces at body weight (5.5)."""
    s = prob.system
    prob.seed(rng, noise=noise, durations=[0.5, 0.5, 0.5])
    weight = s.parameters.gravity * (s.parameters.torso_mass + 2 * s.parameters.thigh_mass
                                     + 2 * s.parameters.shin_mass)
    for j in range(len(prob.modes)):
        normal = prob.sets[j].index(f"{prob.modes[j].active[0]}:n")
        for block in (f"lambda:{j}", f"lambda_c:{j}"):
            g = np.zeros(prob.program.block(block).size)
            g[normal] = weight
            prob.program.set_guess(block, g)


def step_length(result) -> float:
    """Forward distance between the two stance feet of the half gait."""
    return float(result.pieces[1].offset[0] - result.pieces[0].offset[0])


def solve_gait(system, rng, *, knots: int = KNOTS, options=None):
    """Build and solve the gait from a seeded guess: first with ``IPOPT_OPTIONS``
    (L-BFGS), and if that fails, again from the same guess with the exact Hessian
    (``options`` may set either through its ``plugin_options``; naming
    ``hessian_approximation`` there disables the fallback). Returns (result, (wall s,
    CPU s) of the build and every attempt, attempts: [(hessian, status, iterations)])."""
    options = dict(options or {})
    given = dict(options.pop("plugin_options", None) or {})
    plugin = {**IPOPT_OPTIONS, **given}
    first = plugin["hessian_approximation"]
    tries = [first] + (["exact"] if "hessian_approximation" not in given else [])
    t0, c0 = time.perf_counter(), time.process_time()
    prob = build_gait(system, knots=knots)
    seed_gait(prob, rng)
    attempts = []
    for hessian in tries:
        result = prob.solve({"raise_on_failure": False, "max_iter": 3000, **options,
                             "plugin_options": {**plugin, "hessian_approximation": hessian}})
        attempts.append((hessian, result.status.value, result.program.iterations))
        if result.success:
            break
    return result, (time.perf_counter() - t0, time.process_time() - c0), attempts


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    system = build_model("five-link-biped")
    n_seeds = 1 if ctx.quick else 5
    knots = 6 if ctx.quick else KNOTS
    ctx.parameters.update(knots_per_mode=knots, step_length=STEP_LENGTH, seeds=n_seeds,
                          cost="∫ 10 uᵀu + vᵀv dt", friction="cone μ²λ_N² ≥ λ_T²")
    results = []
    for seed in range(n_seeds):
        r, wall, attempts = solve_gait(system, np.random.default_rng(ctx.seed + seed),
                                       knots=knots)
        results.append((r, wall))
        record_seed(ctx, seed, r)
        ctx.metric(f"seed_{seed}_attempts", [list(a) for a in attempts])
        ctx.metric(f"seed_{seed}_build_and_solve_wall_s", wall[0])
        ctx.metric(f"seed_{seed}_build_and_solve_cpu_s", wall[1])
    ctx.metric("build_and_solve_wall_s_median", float(np.median([w[0] for _, w in results])))
    ctx.metric("build_and_solve_cpu_s_median", float(np.median([w[1] for _, w in results])))
    converged = [(r, w) for r, w in results if r.success]
    ctx.metric("seeds_converged", len(converged))
    ctx.metric("seeds_tried", n_seeds)
    ctx.check("seeds_converged", len(converged) >= max(1, n_seeds - 1),
              f"{len(converged)} of {n_seeds} white-noise seeds converged")
    best, wall = min(converged or results, key=lambda rw: rw[0].objective)
    if not best.success:
        best.save(ctx.out / "failed_last_iterate")
    chk = best.check()
    ctx.metric("cost", best.objective)
    ctx.metric("step_length", step_length(best))
    ctx.metric("duration_s", best.duration)
    record_check(ctx, best, chk)
    ctx.metric("solve_wall_time_s", wall[0])
    ctx.metric("build_and_solve_cpu_s", wall[1])
    ctx.check("step_length", abs(step_length(best) - STEP_LENGTH) < 1e-6,
              f"stance foot moved {step_length(best):.6f} m")
    check_integration(ctx, chk, 1e-2 if knots >= KNOTS else 5e-2, "; the gait is unstable")
    best.save(ctx.out / "gait")
    _plot(ctx, best, plt)


def _plot(ctx, result, plt) -> None:
    t = np.linspace(result.t[0], result.t[-1], 300)
    Q, _, U = result.interpolate(t)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    names = result.q_names
    for i, n in enumerate(names[3:], start=3):
        axes[0].plot(t, Q[:, i], label=n)
    axes[0].set(xlabel="t (s)", ylabel="joint angle (rad)", title="joints (cubic spline)")
    for i in range(U.shape[1]):
        axes[1].plot(t, U[:, i], label=f"u{i}")
    axes[1].set(xlabel="t (s)", ylabel="torque (N·m)", title="inputs (first-order hold)")
    for ax in axes:
        for p in result.pieces[1:]:
            ax.axvline(result.t[p.knots[0]], color="k", lw=0.5, ls=":")
        ax.legend(fontsize=7)
    ctx.figure(fig, "gait", "the periodic gait; dotted lines are the touchdowns")


STUDY = Study(name="five-link-walk",
              description="periodic 3-mode five-link biped gait by hybrid DIRCON (5.1.2)",
              run=run)
