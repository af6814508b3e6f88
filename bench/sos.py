"""Benchmark of the SOS engine against Drake's MathematicalProgram, same solver, same run.

Three programs, each built and solved by both (Clarabel in both):

- ``lyapunov``: a degree-4 Lyapunov function for the 5-state odd cubic system
  ẋ = −x − |x|²x + S(x)x (S(x) a skew-symmetric matrix of random quadratic forms):
  V − ε|x|² and −V̇ − ε|x|² SOS, V of even degree;
- ``roa_bisection``: 12 bisection probes on ρ for ẋ = −x + |x|²x + S(x)x in 3 states with
  V = |x|²/2 (from the Lyapunov equation; the exact best level is ρ = 1/2), each probe the
  slack form of (*) in contactopt.sos.roa with an even degree-4 multiplier;
- ``gram6``: the SOS bound p ≥ t|y|⁶ of a random sextic form in 6 variables (a dense
  56 × 56 Gram matrix: no symmetry to exploit).

Both engines get identical programs (same monomial bases). Ours splits Gram matrices
by sign symmetry (exact); Drake does not.

Times: build (program construction + transcription), solve (the solver call), end to end
(ours includes the independent check() of every certificate). Medians over ``--reps``.
Our Clarabel runs use the faer KKT solver (our default); Drake's bundled Clarabel does
not accept that option, so we also time ours with Clarabel's default (qdldl) — the
same-settings comparison. Writes bench/results/sos.json.

    python bench/sos.py [--reps 3] [--quick]
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from contactopt.sos import CheckOptions, SolveOptions, SolveStatus, SosProgram, variables
from contactopt.sos.polynomial import Poly, variable
from contactopt.sos.roa import lie_derivative

EPS = 1e-3
PROBES = 12
N_LYAP, N_ROA = 5, 3


def couplings(n: int, seed: int) -> np.ndarray:
    """C[i, j] symmetric n × n matrices with C[j, i] = −C[i, j]: S(x)_ij = xᵀ C[i, j] x is a
    skew-symmetric matrix of quadratic forms, so xᵀ S(x) x = 0."""
    rng = np.random.default_rng(seed)
    c = np.zeros((n, n, n, n))
    for i in range(n):
        for j in range(i + 1, n):
            m = rng.uniform(-1, 1, size=(n, n))
            c[i, j] = 0.5 * (m + m.T)
            c[j, i] = -c[i, j]
    return c


def dynamics(n: int, sign: float, seed: int) -> tuple[tuple, list[Poly], Poly]:
    """ẋ = −x + sign·|x|² x + S(x) x (odd in x).

    V = |x|² gives V̇ = −2|x|² + 2 sign |x|⁴: globally stable for sign = −1, and for
    sign = +1 the best level of V = |x|²/2 is 1/2."""
    names = tuple(f"x{i}" for i in range(n))
    x = variables(names)
    c = couplings(n, seed)
    sq = sum((xi ** 2 for xi in x), Poly.constant(0.0, names))
    f = []
    for i in range(n):
        fi = -x[i] + sign * sq * x[i]
        for j in range(n):
            if j != i:
                form = sum((c[i, j, k, m] * x[k] * x[m] for k in range(n) for m in range(n)),
                           Poly.constant(0.0, names))
                fi = fi + form * x[j]
        f.append(fi)
    return names, f, sq


def even_basis(n: int, degree: int, min_degree: int = 0) -> np.ndarray:
    """Monomials of even total degree: the systems below are odd (f(−x) = −f(x)), so V and λ
    may be taken even without loss. The same bases are given to Drake."""
    from contactopt.sos.monomials import monomial_basis

    b = monomial_basis(n, degree, min_degree)
    return b[b.sum(axis=1) % 2 == 0]


def gram6_poly(seed: int = 0) -> tuple[tuple, Poly]:
    """A random sextic form in 6 variables (Σ y_i⁶ + 0.1·random): its Newton basis is the
    56 cubic monomials; the program bounds p(y) ≥ t·|y|⁶ (the form's minimum on the sphere
    when p − t|y|⁶ is SOS)."""
    from contactopt.sos.monomials import monomials_of_degree

    names = tuple(f"y{i}" for i in range(6))
    rng = np.random.default_rng(seed)
    sextic = monomials_of_degree(6, 6)
    p = Poly(names, sextic, 0.1 * rng.uniform(-1, 1, size=sextic.shape[0]))
    for i in range(6):
        p = p + variable(names[i], names) ** 6
    return names, p


def gram6_norm(names) -> Poly:
    return sum((variable(v, names) ** 2 for v in names), Poly.constant(0.0, names)) ** 3


# ---------------------------------------------------------------------------- ours
def ours_lyapunov(opts):
    names, f, sq = dynamics(N_LYAP, -1.0, 0)
    t0 = time.perf_counter()
    prog = SosProgram("lyapunov")
    V = prog.new_free_poly(names, 4, basis=even_basis(len(names), 4, 2), name="V")
    prog.add_sos(V - EPS * sq, name="V pos")
    prog.add_sos(-lie_derivative(V, f, names) - EPS * sq, name="Vdot neg")
    build = time.perf_counter() - t0
    return [_solve_ours(prog, opts, build)]


def ours_roa(opts):
    names, f, sq = dynamics(N_ROA, +1.0, 1)
    V = 0.5 * sq
    vdot, sq3 = lie_derivative(V, f, names), sq ** 3
    sq3v = sq3 * V
    lo, hi, out = 0.0, 1.0, []
    for _ in range(PROBES):
        rho = 0.5 * (lo + hi)
        t0 = time.perf_counter()
        prog = SosProgram("roa")
        lam = prog.new_free_poly(names, 4, basis=even_basis(len(names), 4), name="lambda")
        gamma = prog.new_scalar("gamma")
        prog.add_inequality(gamma + 1.0)
        prog.add_sos(sq3v - rho * sq3 - lam * vdot, slack=gamma, name="roa")
        prog.minimize(gamma)
        build = time.perf_counter() - t0
        rec = _solve_ours(prog, opts, build, require_exact=True)
        rec["claimed"] = rec["status"] in ("solved", "inaccurate") and rec["objective"] < 0
        ok = rec["claimed"] and rec["valid"]
        rec["rho"], rec["feasible"] = rho, ok
        lo, hi = (rho, hi) if ok else (lo, rho)
        out.append(rec)
    out[-1]["rho_certified"] = lo
    return out


def ours_gram6(opts):
    names, p = gram6_poly()
    t0 = time.perf_counter()
    prog = SosProgram("gram6")
    t = prog.new_scalar("t")
    prog.add_sos(p - t * gram6_norm(names), name="p - t|y|^6")
    prog.maximize(t)
    build = time.perf_counter() - t0
    return [_solve_ours(prog, opts, build)]


def _solve_ours(prog, opts, build, require_exact=False):
    from contactopt.sos.backends import run_backend
    from contactopt.sos.certificate import SosResult
    from contactopt.sos.conic import transcribe

    t0 = time.perf_counter()
    conic = transcribe(prog)
    build += time.perf_counter() - t0
    raw = run_backend(conic, opts)
    res = SosResult.from_solve(prog, conic, raw, build)
    t1 = time.perf_counter()
    report = res.check(CheckOptions(require_exact=require_exact, samples=200))
    check = time.perf_counter() - t1
    return {"build_s": build, "solve_s": raw.solve_time_s, "check_s": check,
            "status": res.status.value, "objective": res.objective, "valid": report.valid,
            "reported_solved": res.status is SolveStatus.SOLVED,
            "claimed": res.status is SolveStatus.SOLVED,
            "size": [conic.n, conic.m]}


# ---------------------------------------------------------------------------- drake
def _drake_poly(p: Poly, x, coeff=None):
    """Our numeric Poly as a pydrake Polynomial over indeterminates x."""
    from pydrake.all import Monomial, Polynomial

    terms = {}
    for row, c in zip(p.exps, p.const):
        terms[Monomial({x[j]: int(e) for j, e in enumerate(row) if e})] = float(c)
    return Polynomial(terms)


def _drake_dynamics(n, sign, seed, x):
    from pydrake.all import Polynomial

    c = couplings(n, seed)
    xs = [Polynomial(x[i]) for i in range(n)]
    sq = sum((xi * xi for xi in xs), Polynomial(0))
    f = []
    for i in range(n):
        fi = -xs[i] + sign * sq * xs[i]
        for j in range(n):
            if j != i:
                form = sum((c[i, j, k, m] * xs[k] * xs[m] for k in range(n) for m in range(n)),
                           Polynomial(0))
                fi = fi + form * xs[j]
        f.append(fi)
    return f, sq


def _drake_free_poly(prog, x, basis_rows):
    from pydrake.all import Monomial, Polynomial, Variables

    basis = [Monomial({x[j]: int(e) for j, e in enumerate(row) if e}) for row in basis_rows]
    c = prog.NewContinuousVariables(len(basis), "c")
    return Polynomial(sum(c[k] * m.ToExpression() for k, m in enumerate(basis)), Variables(x))


def _drake_vdot(V, f, x):
    return sum((V.Differentiate(x[i]) * f[i] for i in range(len(f))), V * 0)


def drake_lyapunov(_):
    from pydrake.all import MathematicalProgram

    t0 = time.perf_counter()
    prog = MathematicalProgram()
    x = prog.NewIndeterminates(N_LYAP, "x")
    f, sq = _drake_dynamics(N_LYAP, -1.0, 0, x)
    V = _drake_free_poly(prog, x, even_basis(N_LYAP, 4, 2))
    prog.AddSosConstraint(V - EPS * sq)
    prog.AddSosConstraint(-_drake_vdot(V, f, x) - EPS * sq)
    build = time.perf_counter() - t0
    return [_solve_drake(prog, build)]


def drake_roa(_):
    from pydrake.all import MathematicalProgram, Monomial, Polynomial

    lo, hi, out = 0.0, 1.0, []
    basis_rows = roa_basis()
    x = MathematicalProgram().NewIndeterminates(N_ROA, "x")   # shared by every probe
    f, sq = _drake_dynamics(N_ROA, +1.0, 1, x)                 # numeric parts once, as ours
    V = 0.5 * sq
    vdot, sq3 = _drake_vdot(V, f, x), sq * sq * sq
    sq3v = sq3 * V
    for _ in range(PROBES):
        rho = 0.5 * (lo + hi)
        t0 = time.perf_counter()
        prog = MathematicalProgram()
        prog.AddIndeterminates(x)
        lam = _drake_free_poly(prog, x, even_basis(N_ROA, 4))
        gamma = prog.NewContinuousVariables(1, "gamma")[0]
        prog.AddBoundingBoxConstraint(-1.0, np.inf, gamma)
        expr = sq3v - rho * sq3 - lam * vdot
        # slack form: expr + γ·m'm is SOS, m the Newton basis of expr (the same monomials
        # as ours: Drake's Python API does not expose its basis constructor)
        basis = np.array([Monomial({x[j]: int(e) for j, e in enumerate(row) if e})
                          for row in basis_rows])
        mm = sum((Polynomial(m * m) for m in basis), Polynomial(0))
        prog.AddSosConstraint(expr + Polynomial(gamma * mm.ToExpression(), _vars(x)), basis)
        prog.AddLinearCost(gamma)
        build = time.perf_counter() - t0
        rec = _solve_drake(prog, build, gamma)
        ok = rec["reported_solved"] and rec["objective"] < 0
        rec["rho"], rec["feasible"] = rho, ok
        lo, hi = (rho, hi) if ok else (lo, rho)
        out.append(rec)
    out[-1]["rho_certified"] = lo
    return out


def roa_basis() -> np.ndarray:
    """Our Newton basis of the bisection's SOS constraint (identical at every ρ)."""
    from contactopt.sos.monomials import newton_basis

    names, f, sq = dynamics(N_ROA, +1.0, 1)
    prog = SosProgram("basis")
    lam = prog.new_free_poly(names, 4, basis=even_basis(len(names), 4))
    expr = sq ** 3 * (0.5 * sq - 0.25) - lam * lie_derivative(0.5 * sq, f, names)
    return newton_basis(expr.exps)


