"""Assemble a :class:`TrajectoryProgram` into one CasADi NLP and solve it.

The NLP is SX throughout (exact sparse Jacobians and Hessians). The complementarity
strategy's schedule parameter (ε or ρ) is the NLP parameter ``p``, so one solver object
serves every stage, each warm-started from the last. IPOPT is the default with the
settings DESIGN.md measured (``mu_strategy='adaptive'``, ``bound_relax_factor=0``); any
``nlpsol`` plugin can be named instead.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import signal
import threading
import time
import warnings
from pathlib import Path
from dataclasses import dataclass, field, fields, replace
from typing import Callable

import casadi as ca
import numpy as np

from ..errors import ModelError, SolveError, SolverUnavailable
from .complementarity import Relaxation, natural_residual, strategy_named
from .program import ConstraintKind, TrajectoryProgram
from .result import ProgramResult, StageReport, Status, status_from_stats

IPOPT_DEFAULTS = {"mu_strategy": "adaptive", "bound_relax_factor": 0.0, "tol": 1e-9,
                  "constr_viol_tol": 1e-9, "max_iter": 3000, "print_level": 0}


@dataclass(frozen=True)
class SolverOptions:
    """How to solve. Unknown keys are refused (:meth:`from_dict`).

    solver : any CasADi nlpsol plugin ("ipopt", "uno", "sqpmethod", …)
    plugin_options : passed to the plugin (for IPOPT merged over IPOPT_DEFAULTS)
    strategy : complementarity strategy (name or object), default ε-relaxation
    feasibility_tol : a result is a success only when every group's residual is below it
    progress : print one line per iteration (or a callable receiving a dict)
    raise_on_failure : raise SolveError (carrying the result) instead of returning it
    max_iter : iteration limit per stage
    """

    solver: str = "ipopt"
    plugin_options: dict = field(default_factory=dict)
    strategy: object = field(default_factory=Relaxation)
    feasibility_tol: float = 1e-6
    progress: bool | Callable = False
    raise_on_failure: bool = True
    max_iter: int = 3000

    @classmethod
    def from_dict(cls, options: dict | None) -> "SolverOptions":
        """Options from a dict (unknown keys refused, naming the known ones)."""
        if isinstance(options, SolverOptions):
            return options
        options = dict(options or {})
        known = {f.name for f in fields(cls)}
        bad = sorted(set(options) - known)
        if bad:
            raise ModelError(f"unknown solver option(s) {bad}; known: {sorted(known)}")
        return cls(**options)


class _Progress(ca.Callback):
    """IPOPT iteration callback: objective, infeasibility, complementarity, ε."""

    def __init__(self, nx, ng, report: Callable, stage: dict):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.report, self.stage = nx, ng, report, stage
        self.iteration = 0
        self.construct("contactopt_progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iteration += 1
        self.report(self.iteration, np.asarray(arg[0]).ravel(), float(arg[1]), self.stage)
        return [0]


@dataclass
class _Assembled:
    x: ca.SX
    n_program: int
    lbx: np.ndarray
    ubx: np.ndarray
    x0: np.ndarray
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    f: ca.SX
    p: ca.SX
    groups: ca.Function     # program x -> every group's values (and G, H)
    group_layout: list      # (name, kind, n, lower, upper)
    pairs: tuple = ()       # (α indices, β indices) of each complementarity group's slacks


def assemble(program: TrajectoryProgram, strategy) -> _Assembled:
    """The NLP of ``program`` with complementarity reformulated by ``strategy``."""
    x, lbx, ubx, x0 = program.decision_vector()
    p = ca.SX.sym("schedule_parameter")
    gs, lbg, ubg, extra, elo, eup, ex0 = [], [], [], [], [], [], []
    f = ca.SX(0)
    for _, expr in program.costs.values():
        f = f + expr
    layout, outs, pairs = [], [], []
    offset = x.numel()
    for g in program.groups.values():
        h = g.handle
        if h.kind is ConstraintKind.COMPLEMENTARITY:
            G0 = ca.Function("G0", [x], [g.expr])(x0).full().ravel()
            H0 = ca.Function("H0", [x], [g.other])(x0).full().ravel()
            r = strategy.reformulate(h.name.replace(":", "_"), g.expr, g.other, G0, H0, p)
            extra.append(r.slacks), elo.append(r.lower), eup.append(r.upper)
            n = g.expr.numel()
            pairs.append((offset + np.arange(n), offset + n + np.arange(n)))
            offset += r.slacks.numel()
            ex0.append(r.guess)
            gs.append(r.g), lbg.append(r.g_lower), ubg.append(r.g_upper)
            f = f + r.cost
            outs += [g.expr, g.other]
            layout.append((h.name, h.kind, g.expr.numel(), None, None))
        else:
            gs.append(g.expr), lbg.append(g.lower), ubg.append(g.upper)
            outs.append(g.expr)
            layout.append((h.name, h.kind, g.expr.numel(), g.lower, g.upper))
    cat = (lambda a: np.concatenate(a) if a else np.zeros(0))
    group_fn = ca.Function("groups", [x], outs or [ca.SX(0, 1)])
    return _Assembled(ca.vertcat(x, *extra), x.numel(), np.r_[lbx, cat(elo)],
                      np.r_[ubx, cat(eup)], np.r_[x0, cat(ex0)],
                      ca.vertcat(*gs) if gs else ca.SX(0, 1), cat(lbg), cat(ubg), f, p,
                      group_fn, layout, tuple(pairs))


def group_residuals(nlp: _Assembled, x_program: np.ndarray) -> dict[str, float]:
    """Max violation of every constraint group (natural residual for complementarity)."""
    vals = nlp.groups(x_program)
    vals = [np.asarray(v).ravel() for v in (vals if isinstance(vals, (list, tuple)) else [vals])]
    out, i = {}, 0
    for name, kind, n, lo, up in nlp.group_layout:
        if kind is ConstraintKind.COMPLEMENTARITY:
            out[name] = natural_residual(vals[i], vals[i + 1])
            i += 2
        else:
            v = vals[i]
            viol = np.maximum(np.maximum(lo - v, v - up), 0.0) if n else np.zeros(0)
            out[name] = float(np.max(viol)) if n else 0.0
            i += 1
    return out


def _complementarity(res: dict, nlp: _Assembled) -> float:
    comp = [res[n] for n, k, *_ in nlp.group_layout if k is ConstraintKind.COMPLEMENTARITY]
    return max(comp, default=0.0)


def _print_progress(iteration, x, f, stage):
    print(f"  stage {stage['index']} p={stage['parameter']:.1e} it {iteration:4d} "
          f"J={f:.6e} inf={stage['inf'](x):.2e} compl={stage['compl'](x):.2e}", flush=True)


class SolveInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a solve. ``last_iterate`` is the result at the iterate the solver
    had reached (status ``interrupted``), so callers can save it before stopping."""

    def __init__(self, message: str, last_iterate=None):
        super().__init__(message)
        self.last_iterate = last_iterate


