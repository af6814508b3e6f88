"""Closed-form moments of monomials over boxes and balls.

The volume objectives of 6.3.2 (trace of G_I) and 7.3.1 (∫ over B_R of V, eq. (I) and (B))
are linear in a polynomial's coefficients because ∫ x^α is known in closed form:

- box [a, b]: ∏_i (b_i^{α_i+1} − a_i^{α_i+1}) / (α_i + 1);
- ball of radius R centred at 0 in n dimensions: zero unless every α_i is even, else
  2 ∏_i Γ(β_i) / Γ(Σ_i β_i) · R^{|α|+n} / (|α|+n), with β_i = (α_i + 1)/2 (the sphere
  moment times the radial integral).
"""
from __future__ import annotations

import numpy as np
from scipy.special import gammaln


def box_moments(exps: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """∫_box x^α dx for each exponent row α."""
    p = exps + 1.0
    per_axis = (upper[None, :] ** p - lower[None, :] ** p) / p
    return np.prod(per_axis, axis=1)


def ball_moments(exps: np.ndarray, radius: float) -> np.ndarray:
    """∫_{‖x‖≤R} x^α dx for each exponent row α."""
    n = exps.shape[1]
    out = np.zeros(exps.shape[0])
    even = np.all(exps % 2 == 0, axis=1)
    if not np.any(even):
        return out
    e = exps[even].astype(float)
    beta = (e + 1.0) / 2.0
    deg = e.sum(axis=1)
    log_sphere = np.log(2.0) + gammaln(beta).sum(axis=1) - gammaln(beta.sum(axis=1))
    out[even] = np.exp(log_sphere) * radius ** (deg + n) / (deg + n)
    return out
