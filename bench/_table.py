"""Shared output of the benchmarks: a printed table and a JSON file in bench/results."""
from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np


def median_time(fn, *, repeats: int = 7, number: int = 200) -> float:
    """Median over ``repeats`` of the mean time of ``number`` calls, in seconds."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return float(np.median(times))


def report(name: str, rows: list[dict], columns: list[str], notes: str = "") -> Path:
    widths = [max(len(c), *(len(_fmt(r.get(c))) for r in rows)) for c in columns]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)))
    for r in rows:
        print("  ".join(_fmt(r.get(c)).ljust(w) for c, w in zip(columns, widths)))
    if notes:
        print(notes)
    out = Path(__file__).parent / "results" / f"{name}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"benchmark": name, "machine": platform.platform(),
                               "python": platform.python_version(), "notes": notes,
                               "rows": rows}, indent=2) + "\n")
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return "" if v is None else str(v)
