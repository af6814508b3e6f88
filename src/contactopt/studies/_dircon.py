"""What every DIRCON study records from its solve and its independent check, the mesh
refinement that seeds a finer problem from a solved one, and a plan's checkpoint (loaded
on ``--resume``, else solved and saved) (one place)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import DimensionError, ModelError
from ..trajopt.collocation import hermite
from ..trajopt.dircon_result import DirconResult


def load_or_solve(path, system, solve, resume: bool):
    """``solve()`` → (result, its times), saved at ``path`` (a stem) when given; with
    ``resume`` and ``path`` saved by an earlier run, the result is loaded instead and the
    times are None."""
    if resume and path is not None and Path(path).with_suffix(".json").exists():
        return DirconResult.load(path, system), None
    result, wall = solve()
    if path is not None:
        result.save(path)
    return result, wall


def record_seed(ctx, seed: int, result) -> None:
    """Status, cost and iterations of one seeded solve (the 5.5 robustness runs)."""
    ctx.metric(f"seed_{seed}_status", result.status.value)
    ctx.metric(f"seed_{seed}_cost", result.objective)
    ctx.metric(f"seed_{seed}_iterations", result.program.iterations)


def check_integration(ctx, chk, bound: float, note: str = "") -> None:
    """The ``integration_error`` check: every interval re-integrated by DOP853 from its
    knot (the independent check's one-step state error) below ``bound``; the open-loop
    error over a mode is quoted beside it, with ``note``."""
    err, shown = chk.integration_error, (lambda x: "none" if x is None else f"{x:.2e}")
    ctx.check("integration_error", err is not None and err < bound,
              f"every interval re-integrated by DOP853 from its knot: max one-step state "
              f"error {shown(err)} (bound {bound:g}; open loop over a mode "
              f"{shown(chk.open_loop_error)}{note})")


def record_check(ctx, result, chk, *, manifold: bool = True) -> None:
    """Solve times, iterations, the machine load and ``chk.metrics()`` as metrics; the
    recomputed residuals (and, with ``manifold``, |φ| at the knots) as checks."""
    ctx.metric("solve_time_s", result.program.solve_time_s)
    ctx.metric("build_time_s", result.program.build_time_s)
    ctx.metric("load_average", list(os.getloadavg()))
    ctx.metric("iterations", result.program.iterations)
    for name, value in chk.metrics().items():
        ctx.metric(name, value)
    ctx.check("residuals_recomputed", chk.passed,
              f"max recomputed residual {max(chk.residuals.values()):.2e}")
    if manifold:
        ctx.check("on_manifold", chk.manifold_violation < 1e-6,
                  f"max constraint violation at the knots {chk.manifold_violation:.2e}")


def piece_state(result, piece: int, t):
    """(q, v, u, v̇, λ) of mode ``piece`` of a DIRCON result at times ``t`` inside it: its
    cubic Hermite splines (3.3.1) for q and v, first-order holds for u, v̇ and λ. Unlike
    ``result.interpolate`` a time on the piece's last knot stays in this piece (pre-impact)."""
    p, s = result.pieces[piece], result.system
    ks = list(p.knots)
    tk = result.t[ks]
    t = np.clip(np.atleast_1d(np.asarray(t, float)), tk[0], tk[-1])
    out = [np.zeros((t.size, n)) for n in (result.q.shape[1], result.v.shape[1],
                                           result.u.shape[1], result.v.shape[1],
                                           p.lam.shape[1])]
    for n, ti in enumerate(t):
        i = int(np.clip(np.floor((ti - tk[0]) / p.h), 0, len(ks) - 2))
        w = (ti - tk[i]) / p.h
        k0, k1 = ks[i], ks[i + 1]
        q0, q1, v0, v1 = result.q[k0], result.q[k1], result.v[k0], result.v[k1]
        out[0][n] = hermite(w, q0, q1, s.qdot(q0, v0), s.qdot(q1, v1), p.h)[0][0]
        out[1][n] = hermite(w, v0, v1, result.vdot[k0], result.vdot[k1], p.h)[0][0]
        for arr, vals in ((out[2], result.u), (out[3], result.vdot)):
            arr[n] = (1 - w) * vals[k0] + w * vals[k1]
        out[4][n] = (1 - w) * p.lam[i] + w * p.lam[i + 1]
    return out


def seed_from_result(prob, coarse, spans=None) -> None:
    """Mesh refinement: seed every block of ``prob`` from a solved ``coarse`` result.
    ``spans[j] = (c, a, b)``: mode j of ``prob`` covers the fractions a…b of coarse mode c
    (same active set); default: mode j is all of coarse mode j. q, v from the coarse
    cubic splines at the new knots, u, v̇ and the forces from first-order holds, the steps
    from the spans' durations, offsets and impulses as they were (zero between two modes
    cut from one coarse mode)."""
    p = prob.program
    spans = spans or [(j, 0.0, 1.0) for j in range(len(prob.modes))]
    if len(spans) != len(prob.modes):
        raise DimensionError(f"seed_from_result: {len(spans)} spans for {len(prob.modes)} modes")
    blocks = {n: np.array(p.block(n).guess).reshape(prob.n_knots, -1)
              for n in ("q", "v", "u", "vdot")}
    for j, (c, a, b) in enumerate(spans):
        piece = coarse.pieces[c]
        if tuple(piece.active) != tuple(prob.modes[j].active):
            raise ModelError(f"seed_from_result: mode {prob.modes[j].name!r} holds "
                             f"{prob.modes[j].active}, coarse mode {piece.name!r} "
                             f"{piece.active}")
    for j, (c, a, b) in enumerate(spans):
        piece = coarse.pieces[c]
        t0, t1 = coarse.t[piece.knots[0]], coarse.t[piece.knots[-1]]
        ks = prob.knots(j)
        ts = t0 + (t1 - t0) * np.linspace(a, b, len(ks))
        Q, V, U, A, lam = piece_state(coarse, c, ts)
        for name, arr in zip(("q", "v", "u", "vdot"), (Q, V, U, A)):
            blocks[name][list(ks)] = arr
        p.set_guess(f"lambda:{j}", lam)
        p.set_guess(f"lambda_c:{j}", 0.5 * (lam[:-1] + lam[1:]))
        p.set_guess(f"offset:{j}", piece.offset)
        h = p.block(f"h:{j}")
        h.guess[:] = np.clip((t1 - t0) * (b - a) / (len(ks) - 1), h.lower, h.upper)
        if j + 1 < len(prob.modes):
            nxt = spans[j + 1][0]
            p.set_guess(f"impulse:{j}", coarse.impulses[c] if nxt != c
                        else np.zeros(p.block(f"impulse:{j}").size))
    for name, arr in blocks.items():
        p.set_guess(name, arr)
