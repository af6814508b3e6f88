"""The whole chain of chapter 7 for one model: outer basins (O1), (O2) for N = 0 … N_max,
inner basins by Algorithm 7.1 (volume proxy from the outer basin of the same N), every
certificate saved and re-checked from disk, and the validation by simulation of issue 9:

- states sampled inside the inner N-step basin (the union over k ≤ N) must be captured by
  the synthesized bang-bang policy (rate 1.0 expected);
- no state sampled outside the outer N-step basin (the union over k ≤ N) may be captured
  by any policy tried (:func:`~.policy.policy_family`, N steps allowed).

Samples are drawn in a 2-D slice (the figures' planes); the other states are fixed.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from ...errors import ModelError
from .basin import Basin
from .frames import inertia_frame
from .inner import InnerOptions, balancing_inner, stepping_inner
from .model import CaptureModel
from .outer import OuterOptions, balancing_outer, stepping_outer
from .policy import BangBangPolicy, policy_family, simulate
from .slices import Slice, area, basin_rows


@dataclass
class StageReport:
    """Numbers of one N: areas on the slice, times, degrees, checks."""

    steps: int
    inner: Basin
    outer: Basin
    inner_area: float = float("nan")
    outer_area: float = float("nan")
    inner_verified: bool = False
    outer_verified: bool = False
    capture_rate_inside_inner: float = float("nan")
    inside_inner_samples: int = 0
    captured_outside_outer: int = 0
    outside_outer_samples: int = 0
    notes: list = field(default_factory=list)


def _per_step(name: str, options, cls) -> list:
    """``options`` (one ``cls`` for every N, or a non-empty sequence of them, one per N)
    as a list; ``_at(list, N)`` picks N's (the last one repeats)."""
    per_n = [options] if isinstance(options, cls) else list(options)
    if not per_n or not all(isinstance(o, cls) for o in per_n):
        raise ModelError(f"run_chain: {name} must be an {cls.__name__} or a non-empty "
                         f"sequence of them, got {options!r}")
    return per_n


def _at(per_n: list, N: int):
    return per_n[min(N, len(per_n) - 1)]


def run_chain(model: CaptureModel, steps: int, inner: InnerOptions | Sequence[InnerOptions],
              outer: OuterOptions | Sequence[OuterOptions], out: Path | None = None, log=print,
              inner_steps: int | None = None) -> tuple[list, list]:
    """Outer and inner basins for N = 0 … ``steps`` (inner ones up to ``inner_steps``);
    saved (and re-loaded) under ``out``. ``outer`` is one OuterOptions for every N or one
    per N (the last one repeats), e.g. a lower degree for (O2) than for (O1); ``inner``
    likewise (e.g. fewer alternation iterations for the funnels than for N = 0). An inner
    basin that cannot be built (a ModelError, e.g. program (R) certifying only an empty
    goal) ends the inner chain; the reason is logged and the chain is shorter (callers
    report it as a failed check)."""
    inner_steps = steps if inner_steps is None else inner_steps
    per_n = _per_step("outer", outer, OuterOptions)
    inner_n = _per_step("inner", inner, InnerOptions)
    outs, ins, goals = [], [], {}
    for N in range(steps + 1):
        t0 = time.perf_counter()
        opts_n = _at(per_n, N)
        previous = outs[-1] if outs else None
        if N and opts_n.goal_degree is not None:
            previous = _goal_basin(model, N - 1, opts_n.goal_degree, per_n, goals, out, log)
        ob = _outer_basin(model, N, previous, opts_n, out, log)
        outs.append(ob)
        log(f"[{model.name}] outer N={N}: {ob.message} ({time.perf_counter() - t0:.1f} s)")
        if N > inner_steps:
            continue
        t0 = time.perf_counter()
        inner_opts = _at(inner_n, N)
        opts = replace(inner_opts, frame=inertia_frame(ob))
        if inner_opts.checkpoint_dir:
            opts = replace(opts, checkpoint_dir=str(Path(inner_opts.checkpoint_dir)
                                                    / f"inner{N}"))
        try:
            ib = balancing_inner(model, opts) if N == 0 else stepping_inner(model, ins[-1],
                                                                            ins[0], opts)
        except ModelError as err:      # e.g. program (R) with an empty goal: said, not hidden
            log(f"[{model.name}] inner N={N}: not built: {err}")
            inner_steps = N - 1
            continue
        ib = _persist(ib, out, f"inner{N}", opts.check)
        ins.append(ib)
        log(f"[{model.name}] inner N={N}: {ib.message} ({time.perf_counter() - t0:.1f} s)")
    return ins, outs