class _SigintFlag:
    """Records whether SIGINT arrived while solving; the interrupt itself is still raised,
    so CasADi stops the solver (it returns the current iterate instead of raising)."""

    def __enter__(self):
        self.fired, self._old = False, None
        if threading.current_thread() is threading.main_thread():
            def handler(signum, frame):
                self.fired = True
                raise KeyboardInterrupt
            try:
                self._old = signal.signal(signal.SIGINT, handler)
            except (ValueError, TypeError):
                self._old = None
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False


_STOP = {"requested": False}   # set by Ctrl-C; the remaining stages of the solve are skipped


_DERIVATIVES: dict = {}   # NLP structure hash -> an nlpsol's cache() (derivative functions)
_DERIVATIVES_KEPT = 2


def _structure_key(nlp: "_Assembled", solver: str) -> str:
    """Hash of the NLP's expressions: programs built alike (e.g. the same gait problem
    with other initial guesses) share it, and then their derivative functions."""
    fn = ca.Function("nlp", [nlp.x, nlp.p], [nlp.f, nlp.g])
    return solver + ":" + hashlib.sha256(fn.serialize().encode()).hexdigest()


def _remember_derivatives(key: str, solver) -> None:
    _DERIVATIVES.pop(key, None)
    _DERIVATIVES[key] = solver.cache()
    while len(_DERIVATIVES) > _DERIVATIVES_KEPT:
        _DERIVATIVES.pop(next(iter(_DERIVATIVES)))


