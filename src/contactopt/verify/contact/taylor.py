"""Multivariate Taylor polynomials of CasADi expressions (6.2.5, 6.4.4).

The coefficient of x^α is ∂^α f(x0)/α!, computed from exact symbolic derivatives
(one derivative per monomial, each from its parent monomial's), evaluated in one call.
Any smooth operation is allowed; a non-smooth one (if_else, fabs) at x0 is reported."""
from __future__ import annotations

from math import factorial
from typing import Sequence

import casadi as ca
import numpy as np

from ...errors import ModelError
from ...sos import Poly
from ...sos.monomials import monomial_basis


def taylor_polys(expr, x, x0, degree: int, names: Sequence[str], what: str) -> list[Poly]:
    """Taylor polynomials of degree ``degree`` of every entry of ``expr`` in ``x`` about
    ``x0``, over the indeterminates ``names`` (the shifted coordinates x − x0)."""
    n = x.numel()
    expr = ca.vec(expr)
    basis = monomial_basis(n, degree, 0)
    order = np.argsort(basis.sum(axis=1), kind="stable")
    basis = basis[order]
    derivs: dict[tuple, ca.SX] = {tuple([0] * n): expr}
    for alpha in basis[1:]:
        alpha = tuple(int(a) for a in alpha)
        i = max(k for k in range(n) if alpha[k])
        parent = list(alpha)
        parent[i] -= 1
        derivs[alpha] = ca.jacobian(derivs[tuple(parent)], x[i])
    keys = [tuple(int(a) for a in alpha) for alpha in basis]
    f = ca.Function("taylor", [x], [ca.horzcat(*[derivs[k] for k in keys])])
    vals = np.asarray(f(np.asarray(x0, float)), dtype=float).reshape(expr.numel(), len(keys))
    if not np.all(np.isfinite(vals)):
        raise ModelError(f"{what}: its Taylor coefficients at the equilibrium are not finite "
                         "(a singular or non-smooth term there)")
    scale = np.array([np.prod([factorial(a) for a in k]) for k in keys], dtype=float)
    exps = np.array(keys, dtype=np.int64).reshape(len(keys), n)
    return [Poly(tuple(names), exps, vals[r] / scale) for r in range(expr.numel())]
