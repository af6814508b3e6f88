"""Solve times of the N-step viable-capture programs of thesis 7.3 per model and N:
outer (O1)/(O2) and inner (Algorithm 7.1: the whole alternation with its bisections, program
(R) for impact models, and the final certificate), with the polynomial degrees used, the
size of each basin's certificate program (decision variables, Gram blocks, largest Gram
block), the slice area of the reported N-step basin (the union over k ≤ N on the (x, ẋ)
slice of Figures 7-3 to 7-8, |x| ≤ 1, |ẋ| ≤ 3, other states at rest), and whether its
certificate passed the independent check after being saved and loaded back.
Writes bench/results/capture.json (or capture_<suffix>.json with --models / --full).

    python bench/capture.py                  # solve: the four models of 7.4, bounded
                                             # settings (CASES: full where a solve takes
                                             # < 5 min, else quick, and which is said)
    python bench/capture.py --models lipm    # some of them (lipm, variable-height,
                                             # impacts, height-inertia)
    python bench/capture.py --full           # the full studies' settings (hours)
    python bench/capture.py --recheck DIR …  # no solve: the basins saved by capture-* study
                                             # runs, re-loaded and re-checked (--runs: alias)
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from _table import report
from contactopt.robots.capture_models import (height_inertia_capture, impact_capture,
                                              lipm_capture, variable_height_capture)
from contactopt.studies.capture_common import FUNNEL_2_4, rest_slice, with_funnel
from contactopt.verify.capture.basin import Basin
from contactopt.verify.capture.inner import InnerOptions
from contactopt.verify.capture.outer import OuterOptions
from contactopt.verify.capture.pipeline import run_chain, union_area

BOX = ((-1.0, -3.0), (1.0, 3.0))
_OMEGA = (9.81 / 1.0) ** 0.5     # ω of Table 7.1: the (O2) discount of capture-impacts


@dataclass(frozen=True)
class Case:
    """One model's chain: outer options per N (the last repeats), inner options, the
    largest N, and what departs from the full study (empty: the full study's settings)."""

    make: object
    outer: tuple
    inner: InnerOptions | tuple      # one for all N, or one per N (the last repeats)
    steps: int = 1
    quick: str = ""


_LIPM_INNER = InnerOptions(radius=10.0, max_iters=12, time_degree=4, rel_tol=1e-3,
                           linkage_degree=8, bisection_rel_tol=2e-3)


def cases(full: bool) -> dict:
    """The bench's cases (bounded) or, with ``full``, the full studies' settings."""
    if full:
        return {
            "lipm": Case(lipm_capture, (OuterOptions(degree=6),), _LIPM_INNER, 2),
            "variable-height": Case(variable_height_capture,
                                    (OuterOptions(degree=6, radius=1.5, margin=1e-5,
                                                  relax=(60, "sdsos")),
                                     OuterOptions(degree=6, radius=1.5, margin=1e-5,
                                                  kind="sdsos")),
                                    with_funnel(InnerOptions(radius=3.0, max_iters=4,
                                                             homogeneous=True), FUNNEL_2_4)),
            "impacts": Case(impact_capture,
                            (OuterOptions(degree=6, radius=1.5, margin=1e-5,
                                          relax=(60, "sdsos")),
                             OuterOptions(degree=6, radius=1.5, margin=1e-5, kind="sdsos",
                                          step_discount=_OMEGA, goal_degree=2)),
                            with_funnel(InnerOptions(radius=3.0, max_iters=4,
                                                     homogeneous=True), FUNNEL_2_4)),
            "height-inertia": Case(height_inertia_capture,
                                   (OuterOptions(degree=4, radius=1.5, kind="sdsos",
                                                 margin=1e-5),),
                                   (InnerOptions(radius=3.0, max_iters=4, homogeneous=True),
                                    InnerOptions(radius=3.0, max_iters=1, homogeneous=True,
                                                 bisection_rel_tol=0.1)))}
    d2 = OuterOptions(degree=2, radius=1.5)
    return {
        # the full capture-lipm settings (268 s for N ≤ 2 in the study run)
        "lipm": Case(lipm_capture, (OuterOptions(degree=6),), _LIPM_INNER, 2),
        "variable-height": Case(
            variable_height_capture, (OuterOptions(degree=4, radius=1.5), d2),
            InnerOptions(radius=3.0, max_iters=2),
            quick="(O2) degree 2 (degree 4: 679 s), 2 inner iterations (full: 4)"),
        "impacts": Case(
            impact_capture, (OuterOptions(degree=4, radius=1.5, margin=1e-5),
                             OuterOptions(degree=2, radius=1.5, step_discount=_OMEGA,
                                          goal_degree=2)),
            InnerOptions(radius=3.0, max_iters=2, homogeneous=True),
            quick="(O2) degree 2 unbacked, β = ω (full: degree 6 SDSOS, 405 s), "
                  "2 inner iterations (full: 4)"),
        "height-inertia": Case(
            height_inertia_capture, (d2,), InnerOptions(radius=3.0, max_iters=2),
            quick="outer degree 2 (degree 4 in 6 states: see docs/capture.md), 2 inner "
                  "iterations (full: 4)")}


def program_size(b: Basin) -> dict:
    """Size of the basin's certificate program: decision variables, Gram blocks and the
    largest block (the program that was re-checked; an inner basin's alternation solved
    programs of the same shape)."""
    cert = b.certificate
    if cert is None:
        return {"n_decision": None, "gram_blocks": None, "max_gram": None}
    sizes = [g.size for c in cert.sos_constraints for g in c.grams]
    sizes += [p.gram.size for p in cert.psd_constraints]
    return {"n_decision": int(cert.x.size), "gram_blocks": len(sizes),
            "max_gram": max(sizes, default=0)}


def degree_label(b: Basin) -> str:
    """V's degree (inner: in x + in t), then the largest SOS degree of the certificate."""
    d = b.degrees
    if b.kind == "outer":
        v = f"V{d.get('V')}" + (f" t{d['V_time']}" if "V_time" in d else "")
        v += f" eps{d['margin']:g}" if d.get("margin") else ""
        v += f" {d['kind']}" if d.get("kind") else ""
        v += f" {d['relax']}" if d.get("relax") else ""
    else:
        v = f"V{d.get('V_x')}+t{d.get('V_t', 0)}"
        v += f" (7.7){d['step_condition']}" if "step_condition" in d else ""
        v += " hom" if d.get("homogeneous") else ""
        v += " tau" if d.get("unit_time") else ""
    return v + (f" sos{d['sos_max']}" if "sos_max" in d else "")


def _row(model_name: str, b: Basin, source: str, area: float | None = None,
         settings: str = "", departures: str = "") -> dict:
    cert = b.certificate
    return {"model": model_name, "N": b.steps, "kind": b.kind, "degree": degree_label(b),
            "degrees": json.dumps(b.degrees, sort_keys=True),
            "solve_time_s": b.solve_time_s,
            "certificate_solve_s": None if cert is None else cert.solve_time_s,
            **program_size(b), "area": area, "verified": b.verified,
            "settings": settings, "departures": departures,
            "message": b.message.splitlines()[0][:200],
            "source": source}


def recheck(dirs) -> list:
    """Rows of the basins saved in study run folders (loaded back and re-checked)."""
    rows = []
    for d in map(Path, dirs):
        basins = {}
        for path in sorted(d.glob("*.json")):
            stem = path.name[:-len(".json")]
            if stem.endswith(".cert") or stem[:5] not in ("inner", "outer") \
                    or not stem[5:].isdigit():
                continue
            b = Basin.load(path)
            basins.setdefault(b.kind, {})[b.steps] = b
        sl = None
        for kind, by_n in basins.items():
            chain = [by_n[n] for n in sorted(by_n)]
            for b in chain:
                if sl is None:
                    sl = _slice_of(b)
                area = union_area(chain, b.steps, sl) if sl is not None and \
                    sorted(by_n)[:b.steps + 1] == list(range(b.steps + 1)) else None
                rows.append(_row(b.model, b, str(d), area))
    return rows


def _slice_of(b: Basin):
    if "x" not in b.states or "xd" not in b.states:
        return None
    return rest_slice(b.states, BOX, rows=400)


def solve(selected: dict, out: Path, log) -> list:
    """Solve every selected case by :func:`run_chain` (basins saved under ``out`` and
    re-loaded, so each certificate is re-checked from disk)."""
    rows = []
    for name, case in selected.items():
        model = case.make()
        t0 = time.perf_counter()
        ins, outs = run_chain(model, case.steps, case.inner, case.outer, out / name, log=log)
        wall = time.perf_counter() - t0
        sl = rest_slice(model.states, BOX, rows=400)
        settings = "quick" if case.quick else "full"
        for chain in (outs, ins):
            rows += [_row(model.name, b, "bench", union_area(chain, b.steps, sl), settings,
                          case.quick) for b in chain]
        for N in range(len(ins), case.steps + 1):
            rows.append({"model": model.name, "N": N, "kind": "inner", "verified": False,
                         "settings": settings, "departures": case.quick,
                         "message": "not built (see the log)", "source": "bench"})
        if case.quick:
            log(f"[{model.name}] quick settings: {case.quick}")
        log(f"[{model.name}] chain {wall:.1f} s")
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--full", action="store_true",
                        help="the full studies' settings (hours under load)")
    parser.add_argument("--models", nargs="+", choices=sorted(cases(False)),
                        help="solve only these models")
    parser.add_argument("--out", type=Path, help="folder for the solved basins (default: a "
                        "temporary folder)")
    parser.add_argument("--recheck", "--runs", nargs="+", dest="recheck", metavar="DIR",
                        help="no solve: re-load and re-check the basins of study run folders")
    args = parser.parse_args(argv)
    if args.recheck:
        rows = recheck(args.recheck)
        name = "capture_recheck"
        notes = ("times recorded by the study runs (Clarabel, faer KKT; 2 cores shared with "
                 "other jobs); certificates re-checked on load; area: the union over k ≤ N "
                 "on the (x, xd) slice at rest, |x| <= 1, |xd| <= 3")
    else:
        selected = cases(args.full)
        if args.models:
            selected = {k: v for k, v in selected.items() if k in args.models}
        name = "capture" + ("_full" if args.full else "") + \
            ("" if not args.models or len(selected) == 4 else "_" + "_".join(selected))
        with tempfile.TemporaryDirectory(prefix="capture_bench_") as tmp:
            out = args.out or Path(tmp)
            rows = solve(selected, out, log=lambda msg: print(msg, flush=True))
        notes = ("Clarabel (faer KKT), 2 cores shared with other jobs (timings noisy); "
                 "inner times include every (A)/(B) solve of Algorithm 7.1, program (R) "
                 "and the certificate; outer times include any fallback re-solves; size: "
                 "the certificate program; area: the union over k <= N on the (x, xd) slice "
                 "at rest, |x| <= 1, |xd| <= 3 (m^2/s; unverified basins not counted); "
                 "verified: the certificate re-checked after save and load")
    rows.sort(key=lambda r: (r["model"], r["N"], r["kind"]))
    report(name, rows, ["model", "N", "kind", "degree", "solve_time_s", "n_decision",
                        "gram_blocks", "max_gram", "area", "verified", "settings"], notes=notes)


if __name__ == "__main__":
    main()
