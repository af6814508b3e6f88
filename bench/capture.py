"""Solve times of the N-step viable-capture programs of thesis 7.3 per model and N:
outer (O1)/(O2) and inner (Algorithm 7.1: the whole alternation with its bisections, program
(R) for impact models, and the final certificate), with the polynomial degrees used and
whether each certificate passed its independent check. Writes bench/results/capture.json.

    python bench/capture.py                  # the four models of 7.4, N = 0 and 1
    python bench/capture.py --quick          # LIPM and variable height, lower degrees
    python bench/capture.py --runs DIR ...   # the basins saved by capture-* study runs
                                             # (re-loaded and re-checked; no new solves)
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from _table import report
from contactopt.robots.capture_models import (height_inertia_capture, impact_capture,
                                              lipm_capture, variable_height_capture)
from contactopt.verify.capture.basin import Basin
from contactopt.verify.capture.inner import InnerOptions
from contactopt.verify.capture.outer import OuterOptions
from contactopt.verify.capture.pipeline import run_chain


def _cases(quick: bool):
    # (model, outer degree, inner options, steps)
    if quick:
        return [(lipm_capture(), 4, InnerOptions(radius=6.0, max_iters=2), 1),
                (variable_height_capture(), 2, InnerOptions(radius=3.0, max_iters=1), 0)]
    return [(lipm_capture(), 6, InnerOptions(radius=10.0, max_iters=12, time_degree=4,
                                             rel_tol=1e-3, linkage_degree=8), 2),
            (variable_height_capture(), 4, InnerOptions(radius=3.0, max_iters=4), 1),
            (impact_capture(), 4, InnerOptions(radius=3.0, max_iters=4), 1),
            (height_inertia_capture(), 4, InnerOptions(radius=3.0, max_iters=2), 1)]


def _row(model_name, n_states, n_inputs, b: Basin, source: str) -> dict:
    cert = b.certificate
    return {"model": model_name, "states": n_states, "inputs": n_inputs, "N": b.steps,
            "kind": b.kind, "degrees": json.dumps(b.degrees, sort_keys=True),
            "solve_time_s": b.solve_time_s,
            "certificate_solve_s": None if cert is None else cert.solve_time_s,
            "certificate_build_s": None if cert is None else cert.build_time_s,
            "verified": b.verified, "source": source}


def _from_runs(dirs) -> list:
    rows = []
    for d in map(Path, dirs):
        for path in sorted(d.glob("*.json")):
            if path.name.endswith(".cert.json") or path.stem[:5] not in ("inner", "outer"):
                continue
            b = Basin.load(path)
            rows.append(_row(b.model, len(b.states), len(b.switching) or None, b, str(d)))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--runs", nargs="+", help="study run folders to read basins from")
    args = parser.parse_args(argv)
    if args.runs:
        rows = _from_runs(args.runs)
        notes = ("times recorded by the study runs (Clarabel, faer KKT; 2 cores shared with "
                 "other jobs); certificates re-checked on load")
    else:
        rows = []
        for model, degree, inner, steps in _cases(args.quick):
            t0 = time.perf_counter()
            ins, outs = run_chain(model, steps, inner, OuterOptions(degree=degree),
                                  log=lambda *_: None)
            rows += [_row(model.name, model.n, model.m, b, "bench") for b in outs + ins]
            print(f"[{model.name}] {time.perf_counter() - t0:.1f} s")
        notes = ("Clarabel (faer KKT); inner times include every (A)/(B) solve of Algorithm "
                 "7.1 and the certificate; 2 cores shared with other jobs.")
    rows.sort(key=lambda r: (r["model"], r["N"], r["kind"]))
    report("capture", rows, ["model", "states", "inputs", "N", "kind", "solve_time_s",
                             "certificate_solve_s", "verified", "degrees"], notes=notes)


if __name__ == "__main__":
    main()