def _vars(x):
    from pydrake.all import Variables

    return Variables(x)


def drake_gram6(_):
    from pydrake.all import MathematicalProgram

    names, p = gram6_poly()
    t0 = time.perf_counter()
    prog = MathematicalProgram()
    x = prog.NewIndeterminates(6, "y")
    t = prog.NewContinuousVariables(1, "t")[0]
    prog.AddSosConstraint(_drake_poly(p, x) - t * _drake_poly(gram6_norm(names), x))
    prog.AddLinearCost(-t)
    build = time.perf_counter() - t0
    return [_solve_drake(prog, build, t, sign=-1.0)]


def _solve_drake(prog, build, objective_var=None, sign=1.0):
    from pydrake.all import ClarabelSolver

    t0 = time.perf_counter()
    res = ClarabelSolver().Solve(prog)
    wall = time.perf_counter() - t0
    obj = float(res.GetSolution(objective_var)) if objective_var is not None else 0.0
    return {"build_s": build, "solve_s": wall, "check_s": 0.0,
            "solver_time_s": float(res.get_solver_details().solve_time),
            "status": str(res.get_solution_result()), "objective": obj,
            "reported_solved": bool(res.is_success()), "valid": None}


# ---------------------------------------------------------------------------- driver
PROBLEMS = {"lyapunov": (ours_lyapunov, drake_lyapunov),
            "roa_bisection": (ours_roa, drake_roa),
            "gram6": (ours_gram6, drake_gram6)}


