"""Static nominals: a configuration held still in contact, e.g. standing (for 5.3's QP).

:func:`static_equilibrium` finds the input and constraint forces that hold q at rest,
``B u + J_aᵀ λ = C(q, 0)``, as the least-norm solution in u (forces free), and checks the
friction cones; :func:`static_nominal` repeats it over a time grid as a
:class:`~contactopt.control.nominal.Nominal`.
"""
from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..model import ContactSystem
from .linearize import ActiveSet, ConstrainedDynamics
from .nominal import Nominal


def static_equilibrium(system: ContactSystem, q, active=()) -> tuple[np.ndarray, np.ndarray]:
    """(u, λ on the active rows' basis) holding q still; ModelError if none exists or a
    contact would pull or slip (|λ_T| > μ λ_N)."""
    dyn = ConstrainedDynamics(system)
    active = ActiveSet.of(active)
    rows = dyn.rows_at(q, active)
    H, C, J, _, _ = dyn.terms(np.asarray(q, float), np.zeros(system.nv))
    Ja = J[rows]
    B = np.asarray(system.B, float).reshape(system.nv, system.nu)
    # u of least norm: eliminate λ with the projector onto null(J_aᵀ)ᵀ
    N = np.eye(system.nv) - Ja.T @ np.linalg.pinv(Ja.T) if len(rows) else np.eye(system.nv)
    u = np.linalg.lstsq(N @ B, N @ C.ravel(), rcond=None)[0]
    lam = np.linalg.lstsq(Ja.T, C.ravel() - B @ u, rcond=None)[0] if len(rows) else \
        np.zeros(0)
    residual = np.abs(B @ u + Ja.T @ lam - C.ravel()).max(initial=0.0)
    if residual > 1e-8 * max(1.0, np.abs(C).max()):
        raise ModelError(f"model {system.name!r} cannot be held still at this q with "
                         f"{active} active (residual {residual:.2e})")
    m, nt = system.n_contacts, system.n_tangent
    normal = {int(r): lam[i] for i, r in enumerate(rows) if r < m}
    for c in system.contacts:
        if c.index in normal and normal[c.index] < -1e-9:
            raise ModelError(f"holding q still needs contact {c.name!r} to pull "
                             f"(λ_N = {normal[c.index]:.3g})")
        tang = [lam[i] for i, r in enumerate(rows) if m <= r < m + nt
                and r - m in c.tangent_rows]
        if c.index in normal and tang and np.linalg.norm(tang) > c.mu * normal[c.index]:
            raise ModelError(f"holding q still needs contact {c.name!r} to slip "
                             f"(|λ_T| = {np.linalg.norm(tang):.3g} > μ λ_N)")
    return u, lam


def static_nominal(system: ContactSystem, q, active=(), *, duration: float = 2.0,
                   samples: int = 201) -> Nominal:
    """A nominal that holds q still for ``duration`` with ``active`` constraints."""
    u, lam = static_equilibrium(system, q, active)
    t = np.linspace(0.0, duration, samples)
    return Nominal.build(t, np.tile(q, (samples, 1)), np.zeros((samples, system.nv)),
                         np.tile(u, (samples, 1)), active, lam=np.tile(lam, (samples, 1)),
                         system=system.name)


def touch_down(system: ContactSystem, q, contacts, free, *, iterations: int = 30,
               tol: float = 1e-12) -> np.ndarray:
    """q with the gaps of ``contacts`` (names) closed by Newton steps on the coordinates
    ``free`` (names, as many as contacts): e.g. a biped's torso height and one hip to
    stand on both feet."""
    names = list(system.q_names)
    try:
        cols = [names.index(f) for f in free]
        index = {c.name: c.index for c in system.contacts}
        rows = [index[c] for c in contacts]
    except (ValueError, KeyError) as err:
        raise ModelError(f"touch_down: unknown coordinate or contact {err}") from None
    if len(cols) != len(rows):
        raise ModelError(f"touch_down needs as many free coordinates as contacts, got "
                         f"{len(cols)} and {len(rows)}")
    q = np.array(q, dtype=float)
    for _ in range(iterations):
        r = system.phi(q)[rows]
        if np.abs(r).max() < tol:
            return q
        q[cols] -= np.linalg.solve(system.J_n(q)[rows][:, cols], r)
    raise ModelError(f"touch_down did not close the gaps of {list(contacts)} "
                     f"(residual {np.abs(system.phi(q)[rows]).max():.2e})")