_BLAS_LIMITED = False


def _limit_blas_threads() -> None:
    """IPOPT's MUMPS calls CasADi's bundled OpenBLAS, threaded by default; on the small
    KKT systems of trajectory programs threads only add contention (measured on the 2-core
    machine: a third of the CPU time in the kernel). One thread unless
    ``$CONTACTOPT_BLAS_THREADS`` says otherwise; done once per process."""
    global _BLAS_LIMITED
    if _BLAS_LIMITED:
        return
    _BLAS_LIMITED = True
    lib = Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"
    try:
        n = int(os.environ.get("CONTACTOPT_BLAS_THREADS", "1"))
        ctypes.CDLL(str(lib)).openblas_set_num_threads(n)
    except (OSError, AttributeError, ValueError):
        pass    # another build of CasADi: leave its BLAS as it is


IPOPT_WARM = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
              "warm_start_slack_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9,
              "mu_init": 1e-6}


def _plugin_option_names(solver: str) -> list:
    try:
        return list(ca.nlpsol_options(solver))
    except RuntimeError:
        raise SolverUnavailable(f"no CasADi nlpsol plugin named {solver!r}") from None


def _make_solver(nlp: _Assembled, options: SolverOptions, stage: dict, warm: bool = False,
                 cache: dict | None = None):
    """An nlpsol for ``nlp``; ``cache`` (another solver's ``cache()``) reuses its
    derivative functions, so a second solver of the same NLP costs no symbolic work."""
    opts: dict = {"cache": cache} if cache else {}
    plugin = dict(options.plugin_options)
    if options.solver == "ipopt":
        _limit_blas_threads()
        plugin = {**IPOPT_DEFAULTS, "max_iter": options.max_iter, **(IPOPT_WARM if warm else {}),
                  **plugin}
        opts["ipopt"] = plugin
        opts["print_time"] = False
    elif options.solver in _plugin_option_names(options.solver):
        opts[options.solver] = plugin       # plugins with their own option tree (uno, …)
        opts["print_time"] = False
    else:
        opts.update(plugin)
    if options.progress:
        report = options.progress if callable(options.progress) else _print_progress
        cb = _Progress(nlp.x.numel(), nlp.g.numel(), report, stage)
        opts["iteration_callback"] = cb
        stage.setdefault("callbacks", []).append(cb)  # keep alive while solving
    try:
        return ca.nlpsol(f"co_{options.solver}", options.solver,
                         {"x": nlp.x, "f": nlp.f, "g": nlp.g, "p": nlp.p}, opts)
    except RuntimeError as err:
        raise SolverUnavailable(f"CasADi could not create the {options.solver!r} solver: "
                                f"{str(err).splitlines()[-1]}") from None


