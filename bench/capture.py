"""Solve times of the N-step viable-capture programs of thesis 7.3 per model and N:
outer (O1)/(O2) and inner (Algorithm 7.1, whole alternation including its bisections and
the final certificate), with the polynomial degrees used and whether each certificate
passed its independent check. Writes bench/results/capture.json.

    python bench/capture.py            # the four models of 7.4, N = 0 and 1
    python bench/capture.py --quick    # LIPM and variable height, lower degrees
"""
from __future__ import annotations

import argparse
import time

from _table import report
from contactopt.robots.capture_models import (height_inertia_capture, impact_capture,
                                              lipm_capture, variable_height_capture)
from contactopt.verify.capture.pipeline import run_chain
from contactopt.verify.capture.inner import InnerOptions
from contactopt.verify.capture.outer import OuterOptions


def _cases(quick: bool):
    # (model, outer degree, inner radius, inner iterations, inner steps)
    if quick:
        return [(lipm_capture(), 4, 6.0, 2, 1), (variable_height_capture(), 2, 3.0, 1, 0)]
    return [(lipm_capture(), 6, 6.0, 8, 1), (variable_height_capture(), 4, 3.0, 4, 1),
            (impact_capture(), 2, 3.0, 4, 0), (height_inertia_capture(), 2, 3.0, 2, 0)]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for model, degree, radius, iters, inner_steps in _cases(args.quick):
        t0 = time.perf_counter()
        ins, outs = run_chain(model, 1, InnerOptions(radius=radius, max_iters=iters),
                              OuterOptions(degree=degree), log=lambda *_: None,
                              inner_steps=inner_steps)
        for kind, chain in (("outer", outs), ("inner", ins)):
            for b in chain:
                cert = b.certificate
                rows.append({"model": model.name, "states": model.n, "inputs": model.m,
                             "N": b.steps, "kind": kind, "degrees": str(b.degrees),
                             "solve_time_s": b.solve_time_s,
                             "certificate_solve_s": None if cert is None else cert.solve_time_s,
                             "certificate_build_s": None if cert is None else cert.build_time_s,
                             "verified": b.verified})
        print(f"[{model.name}] {time.perf_counter() - t0:.1f} s")
    report("capture", rows, ["model", "states", "inputs", "N", "kind", "solve_time_s",
                             "certificate_solve_s", "verified", "degrees"],
           notes="Clarabel (faer KKT); inner times include every (A)/(B) solve of Algorithm "
                 "7.1 and the certificate; 2 cores shared with other jobs.")


if __name__ == "__main__":
    main()
