"""Block projected Gauss–Seidel on the step LCP: the fallback when Lemke fails.

The Stewart–Trinkle LCP (3.10)–(3.13) has zero diagonal entries (the γ rows), so plain
PGS does not apply to it, and a coordinate-wise PGS on (λ_N, λ_T) oscillates when a
contact's normal and tangential impulses are strongly coupled (saturated friction lifts
the contact, which releases the friction, ...). This fallback sweeps over the contacts
instead (nonsmooth Gauss–Seidel, Jean and Moreau): for each contact it solves the
contact's own small LCP — its normal row, its d friction rows and its γ row — exactly by
Lemke's method, with the other contacts' impulses held fixed, and it repeats until the
complementarity residual of the whole LCP is below tolerance. A SolveError carries the
iterate if it does not converge.
"""
from __future__ import annotations

import numpy as np

from ..errors import SolveError
from .contact_lcp import ContactLayout
from .lcp import Lemke, residual


def contact_blocks(layout: ContactLayout) -> list[np.ndarray]:
    """The LCP indices of each unilateral constraint: normal, friction rows, γ."""
    blocks = []
    for i in range(layout.m):
        idx = [i]
        if i in layout.friction:
            f = layout.friction.index(i)
            idx += list(range(layout.m + f * layout.d, layout.m + (f + 1) * layout.d))
            idx.append(layout.m + layout.nd + f)
        blocks.append(np.array(idx))
    return blocks


def block_gauss_seidel(M: np.ndarray, b: np.ndarray, layout: ContactLayout, *,
                       max_sweeps: int = 2000, tol: float = 1e-8,
                       solver: Lemke | None = None) -> np.ndarray:
    """The LCP unknowns z = [λ_N, λ_D, γ] by block Gauss–Seidel over the contacts."""
    solver = solver or Lemke()
    blocks = contact_blocks(layout)
    z = np.zeros(len(b))
    res = np.inf
    for _ in range(max_sweeps):
        for idx in blocks:
            local_b = b[idx] + M[idx] @ z - M[np.ix_(idx, idx)] @ z[idx]
            sol = solver.solve(M[np.ix_(idx, idx)], local_b, check=False)
            if sol.success:
                z[idx] = sol.z
        res = residual(M, b, z)
        if res <= tol:
            return z
    raise SolveError(f"the block Gauss–Seidel fallback did not converge in {max_sweeps} "
                     f"sweeps (complementarity residual {res:.2e})",
                     status="gauss_seidel_iteration_limit", last_iterate=z,
                     problem=(M.copy(), b.copy()))