def solve_program(program: TrajectoryProgram, options=None, *, metadata=None) -> ProgramResult:
    """Solve ``program`` over the strategy's schedule; see :class:`SolverOptions`."""
    options = SolverOptions.from_dict(options)
    strategy = strategy_named(options.strategy)
    t0 = time.perf_counter()
    nlp = assemble(program, strategy)
    stage: dict = {"index": 0, "parameter": 0.0}
    if options.progress:
        seen: dict = {}

        def residuals(x):   # one evaluation per iterate for both numbers
            if seen.get("x") is not x:
                seen["x"], seen["res"] = x, group_residuals(nlp, x[:nlp.n_program])
            return seen["res"]

        stage["inf"] = lambda x: max([v for k, v in residuals(x).items()
                                      if k not in _comp_names(nlp)] + [0.0])
        stage["compl"] = lambda x: _complementarity(residuals(x), nlp)
    key = _structure_key(nlp, options.solver)
    solver = _make_solver(nlp, options, stage, cache=_DERIVATIVES.get(key))
    _remember_derivatives(key, solver)
    warm = (_make_solver(nlp, options, stage, warm=True, cache=solver.cache())
            if options.solver == "ipopt" and len(strategy.schedule) > 1 else solver)
    build = time.perf_counter() - t0
    _STOP["requested"] = False
    xk, lam = nlp.x0, None
    stages, iters, total = [], 0, 0.0
    for i, value in enumerate(strategy.schedule):
        stage.update(index=i, parameter=value)
        prev = stages[-1].status if stages else Status.SOLVED.value
        before, lam_before = xk, lam
        tighten = bool(value == 0.0 and i and nlp.pairs
                       and strategy.name != "fischer-burmeister")
        if not i and value == 0.0 and nlp.pairs and getattr(strategy, "tighten_guess", False):
            xk, lam, st, report = _polish(warm, nlp, xk, lam)   # the guess's branch
        elif tighten and getattr(strategy, "tighten_first", False):
            tried = _polish(warm, nlp, before, lam_before)
            if _accepted(tried[2], tried[3], options, nlp, tried[0],
                         getattr(strategy, "accept_acceptable", False)):
                xk, lam, st, report = tried
            else:       # the plain ε = 0 solve from the same point
                iters, total = iters + tried[3].iterations, total + tried[3].time_s
                xk, lam, st, report = _run_stage(warm, nlp, before, lam_before, value,
                                                 nlp.ubx)
        else:
            xk, lam, st, report = _run_stage(warm if i else solver, nlp, xk, lam, value,
                                             nlp.ubx)
            if tighten and st is not Status.SOLVED:
                polished = _polish(warm, nlp, before, lam_before)
                if polished[2] is Status.SOLVED:
                    iters, total = iters + report.iterations, total + report.time_s
                    xk, lam, st, report = polished
                else:
                    iters += polished[3].iterations
                    total += polished[3].time_s
        iters += report.iterations
        total += report.time_s
        stages.append(report)
        if st is Status.INTERRUPTED or not np.all(np.isfinite(xk)):
            break
    res = group_residuals(nlp, xk[:nlp.n_program])
    if (st in (Status.SOLVER_ERROR, Status.INFEASIBLE) and len(stages) > 1
            and prev == Status.SOLVED.value
            and max(res.values(), default=0.0) <= options.feasibility_tol):
        st = Status.FEASIBLE  # the last (ε = 0) stage restored feasibility uncertified
    if st is Status.INTERRUPTED:
        last = _finish(program, nlp, xk, res, stages, st, iters, total, build,
                       replace(options, raise_on_failure=False), strategy, metadata)
        raise SolveInterrupted(f"program {program.name!r} interrupted after {iters} "
                               f"iterations (last iterate kept)", last)
    return _finish(program, nlp, xk, res, stages, st, iters, total, build, options,
                   strategy, metadata)


def _accepted(status, report: StageReport, options: SolverOptions, nlp=None, x=None,
              acceptable: bool = False) -> bool:
    """A tightened ε = 0 solve is kept when IPOPT certified it and it is complementary;
    with ``acceptable`` (``Relaxation.accept_acceptable``) also when IPOPT stopped at its
    acceptable level and every group's recomputed residual is within the tolerance."""
    tol = options.feasibility_tol
    if status is Status.SOLVED:
        return report.complementarity <= tol
    if acceptable and status is Status.INACCURATE and nlp is not None:
        res = group_residuals(nlp, x[:nlp.n_program])
        return max(res.values(), default=0.0) <= tol
    return False


def _polish(solver, nlp: _Assembled, x_prev, lam):
    """ε = 0 on the branch the last relaxed stage identified: of each pair (α_i, β_i)
    the smaller is fixed at 0 (the tightened NLP of MPCC theory), which has the
    constraint qualifications that α_i β_i ≤ 0 lacks. A fallback when the plain ε = 0
    solve is not certified."""
    ubx, x0 = nlp.ubx.copy(), x_prev.copy()
    for a, b in nlp.pairs:
        zero = np.where(x_prev[a] <= x_prev[b], a, b)
        ubx[zero] = 0.0
        x0[zero] = 0.0
    return _run_stage(solver, nlp, x0, lam, 0.0, ubx)


