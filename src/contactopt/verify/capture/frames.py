"""The volume-proxy ellipsoid of the inner programs, taken from an outer approximation.

(I) and (B) minimize ∫ V over a prescribed region as a proxy for the volume of {V < 1}.
Over the ball B_R (the thesis's choice) a basin much thinner in one direction than in
another — the LIPM's capture strip is 0.1 m wide and several metres long — barely
rewards growth along its long axis: ∫_{B_R} xᵀQx ∝ trace Q is dominated by the thin
direction. We use instead the ellipsoid of inertia of the outer approximation (computed
first, no alternation): E = {M ζ : ‖ζ‖ ≤ 1} with M Mᵀ = (n + 2) E[z zᵀ] over the outer
set (the ellipsoid with the same second moments, for a uniform ellipsoid exactly itself).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ...errors import ModelError
from .basin import Basin


def inertia_frame(outer: Basin, samples: int = 60000, seed: int = 0) -> tuple:
    """M (rows, as a tuple) of the ellipsoid of inertia of ``outer`` (normalized state)."""
    n = len(outer.states)
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(samples, n))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    z = g * outer.radius * rng.random((samples, 1)) ** (1.0 / n)
    keep = outer.at_start().evaluate(z) >= outer.level - outer.tolerance
    if keep.sum() < 10 * n:
        raise ModelError(f"the outer {outer.steps}-step basin of {outer.model} holds too few "
                         f"samples ({keep.sum()}) to fit a volume-proxy ellipsoid")
    C = z[keep].T @ z[keep] / keep.sum()
    M = np.real(sla.sqrtm((n + 2) * C))
    return tuple(tuple(float(v) for v in row) for row in M)
