"""Benchmark: direct collocation (3.14)–(3.17) against pydrake's DirectCollocation.

The same cart-pole swing-up (our cart-pole model exported to URDF and parsed by Drake, so
both solve the same dynamics): from hanging at rest to upright at rest in T = 2 s, cost
∫ u² dt by the trapezoid rule (Drake's quadrature), N knots, the same IPOPT options, the
same initial guess (states linear from start to goal, zero input), in the same run. Times
are medians over repeats: construction of the program apart from the solve. Then our
method alone for N = 25 … 400: solve time and peak memory (each N in a fresh process),
and the fitted growth exponent of the solve time.

pydrake is a peer for measurement only (pip install drake into /tmp/venv), never a
dependency of contactopt; if it cannot be imported, the output says so.

The five-link gait (issue 5's goal: build and solve in ≤ 5 s): the five-link-walk study's
problem (3 modes × 10 knots, white-noise seeds 0–2) solved by its ``solve_gait``, each
seed in a fresh process (so every run pays the one-time symbolic work), repeated; wall
and CPU time of build and solve, iterations, cost, the load average around each run, and
the same with IPOPT's exact Hessian for comparison. ``--five-link`` runs only this part
and adds it to the existing JSON under ``five_link_gait``.

    /tmp/venv/bin/python bench/collocation.py [--quick] [--five-link]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from contactopt.robots import build_model
from contactopt.trajopt.collocation import DirectCollocation
from contactopt.trajopt.solve import IPOPT_DEFAULTS

T = 2.0
X0, XF = np.zeros(4), np.array([0.0, np.pi, 0.0, 0.0])
IPOPT = {k: v for k, v in IPOPT_DEFAULTS.items() if k != "print_level"}
OUT = Path(__file__).parent / "results" / "collocation.json"


def ours(N: int):
    """Build and solve our swing-up; returns (build_s, solve_s, cost, iterations)."""
    t0 = time.perf_counter()
    system = build_model("cart-pole")
    prob = DirectCollocation(system, N, duration=T)
    prob.set_initial_state(X0[:2], X0[2:])
    prob.set_final_state(XF[:2], XF[2:])
    prob.add_running_cost("effort", lambda v: ca.sumsqr(v.u), quadrature="trapezoid")
    prob.program.set_guess("q", np.linspace(X0[:2], XF[:2], N))
    prob.build()
    r = prob.solve({"plugin_options": {"print_level": 0}})
    total = time.perf_counter() - t0
    return total - r.program.solve_time_s, r.program.solve_time_s, r.objective, \
        r.program.iterations


def drake(N: int):
    """The same problem with pydrake (None if pydrake is missing)."""
    from pydrake.all import (DirectCollocation as DrakeDirCol, IpoptSolver,
                             MultibodyPlant, Parser, PiecewisePolynomial, SolverOptions)

    from contactopt.model.urdf_export import to_urdf

    t0 = time.perf_counter()
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(to_urdf(build_model("cart-pole").tree), "urdf")
    plant.AddJointActuator("force", plant.GetJointByName("x"))  # B = [1, 0]ᵀ as ours
    plant.Finalize()
    context = plant.CreateDefaultContext()
    h = T / (N - 1)
    dircol = DrakeDirCol(plant, context, num_time_samples=N, minimum_time_step=h,
                         maximum_time_step=h,
                         input_port_index=plant.get_actuation_input_port().get_index())
    dircol.AddEqualTimeIntervalsConstraints()
    prog = dircol.prog()
    prog.AddBoundingBoxConstraint(X0, X0, dircol.initial_state())
    prog.AddBoundingBoxConstraint(XF, XF, dircol.final_state())
    u = dircol.input()
    dircol.AddRunningCost(u.dot(u))
    dircol.SetInitialTrajectory(PiecewisePolynomial(),
                                PiecewisePolynomial.FirstOrderHold([0.0, T],
                                                                   np.c_[X0, XF]))
    solver, options = IpoptSolver(), SolverOptions()
    for k, v in {**IPOPT, "print_level": 0}.items():
        options.SetOption(IpoptSolver.id(), k, v)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    result = solver.Solve(prog, None, options)
    solve = time.perf_counter() - t1
    if not result.is_success():
        raise RuntimeError(f"pydrake DirectCollocation failed: {result.get_solution_result()}")
    return build, solve, float(result.get_optimal_cost()), None


def head_to_head(N: int, repeats: int) -> dict:
    row = {"N": N}
    runs = [ours(N) for _ in range(repeats)]
    row.update(ours_build_s=float(np.median([r[0] for r in runs])),
               ours_solve_s=float(np.median([r[1] for r in runs])), ours_cost=runs[0][2],
               ours_iterations=runs[0][3])
    try:
        runs = [drake(N) for _ in range(repeats)]
    except ImportError as err:
        row["drake"] = f"pydrake could not be imported: {err}"
        return row
    row.update(drake_build_s=float(np.median([r[0] for r in runs])),
               drake_solve_s=float(np.median([r[1] for r in runs])), drake_cost=runs[0][2])
    row["solve_ratio"] = row["drake_solve_s"] / row["ours_solve_s"]
    row["total_ratio"] = ((row["drake_build_s"] + row["drake_solve_s"])
                          / (row["ours_build_s"] + row["ours_solve_s"]))
    row["cost_relative_difference"] = abs(row["ours_cost"] - row["drake_cost"]) / \
        row["drake_cost"]
    return row


def one_size(N: int) -> dict:
    """Run in a fresh process: our build/solve time and peak resident memory. The peak
    mark is reset after the imports (Linux ``clear_refs``), so the delta is what the
    problem took; where that is not possible, the process's lifetime peak is used."""
    base = _rss_mb("VmRSS")
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    build, solve, cost, iters = ours(N)
    peak = _rss_mb("VmHWM")
    return {"N": N, "build_s": build, "solve_s": solve, "cost": cost, "iterations": iters,
            "peak_rss_mb": peak, "baseline_rss_mb": base,
            "peak_delta_mb": max(peak - base, 1e-3)}


