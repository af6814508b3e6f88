"""What every DIRCON study records from its solve and its independent check (one place)."""
from __future__ import annotations

import os


def record_seed(ctx, seed: int, result) -> None:
    """Status, cost and iterations of one seeded solve (the 5.5 robustness runs)."""
    ctx.metric(f"seed_{seed}_status", result.status.value)
    ctx.metric(f"seed_{seed}_cost", result.objective)
    ctx.metric(f"seed_{seed}_iterations", result.program.iterations)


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
