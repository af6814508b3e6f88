"""Benchmark: contact-implicit trajectory optimization of a pushed block (thesis 4.1).

A point mass (m = 1 kg, μ = 0.5) is pushed 1 m from rest to rest in 1 s over N = 40
backward-Euler steps, minimizing Σ h u². Its exact optimum is known without any NLP
solver (tests/trajopt/trajopt_oracles.py: J* = 36.0665297 for these values). Each
complementarity strategy and each available NLP solver is timed, problem construction
apart from solving, and the objective compared with J*. Prints a table, writes JSON.

    /tmp/venv/bin/python bench/contact_implicit.py [--out bench/results/contact_implicit.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "trajopt"))

from trajopt_oracles import pushed_block_optimum  # noqa: E402

from contactopt.errors import SolveError, SolverUnavailable  # noqa: E402
from contactopt.model import ContactSystem, KinematicTree, PointContact, prismatic  # noqa: E402
from contactopt.trajopt import (ContactImplicitProblem, ExactPenalty,  # noqa: E402
                                FischerBurmeister, Relaxation)

N, MU = 40, 0.5


def block():
    tree = KinematicTree("fixed", name="pushed-block")
    tree.add_body("carrier", parent="world", mass=0.0, joint=prismatic("x", "x", gear=1.0))
    tree.add_body("mass", parent="carrier", mass=1.0, inertia=0.0, joint=prismatic("z", "z"))
    return ContactSystem(tree, [PointContact("ground", "mass", (0, 0, 0), mu=MU)],
                         planar=True, name="pushed-block")


def build(system):
    prob = ContactImplicitProblem(system, N, duration=1.0)
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state([1, 0], [0, 0])
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    prob.set_initial_guess(q=np.c_[np.linspace(0, 1, N + 1), np.zeros(N + 1)])
    return prob


CASES = [("ipopt", Relaxation(), {}),
         ("ipopt", Relaxation(schedule=(1e-2, 1e-4, 1e-6)), {}),
         ("ipopt", ExactPenalty(), {}),
         ("ipopt", FischerBurmeister(), {}),
         ("ipopt", Relaxation(), {"mu_strategy": "monotone"})]
UNO = ("uno", Relaxation(schedule=(1e-2, 1e-4, 1e-6)), {"preset": "filtersqp"})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "bench" / "results" / "contact_implicit.json"))
    parser.add_argument("--with-uno", action="store_true",
                        help="also run CasADi's uno (filtersqp preset); slow here")
    args = parser.parse_args(argv)
    J_star, _ = pushed_block_optimum(1.0, MU, 9.81, 1.0, 1.0, N)
    system = block()
    rows = []
    for solver, strategy, plugin in CASES + ([UNO] if args.with_uno else []):
        t0 = time.perf_counter()
        prob = build(system)
        t_build = time.perf_counter() - t0
        extra = ",".join(f"{k}={v}" for k, v in plugin.items())
        label = f"{solver}/{strategy.name}" + (f"/{extra}" if extra else "")
        if strategy.name != "exact-penalty":
            label += f" {len(strategy.schedule)} stages"
        try:
            res = prob.solve({"solver": solver, "strategy": strategy, "plugin_options": plugin,
                              "raise_on_failure": False})
            check = res.check()
            rows.append(dict(case=label, build_s=t_build, solve_s=res.program.solve_time_s,
                             nlp_setup_s=res.program.build_time_s,
                             iterations=res.program.iterations, objective=res.objective,
                             rel_error=abs(res.objective - J_star) / J_star,
                             status=res.status.value,
                             complementarity=check.complementarity_residual,
                             dynamics=check.dynamics_residual))
        except (SolverUnavailable, SolveError, RuntimeError) as err:
            rows.append(dict(case=label, error=str(err).splitlines()[0][:80]))
    print(f"pushed block, N = {N}, exact optimum J* = {J_star:.7f}")
    print(f"{'case':58s} {'setup s':>8s} {'solve s':>8s} {'iter':>5s} {'J':>11s} "
          f"{'rel err':>8s} {'compl':>8s} status")
    for r in rows:
        if "error" in r:
            print(f"{r['case']:58s} unavailable: {r['error']}")
            continue
        print(f"{r['case']:58s} {r['build_s'] + r['nlp_setup_s']:8.3f} {r['solve_s']:8.3f} "
              f"{r['iterations']:5d} {r['objective']:11.6f} {r['rel_error']:8.1e} "
              f"{r['complementarity']:8.1e} {r['status']}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"J_star": J_star, "N": N, "rows": rows}, indent=1) + "\n")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