def _rss_mb(field: str) -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return float(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def scaling(sizes) -> list[dict]:
    rows = []
    for N in sizes:
        out = subprocess.run([sys.executable, __file__, "--one", str(N)], check=True,
                             capture_output=True, text=True).stdout
        rows.append(json.loads(out.strip().splitlines()[-1]))
        print(f"  N={N:4d}  build {rows[-1]['build_s']:.3f} s  solve {rows[-1]['solve_s']:.3f}"
              f" s  peak +{rows[-1]['peak_delta_mb']:.1f} MB  iterations {rows[-1]['iterations']}",
              flush=True)
    return rows


FIVE_LINK_SEEDS = (0, 1, 2)


def five_link_one(seed: int, hessian: str) -> dict:
    """One five-link gait solve (in a fresh process): build and solve, wall and CPU.
    ``hessian``: "study" (the study's L-BFGS, exact-Hessian fallback) or an IPOPT
    ``hessian_approximation`` value (no fallback)."""
    from contactopt.studies.five_link_walk import solve_gait

    system = build_model("five-link-biped")
    load = os.getloadavg()[0]
    opts = None if hessian == "study" else {"plugin_options":
                                            {"hessian_approximation": hessian}}
    result, (wall, cpu), attempts = solve_gait(system, np.random.default_rng(seed),
                                               options=opts)
    p = result.program
    return {"seed": seed, "hessian": hessian, "attempts": attempts,
            "status": result.status.value, "cost": result.objective,
            "iterations": sum(a[2] for a in attempts), "wall_s": wall, "cpu_s": cpu,
            "solve_s": p.solve_time_s, "build_s": wall - p.solve_time_s,
            "load_before": load, "load_after": os.getloadavg()[0]}


def five_link(repeats: int, exact: bool = True) -> dict:
    """The gait for every seed, ``repeats`` times each in fresh processes; medians."""
    runs = {"study": [], "exact": []}
    for hessian, n in (("study", repeats), ("exact", 1 if exact else 0)):
        for _ in range(n):
            for seed in FIVE_LINK_SEEDS:
                out = subprocess.run([sys.executable, __file__, "--five-link-one", str(seed),
                                      hessian], check=True, capture_output=True,
                                     text=True).stdout
                row = json.loads(out.strip().splitlines()[-1])
                runs[hessian].append(row)
                print(f"  five-link seed {seed} ({hessian} Hessian): {row['status']}, "
                      f"J = {row['cost']:.4f}, {row['iterations']} iterations, wall "
                      f"{row['wall_s']:.2f} s (build {row['build_s']:.2f}), CPU "
                      f"{row['cpu_s']:.2f} s, load {row['load_before']:.1f}", flush=True)
    body = {"problem": "five-link-walk gait, 3 modes × 10 knots, white-noise seeds "
                       f"{list(FIVE_LINK_SEEDS)}, each in a fresh process; 'study': its "
                       "solve_gait (L-BFGS, exact-Hessian fallback), 'exact': exact "
                       "Hessian only; wall_s and cpu_s include the build (build_s)",
            "goal_s": 5.0, "repeats": repeats}
    for hessian, rows in runs.items():
        if rows:
            body[hessian] = {
                "runs": rows,
                **{f"median_{k}": float(np.median([r[k] for r in rows]))
                   for k in ("wall_s", "cpu_s", "build_s", "solve_s", "iterations",
                             "load_before")},
                "costs": sorted({round(r["cost"], 4) for r in rows}),
                "all_solved": all(r["status"] == "solved" for r in rows)}
    return body


def growth(rows, key) -> float:
    N = np.array([r["N"] for r in rows], float)
    return float(np.polyfit(np.log(N), np.log([r[key] for r in rows]), 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--five-link", action="store_true",
                    help="only the five-link gait, added to the existing JSON")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--five-link-one", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one_size(args.one)))
        return 0
    if args.five_link_one:
        print(json.dumps(five_link_one(int(args.five_link_one[0]), args.five_link_one[1])))
        return 0
    if args.five_link:
        body = json.loads(OUT.read_text()) if OUT.exists() else {"benchmark": "collocation"}
        body["five_link_gait"] = _five_link_report(1 if args.quick else 3, not args.quick)
        OUT.parent.mkdir(exist_ok=True)
        OUT.write_text(json.dumps(body, indent=2) + "\n")
        print("wrote", OUT)
        return 0
    repeats = 1 if args.quick else 3
    print("head to head (median of", repeats, "):", flush=True)
    h2h = [head_to_head(N, repeats) for N in ((25,) if args.quick else (25, 50, 100))]
    for r in h2h:
        print("  " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                               for k, v in r.items()), flush=True)
    print("scaling of our collocation:", flush=True)
    rows = scaling((25, 50, 100) if args.quick else (25, 50, 100, 200, 400))
    body = {"benchmark": "collocation", "machine": platform.platform(),
            "python": platform.python_version(), "load_average": os.getloadavg(),
            "problem": "cart-pole swing-up, T = 2 s, ∫u² trapezoid, same IPOPT options",
            "ipopt": IPOPT, "head_to_head": h2h, "scaling": rows,
            "solve_time_growth_exponent": growth(rows, "solve_s"),
            "build_time_growth_exponent": growth(rows, "build_s"),
            "memory_growth_exponent": growth(rows, "peak_delta_mb"),
            "five_link_gait": _five_link_report(repeats, not args.quick)}
    print(f"growth exponents: solve {body['solve_time_growth_exponent']:.2f}, build "
          f"{body['build_time_growth_exponent']:.2f}, memory "
          f"{body['memory_growth_exponent']:.2f}")
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(body, indent=2) + "\n")
    print("wrote", OUT)
    return 0


def _five_link_report(repeats: int, exact: bool) -> dict:
    print(f"five-link gait ({repeats} repeats of seeds {list(FIVE_LINK_SEEDS)}):", flush=True)
    body = five_link(repeats, exact)
    lm = body["study"]
    print(f"  median wall {lm['median_wall_s']:.2f} s, CPU {lm['median_cpu_s']:.2f} s "
          f"(goal ≤ {body['goal_s']:g} s), load {lm['median_load_before']:.1f}", flush=True)
    return body


if __name__ == "__main__":
    sys.exit(main())