def _run_stage(solver, nlp: _Assembled, x0, lam, value: float, ubx):
    """One warm-started solve at schedule parameter ``value`` (none after a Ctrl-C)."""
    if _STOP["requested"]:
        return x0, lam, Status.INTERRUPTED, StageReport(
            value, Status.INTERRUPTED.value, "not run (interrupted)", 0, float("nan"),
            float("nan"), 0.0)
    args = dict(x0=x0, lbx=nlp.lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=value)
    if lam is not None:
        args.update(lam_x0=lam[0], lam_g0=lam[1])
    ts = time.perf_counter()
    with _SigintFlag() as interrupt:
        sol = solver(**args)
    dt = time.perf_counter() - ts
    stats = solver.stats()
    xk = sol["x"].full().ravel()
    lam = (sol["lam_x"].full().ravel(), sol["lam_g"].full().ravel())
    _STOP["requested"] = _STOP["requested"] or interrupt.fired
    st = Status.INTERRUPTED if interrupt.fired else status_from_stats(stats)
    res = group_residuals(nlp, xk[:nlp.n_program])
    report = StageReport(value, st.value, str(stats.get("return_status", "")),
                         int(stats.get("iter_count", 0)), float(sol["f"]),
                         _complementarity(res, nlp), dt)
    return xk, lam, st, report


def check_program(program: TrajectoryProgram, result: ProgramResult,
                  tol: float = 1e-6) -> tuple[bool, dict[str, float]]:
    """Recompute every group's residual and the bounds at ``result``'s values from the
    program's own expressions (no solver, no reformulation slacks): (passed, residuals)."""
    x, lbx, ubx, _ = program.decision_vector()
    flat = []
    for b in program.blocks.values():
        if b.name not in result.values:
            raise ModelError(f"check: the result has no values for block {b.name!r}")
        arr = np.asarray(result.values[b.name], float)
        if arr.shape != (b.copies, b.size):
            raise ModelError(f"check: block {b.name!r} has shape {arr.shape}, the program "
                             f"needs {(b.copies, b.size)}")
        flat.append((arr / b.scales()).ravel())
    xv = np.concatenate(flat) if flat else np.zeros(0)
    res = {}
    for g in program.groups.values():
        h = g.handle
        if h.kind is ConstraintKind.COMPLEMENTARITY:
            G, H = (ca.Function("e", [x], [e])(xv).full().ravel() for e in (g.expr, g.other))
            res[h.name] = natural_residual(G, H)
        else:
            v = ca.Function("e", [x], [g.expr])(xv).full().ravel()
            res[h.name] = float(np.max(np.maximum(np.maximum(g.lower - v, v - g.upper), 0.0),
                                       initial=0.0))
    res["bounds"] = float(np.max(np.maximum(np.maximum(lbx - xv, xv - ubx), 0.0)
                                 * program.scales(), initial=0.0))
    return max(res.values(), default=0.0) <= tol, res


def _comp_names(nlp):
    return {n for n, k, *_ in nlp.group_layout if k is ConstraintKind.COMPLEMENTARITY}


def _finish(program, nlp, xk, res, stages, st, iters, total, build, options, strategy,
            metadata) -> ProgramResult:
    xp = xk[:nlp.n_program]
    res = dict(res)
    res["bounds"] = float(np.max(np.maximum(np.maximum(nlp.lbx[:nlp.n_program] - xp,
                                                       xp - nlp.ubx[:nlp.n_program]), 0.0)
                                 * program.scales(), initial=0.0))
    worst = max(res.values(), default=0.0)
    status = st
    if st in (Status.SOLVED, Status.INACCURATE, Status.FEASIBLE):
        ok = Status.FEASIBLE if st is Status.FEASIBLE else Status.SOLVED
        status = ok if worst <= options.feasibility_tol else Status.INACCURATE
    xs = nlp.x[:nlp.n_program]
    costs = {name: float(ca.Function("cost", [xs], [e])(xp))
             for name, (_, e) in program.costs.items()}
    f_prog = float(sum(costs.values()))
    message = "" if status is Status.SOLVED else (
        f"{status.value}: solver said {stages[-1].solver_status!r}; worst residual "
        f"{worst:.2e} in {max(res, key=res.get)!r} (tolerance {options.feasibility_tol:g})")
    if status is Status.FEASIBLE:
        warnings.warn(f"program {program.name!r}: {message}", RuntimeWarning, stacklevel=3)
    success = status in (Status.SOLVED, Status.FEASIBLE)
    result = ProgramResult(status, success, f_prog, program.unpack(xp), res,
                           tuple(stages), iters, total, build, options.solver, strategy.name,
                           message, {**dict(metadata or {}), "costs": costs})
    if not result.success and options.raise_on_failure:
        raise SolveError(f"program {program.name!r} failed: {message}", status=status,
                         last_iterate=result, problem=program)
    return result
