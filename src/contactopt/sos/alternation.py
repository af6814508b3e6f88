"""Bilinear alternation (3.4.3) and bisection on a scalar (6.3.2).

:func:`alternate` runs a fixed cycle of convex steps (e.g. step A: multipliers with V
fixed; step B: V with multipliers fixed), each a function ``state -> StepOutcome``. It
checkpoints the state to disk after every step, resumes from the last checkpoint, and
stops when an iteration improves the objective by less than ``rel_tol`` (relative), when
a step fails (the last good state is kept), or after ``max_iters``.

The strict-feasibility form of 7.3.1.1 enters through the steps themselves: pass
``slack=`` to :meth:`SosProgram.add_sos` / ``add_nonnegative_on`` (γ + … is SOS, minimize γ;
γ < 0 proves feasibility with an interior point) and bound the state by a ball
x'x ≤ R² (:func:`ball`) used as one more S-procedure set.

:func:`bisect` finds the largest value of a scalar (ρ in 6.3.2) for which a convex
feasibility problem succeeds, with progress per solve.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..errors import ModelError, SolveError
from .options import _FromDict
from .polynomial import Poly, variable


@dataclass(frozen=True)
class StepOutcome:
    """What one convex step returns: the new state, its objective, and whether it worked."""

    state: dict
    objective: float
    ok: bool = True
    message: str = ""


@dataclass(frozen=True)
class AlternationOptions(_FromDict):
    max_iters: int = 20
    rel_tol: float = 1e-3
    minimize: bool = True
    checkpoint_dir: str | None = None
    resume: bool = True
    verbose: bool = False


@dataclass(frozen=True)
class AlternationRecord:
    iteration: int
    step: str
    objective: float
    ok: bool
    time_s: float
    message: str = ""


@dataclass(frozen=True)
class AlternationResult:
    state: dict
    objective: float
    iterations: int
    converged: bool
    reason: str
    history: tuple = field(default_factory=tuple)


def _save_checkpoint(folder: Path, state: dict, history: list, iteration: int, step: int):
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(folder / f"state_{iteration:04d}_{step}.npz", **state)
    meta = {"iteration": iteration, "next_step": step, "state": f"state_{iteration:04d}_{step}.npz",
            "history": [r.__dict__ for r in history]}
    tmp = folder / "checkpoint.json.tmp"
    tmp.write_text(json.dumps(meta, indent=1))
    os.replace(tmp, folder / "checkpoint.json")


def _load_checkpoint(folder: Path):
    path = folder / "checkpoint.json"
    if not path.exists():
        return None
    meta = json.loads(path.read_text())
    with np.load(folder / meta["state"], allow_pickle=False) as data:
        state = {k: data[k] for k in data.files}
    history = [AlternationRecord(**r) for r in meta["history"]]
    return state, history, int(meta["iteration"]), int(meta["next_step"])


def alternate(steps: Sequence[tuple[str, Callable[[dict], StepOutcome]]], initial: dict,
              options: AlternationOptions | None = None) -> AlternationResult:
    """Run the named ``steps`` in turn from the state ``initial`` (dict of arrays) (3.4.3)."""
    options = AlternationOptions() if options is None else options
    folder = Path(options.checkpoint_dir) if options.checkpoint_dir else None
    state, history, iteration, start_step = dict(initial), [], 0, 0
    if folder is not None and options.resume:
        loaded = _load_checkpoint(folder)
        if loaded is not None:
            state, history, iteration, start_step = loaded
            if options.verbose:
                print(f"[alternation] resuming at iteration {iteration}, step {start_step}")
    sign = 1.0 if options.minimize else -1.0
    done = [r.objective for r in history if r.ok and r.step == steps[-1][0]]
    previous = done[-1] if done else math.inf * sign
    while iteration < options.max_iters:
        for j in range(start_step, len(steps)):
            name, step = steps[j]
            t0 = time.perf_counter()
            try:
                out = step(state)
            except SolveError as err:
                out = StepOutcome(state, math.nan, False, str(err))
            record = AlternationRecord(iteration, name, float(out.objective), out.ok,
                                       time.perf_counter() - t0, out.message)
            history.append(record)
            if options.verbose:
                state_word = "ok" if out.ok else "FAILED"
                print(f"[alternation] iteration {iteration} step {name}: objective "
                      f"{out.objective:.6g} ({state_word}) in {record.time_s:.2f} s")
            if not out.ok:
                return AlternationResult(state, previous, iteration, False,
                                         f"step {name} failed at iteration {iteration}: "
                                         f"{out.message}", tuple(history))
            state = dict(out.state)
            nxt = (iteration, j + 1) if j + 1 < len(steps) else (iteration + 1, 0)
            if folder is not None:
                _save_checkpoint(folder, state, history, *nxt)
        start_step = 0
        current = history[-1].objective
        iteration += 1
        gain = sign * (previous - current) / max(abs(previous), 1e-12) \
            if math.isfinite(previous) else math.inf
        previous = current
        if gain < options.rel_tol:
            return AlternationResult(state, current, iteration, True,
                                     f"relative improvement {gain:.3g} < {options.rel_tol:g}",
                                     tuple(history))
    return AlternationResult(state, previous, iteration, False, "iteration limit",
                             tuple(history))


@dataclass(frozen=True)
class BisectionResult:
    """Largest feasible value found (``value``; nan if even ``lo`` failed) and its payload."""

    value: float
    payload: object
    upper: float
    evaluations: int
    history: tuple


def bisect(feasible: Callable[[float], tuple[bool, object]], lo: float, hi: float, *,
           rel_tol: float = 1e-3, max_evals: int = 40, check_lo: bool = True,
           verbose: bool = False, check_hi: bool = True) -> BisectionResult:
    """Bisection on a scalar (6.3.2): the largest t in [lo, hi] with ``feasible(t)``;
    ``check_hi=False`` when ``hi`` is known to fail (it is not evaluated)."""
    if not hi > lo:
        raise ModelError(f"bisection needs lo < hi, got [{lo}, {hi}]")
    history, payload, evals = [], None, 0

    def probe(t: float) -> tuple[bool, object]:
        nonlocal evals
        ok, data = feasible(t)
        evals += 1
        history.append((float(t), bool(ok)))
        if verbose:
            print(f"[bisection] t = {t:.6g}: {'feasible' if ok else 'infeasible'}")
        return ok, data

    if check_lo:
        ok, payload = probe(lo)
        if not ok:
            return BisectionResult(math.nan, None, lo, evals, tuple(history))
    if check_hi:
        ok, data = probe(hi)
        if ok:
            return BisectionResult(hi, data, hi, evals, tuple(history))
    while hi - lo > rel_tol * max(abs(hi), 1e-12) and evals < max_evals:
        mid = 0.5 * (lo + hi)
        ok, data = probe(mid)
        if ok:
            lo, payload = mid, data
        else:
            hi = mid
    return BisectionResult(lo, payload, hi, evals, tuple(history))


def ball(vars: Sequence[str], radius: float) -> Poly:
    """R² − xᵀx, nonnegative on the ball of 7.3.1.1."""
    vars = tuple(vars)
    return float(radius) ** 2 - sum((variable(v, vars) ** 2 for v in vars), Poly.constant(0.0))