BACKED_OFF_MARGIN = 1e-5    # ε of the backed-off re-solve of an outer program


def outer_fallbacks(options: OuterOptions) -> list:
    """The programs tried, in order, when an outer basin's certificate fails its re-check:
    the same degree backed off by ε (:attr:`OuterOptions.margin`; unbacked if it was
    backed off), then each lower even degree down to 2, unbacked and then backed off
    (backing off can make a program infeasible: measured on (O2) of the impact model).
    Each is an outer approximation of the same basin (looser at a lower degree); none is
    trusted unless its own certificate re-checks."""
    eps = options.margin if options.margin > 0.0 else BACKED_OFF_MARGIN
    tries = [replace(options, margin=0.0 if options.margin > 0.0 else eps)]
    d = options.degree - 2 if options.degree % 2 == 0 else options.degree - 1
    while d >= 2:
        td = None if options.time_degree is None else min(options.time_degree, d)
        tries += [replace(options, degree=d, margin=mg, time_degree=td) for mg in (0.0, eps)]
        d -= 2
    return tries


def _goal_basin(model: CaptureModel, k: int, degree: int, per_n: list, goals: dict,
                out: Path | None, log) -> Basin:
    """The outer k-step basin at ``degree`` that an (O2) with ``goal_degree`` links to
    (``OuterOptions.goal_degree``): solved (and cached in ``goals``) by the same chain of
    (O1)/(O2) at that degree, saved as ``outer{k}_goal{degree}``. Any verified outer
    k-step basin contains the k-step viable set, so (O2) linked to it is still an outer
    approximation (looser than one linked to a tighter basin); the reported (k+1)-step
    basin is its union with the chain's own basins 0 … k. Raises ModelError when the
    goal basin does not verify (an (O2) on it would certify nothing)."""
    if (k, degree) in goals:
        return goals[(k, degree)]
    opts = replace(_at(per_n, k), degree=degree, goal_degree=None,
                   time_degree=None)
    prev = None if k == 0 else _goal_basin(model, k - 1, degree, per_n, goals, out, log)
    t0 = time.perf_counter()
    ob = _outer_basin(model, k, prev, opts, out, log, name=f"outer{k}_goal{degree}")
    log(f"[{model.name}] outer N={k} at degree {degree} (goal of the (O2) linkage): "
        f"{ob.message} ({time.perf_counter() - t0:.1f} s)")
    if not ob.verified:
        raise ModelError(f"{model.name}: the degree-{degree} outer {k}-step basin that (O2) "
                         f"links to is not verified: {ob.message}")
    goals[(k, degree)] = ob
    return ob


def _outer_basin(model: CaptureModel, N: int, previous: Basin | None,
                 options: OuterOptions, out: Path | None, log,
                 name: str | None = None) -> Basin:
    """(O1) or (O2) for N (chained on the last outer basin, verified when the fallbacks
    could verify one), re-solved by :func:`outer_fallbacks` while its re-loaded
    certificate fails. A failed attempt is saved as ``outer{N}_failed{k}`` and logged; the
    returned basin is the first verified one (or the last attempt, unverified, if none
    is: the callers then report the failure). ``previous``: the (N−1)-step basin (O2)
    links to (None for N = 0); ``name``: the file name (default outer{N})."""
    name = name or f"outer{N}"

    def solve(opts):
        return balancing_outer(model, opts) if N == 0 else stepping_outer(model, previous, opts)

    ob = _persist(solve(options), out, name, options.check)
    tries = outer_fallbacks(options)
    history, spent = [], ob.solve_time_s
    for k, opts in enumerate(tries):
        if ob.verified:
            break
        history.append(f"degree {ob.degrees.get('V')} (margin {ob.degrees.get('margin', 0.0):g}):"
                       f" {ob.message.splitlines()[0]}")
        log(f"[{model.name}] outer N={N}: {history[-1]}; re-solving at degree {opts.degree}, "
            f"backed off by {opts.margin:g}")
        if out is not None:
            ob.save(Path(out) / f"{name}_failed{k}")
        ob = _persist(solve(opts), out, name, opts.check)
        spent += ob.solve_time_s
    if history:
        verdict = "used" if ob.verified else "also failed"
        ob = replace(ob, solve_time_s=spent, message=f"{ob.message} (fallback {verdict} "
                     "after: " + "; ".join(history) + ")")
        if out is not None:
            ob = _persist(ob, out, name, options.check)
    return ob