def summarize(runs: list[list[dict]]) -> dict:
    tot = [sum(r["build_s"] + r["solve_s"] + r["check_s"] for r in run) for run in runs]
    build = [sum(r["build_s"] for r in run) for run in runs]
    solve = [sum(r["solve_s"] for r in run) for run in runs]
    last = runs[-1]
    return {"end_to_end_s": statistics.median(tot), "build_s": statistics.median(build),
            "solve_s": statistics.median(solve),
            "assembly_fraction": statistics.median(b / s for b, s in zip(build, solve)),
            "objective": last[-1]["objective"], "rho_certified": last[-1].get("rho_certified"),
            "status": [r["status"] for r in last],
            "valid": [r["valid"] for r in last],
            # certificates the solver's answer claims (solved; for ROA probes also γ < 0)
            # that the independent check() rejects: they are never reported valid
            "claimed_but_check_fails": sum(1 for run in runs for r in run
                                           if r.get("claimed") and r["valid"] is False),
            "certified": sum(1 for run in runs[-1:] for r in run if r["valid"]),
            # what the pipeline reports as certified (ROA: the bisection's accepted levels;
            # otherwise a solved status) must pass check(): this count must be 0
            "reported_valid_but_check_fails": sum(
                1 for run in runs for r in run
                if r.get("feasible", r.get("claimed")) and r["valid"] is False),
            "solves": len(last)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one repetition, no gram6")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "sos.json"))
    args = ap.parse_args(argv)
    reps = 1 if args.quick else args.reps
    try:
        import importlib.metadata

        import pydrake  # noqa: F401
        drake_version = importlib.metadata.version("drake")
    except ImportError:
        drake_version = None
    variants = {"ours_faer": SolveOptions(raise_on_failure=False),
                "ours_qdldl": SolveOptions(raise_on_failure=False, direct_solve_method="qdldl")}
    results = {}
    for name, (ours, drake) in PROBLEMS.items():
        if args.quick and name == "gram6":
            continue
        row = {}
        n_rep = 1 if name == "gram6" else reps          # gram6 takes minutes in Drake
        for label, opts in variants.items():
            if n_rep > 1:
                ours(opts)                               # warm-up (imports, caches)
            row[label] = summarize([ours(opts) for _ in range(n_rep)])
        if drake_version is not None:
            if n_rep > 1:
                drake(None)
            row["drake"] = summarize([drake(None) for _ in range(n_rep)])
            row["speedup_vs_drake"] = (row["drake"]["end_to_end_s"]
                                       / row["ours_faer"]["end_to_end_s"])
            row["speedup_vs_drake_same_settings"] = (row["drake"]["end_to_end_s"]
                                                     / row["ours_qdldl"]["end_to_end_s"])
        results[name] = row
        print_row(name, row)
    goals = {name: {"assembly_le_20pct": row["ours_faer"]["assembly_fraction"] <= 0.2,
                    "speedup_ge_2x": row.get("speedup_vs_drake", 0.0) >= 2.0,
                    "no_invalid_certificate_reported":
                        row["ours_faer"]["reported_valid_but_check_fails"] == 0}
             for name, row in results.items()}
    meta = {"reps": reps, "gram6_reps": 1, "goals": goals,
            "python": platform.python_version(), "drake": drake_version,
            "machine": platform.machine(), "results": results}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(meta, indent=1, default=float) + "\n")
    print(f"written {args.out}")
    return 0


def print_row(name: str, row: dict) -> None:
    print(f"\n{name}")
    print(f"  {'variant':12s} {'end-to-end':>11s} {'build':>9s} {'solve':>9s} {'build/solve':>11s} "
          f"{'objective':>12s}  status")
    for label in ("ours_faer", "ours_qdldl", "drake"):
        if label in row:
            r = row[label]
            print(f"  {label:12s} {r['end_to_end_s']:10.3f}s {r['build_s']:8.3f}s "
                  f"{r['solve_s']:8.3f}s {r['assembly_fraction']:10.1%} {r['objective']:12.6g}  "
                  f"{sorted(set(r['status']))}")
    r = row["ours_faer"]
    print(f"  ours: {r['certified']} certificates pass check(); {r['claimed_but_check_fails']} "
          "solver answers rejected by check() (reported not certified)")
    if "speedup_vs_drake" in row:
        print(f"  speed-up vs Drake: {row['speedup_vs_drake']:.2f}x "
              f"(same Clarabel settings: {row['speedup_vs_drake_same_settings']:.2f}x)")


if __name__ == "__main__":
    raise SystemExit(main())