def _persist(basin: Basin, out: Path | None, name: str, check=None) -> Basin:
    """Save the basin and its certificate, then load it back: the loaded copy carries the
    check recomputed from the file with the program's own ``check`` options (this is the
    copy that is reported)."""
    if out is None:
        return basin
    path = basin.save(Path(out) / name)
    loaded = Basin.load(path, check)
    return replace(loaded, history=basin.history, solve_time_s=basin.solve_time_s)


def counted_basins(basins: list, N: int) -> list:
    """The basins that make up the reported N-step basin (the union over k ≤ N): only
    verified ones count. Inner: the prefix up to the first unverified basin (the policy of
    basin k steps into basin k − 1); outer: all of basins 0 … N, or none if one of them is
    unverified (an outer union with a piece missing is no outer approximation)."""
    if basins and basins[0].kind == "outer":
        return list(basins[:N + 1]) if all(b.verified for b in basins[:N + 1]) else []
    good = []
    for b in basins[:N + 1]:
        if not b.verified:
            break
        good.append(b)
    return good


def union_area(basins: list, N: int, sl: Slice) -> float:
    """Slice area of the reported N-step basin (:func:`counted_basins`): 0 for an inner
    basin with nothing verified, NaN for an unverified outer one."""
    good = counted_basins(basins, N)
    if not good:
        return 0.0 if basins and basins[0].kind == "inner" else float("nan")
    return area(basin_rows(good, sl), sl)


def validate(model: CaptureModel, ins: list, outs: list, sl: Slice, rng, samples: int,
             horizon: float = 2.0, outer_horizon: float = 4.0, dt: float = 2e-3) -> list:
    """Areas on ``sl`` and the two simulation checks for every N. States just outside
    a basin diverge slowly (as e^{ωt}), hence the longer ``outer_horizon``."""
    reports = []
    for N, (ib, ob) in enumerate(zip(ins, outs)):
        rep = StageReport(N, ib, ob, inner_verified=all(b.verified for b in ins[:N + 1]),
                          outer_verified=all(b.verified for b in outs[:N + 1]))
        good_in, good_out = counted_basins(ins, N), counted_basins(outs, N)
        if len(good_in) <= N:
            rep.notes.append(f"inner basins {[b.steps for b in ins[:N + 1] if not b.verified]} "
                             "are not verified and are left out of the union")
        rep.inner_area = union_area(ins, N, sl)
        rep.outer_area = union_area(outs, N, sl)
        a = rng.uniform(sl.lower[0], sl.upper[0], samples)
        b = rng.uniform(sl.lower[1], sl.upper[1], samples)
        x = sl.points(a, b, model.n)
        z = x / np.asarray(model.scale)[None, :]
        if good_in:
            # states inside the inner basin, drawn from its exact row intervals (so that
            # thin basins get samples too)
            xin = _sample_rows(basin_rows(good_in, sl), sl, model.n, rng, samples)
            xin = xin[np.any([b.contains(xin) for b in good_in], axis=0)]
            zin = xin / np.asarray(model.scale)[None, :]
            if zin.shape[0]:
                pol = BangBangPolicy(model, good_in)
                ok = simulate(model, zin, pol.as_sim(), pol.first_phase(zin), ib.radius,
                              horizon, dt)
                rep.capture_rate_inside_inner = float(ok.mean())
                rep.inside_inner_samples = int(zin.shape[0])
        outside = np.ones(samples, dtype=bool)
        for b in good_out:
            outside &= ~b.contains(x)
        rep.outside_outer_samples = int(outside.sum())
        captured = np.zeros(samples, dtype=bool)
        if outside.any():
            for pol in policy_family(model):
                phase = np.full(int(outside.sum()), N)
                ok = simulate(model, z[outside], pol, phase, ob.radius, outer_horizon, dt)
                captured[np.flatnonzero(outside)[ok]] = True
        rep.captured_outside_outer = int(captured.sum())
        reports.append(rep)
    return reports


def _sample_rows(rows: list, sl: Slice, n: int, rng, count: int) -> np.ndarray:
    """Uniform samples of the union of intervals per row (physical states on ``sl``)."""
    lengths = np.array([sum(b - a for a, b in r) for r in rows])
    if lengths.sum() <= 0:
        return np.zeros((0, n))
    values = sl.row_values()
    pick = rng.choice(len(rows), size=count, p=lengths / lengths.sum())
    a = np.empty(count)
    for k, r in enumerate(pick):
        iv = rows[r]
        w = np.array([b - lo for lo, b in iv])
        j = rng.choice(len(iv), p=w / w.sum())
        a[k] = rng.uniform(iv[j][0], iv[j][1])
    b = values[pick] + sl.row_height * rng.uniform(-0.5, 0.5, count)
    return sl.points(a, b, n)
