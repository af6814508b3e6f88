"""Impact laws (3.2): instantaneous velocity jumps v₋ → v₊ at contacts that close.

- :func:`inelastic_impact` — one frictionless inelastic contact, in closed form:
  ``Λ_N = −(J_N H⁻¹ J_Nᵀ)⁻¹ J_N v₋`` (3.2) and ``v₊ = (I − H⁻¹J_Nᵀ(J_N H⁻¹ J_Nᵀ)⁻¹J_N) v₋``
  (3.3).
- :func:`routh_impact` — Routh's method for a planar frictional impact (3.2.1): stick,
  slip, slip reversal, Painlevé's termination rule (see :mod:`contactopt.sim.routh`).
- :func:`simultaneous_impact` — several contacts at once (3.2.2), resolved sequentially
  (every order) or simultaneously (convex weights of Λ'_N), returning the *set* of
  outcomes; it is not unique in general.
- :func:`lcp_impact` — the velocity-level LCP (the time-stepping step with h → 0): one
  outcome, planar exact or 3D polyhedral friction.

Loop closures are respected: every impulse acts through the constrained inverse
inertia ``P = H⁻¹ − H⁻¹J_eqᵀ(J_eq H⁻¹ J_eqᵀ)⁻¹J_eq H⁻¹``. For hybrid simulation,
:class:`InelasticLaw`, :class:`RouthLaw` and :class:`LCPLaw` wrap these as impact laws
``law(system, q, v₋, contacts) -> ImpactOutcome``.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model import ContactSystem
from .lcp import Lemke
from .routh import RouthPath, routh_path


@dataclass(frozen=True)
class ImpactOutcome:
    """v₊, the impulses on every unilateral constraint (m normal, n_tangent tangent),
    the contacts involved, and (Routh) the impulse path and how it was resolved."""

    v_plus: np.ndarray
    impulse_n: np.ndarray
    impulse_t: np.ndarray
    contacts: tuple[int, ...]
    path: RouthPath | None = None
    resolution: str = ""


@dataclass(frozen=True)
class ImpactSet:
    """The distinct outcomes of a simultaneous impact; ``unique`` when there is one."""

    outcomes: tuple[ImpactOutcome, ...]

    @property
    def unique(self) -> bool:
        """True when the impact has a single outcome."""
        return len(self.outcomes) == 1


def _indices(system: ContactSystem, contacts) -> list[int]:
    names = [c.name for c in system.contacts]
    out = []
    for c in ([contacts] if isinstance(contacts, (int, str, np.integer)) else contacts):
        if isinstance(c, str):
            if c not in names:
                raise ModelError(f"model {system.name!r} has no contact {c!r}; contacts are "
                                 f"{', '.join(names)}")
            out.append(names.index(c))
        elif 0 <= int(c) < len(names):
            out.append(int(c))
        else:
            raise ModelError(f"contact index {c} is out of range 0..{len(names) - 1}")
    return out


def _inverse_inertia(system: ContactSystem, q) -> np.ndarray:
    """H⁻¹, or the constrained inverse P when the system has loop closures."""
    Hi = np.linalg.inv(system.mass_matrix(q))
    if system.n_bilateral:
        Jb = system.bilateral_J(q)
        HJ = Hi @ Jb.T
        Hi = Hi - HJ @ np.linalg.pinv(Jb @ HJ) @ HJ.T
    return Hi


def _contact_space(system, q, idx):
    """J (2k × nv) = [J_N rows; J_T rows (zero for joint limits)] and μ (k)."""
    spatial = [system.contacts[i].name for i in idx
               if len(system.contacts[i].tangent_rows) > 1 and system.contacts[i].mu > 0]
    if spatial:
        raise ModelError(f"Routh's method is defined here for planar contacts; contacts "
                         f"{', '.join(spatial)} have 3D friction: use lcp_impact "
                         "(polyhedral friction)")
    Jn, Jt = system.J_n(q), system.J_t(q)
    T = np.zeros((len(idx), system.nv))
    for r, i in enumerate(idx):
        rows = system.contacts[i].tangent_rows
        if rows:
            T[r] = Jt[rows[0]]
    mu = np.array([system.contacts[i].mu for i in idx])
    return np.vstack([Jn[idx], T]), mu


def _outcome(system, v_minus, Pi, J, idx, P, path=None, resolution="") -> ImpactOutcome:
    k = len(idx)
    v_plus = v_minus + Pi @ J.T @ P
    lam_n, lam_t = np.zeros(system.n_contacts), np.zeros(system.n_tangent)
    for r, i in enumerate(idx):
        lam_n[i] += P[r]
        rows = system.contacts[i].tangent_rows
        if rows:
            lam_t[rows[0]] += P[k + r]
    return ImpactOutcome(v_plus, lam_n, lam_t, tuple(idx), path, resolution)


def inelastic_impact(system: ContactSystem, q, v_minus, contact) -> ImpactOutcome:
    """One frictionless inelastic impact, (3.2)–(3.3)."""
    (i,) = _indices(system, contact)
    v_minus = np.asarray(v_minus, float)
    Pi = _inverse_inertia(system, q)
    Jn = system.J_n(q)[i:i + 1]
    Lam = -np.linalg.solve(Jn @ Pi @ Jn.T, Jn @ v_minus)            # (3.2)
    v_plus = v_minus + Pi @ Jn.T @ Lam                                # (3.3)
    lam_n = np.zeros(system.n_contacts)
    lam_n[i] = Lam[0]
    return ImpactOutcome(v_plus, lam_n, np.zeros(system.n_tangent), (i,),
                         resolution="inelastic (3.2)-(3.3)")


def routh_impact(system: ContactSystem, q, v_minus, contact) -> ImpactOutcome:
    """Routh's method for one planar frictional impact; ``outcome.path`` is the path."""
    idx = _indices(system, contact)
    if len(idx) != 1:
        raise ModelError("routh_impact resolves one contact; use simultaneous_impact")
    return _routh(system, q, np.asarray(v_minus, float), idx, None, None, "routh")


def _routh(system, q, v_minus, idx, allowed, weights, label):
    Pi = _inverse_inertia(system, q)
    J, mu = _contact_space(system, q, idx)
    path = routh_path(J @ Pi @ J.T, J @ v_minus, mu, allowed=allowed, weights=weights)
    return _outcome(system, v_minus, Pi, J, idx, path.impulse, path, label)


def simultaneous_impact(system: ContactSystem, q, v_minus, contacts, *,
                        mode: str = "simultaneous", weights=None, samples: int = 5,
                        max_orders: int = 120, max_passes: int = 200) -> ImpactSet:
    """Resolve impacts at several planar contacts at once (3.2.2); the set of outcomes.

    ``mode="sequential"``: for each order of the contacts, apply Routh's method to one
    contact at a time, cycling through the order until no contact approaches.
    ``mode="simultaneous"``: Routh's method with Λ'_N a convex combination over the
    impacting contacts, for the given ``weights`` (k) or for a grid over the simplex with
    ``samples`` points per edge (constant weights: a sample of the thesis's set, where
    the weights may vary along the path).
    """
    idx = _indices(system, contacts)
    v_minus = np.asarray(v_minus, float)
    k = len(idx)
    found: list[ImpactOutcome] = []
    if mode == "sequential":
        for order in itertools.islice(itertools.permutations(range(k)), max_orders):
            found.append(_sequential(system, q, v_minus, idx, order, max_passes))
    elif mode == "simultaneous":
        grid = [np.asarray(weights, float)] if weights is not None else _simplex(k, samples)
        for w in grid:
            found.append(_routh(system, q, v_minus, idx, None, w,
                                f"simultaneous weights {np.round(w, 3).tolist()}"))
    else:
        raise ModelError(f"mode must be 'sequential' or 'simultaneous', got {mode!r}")
    return ImpactSet(tuple(_distinct(found)))


def _sequential(system, q, v, idx, order, max_passes) -> ImpactOutcome:
    Pi = _inverse_inertia(system, q)
    J, mu = _contact_space(system, q, idx)
    W, k = J @ Pi @ J.T, len(idx)
    P = np.zeros(2 * k)
    for _ in range(max_passes):
        moved = False
        for r in order:
            allowed = np.zeros(k, bool)
            allowed[r] = True
            path = routh_path(W, J @ v + W @ P, mu, allowed=allowed)
            if np.abs(path.impulse).max() > 0:
                P, moved = P + path.impulse, True
        if not moved:
            break
    return _outcome(system, v, Pi, J, idx, P, None,
                    f"sequential order {[idx[r] for r in order]}")


def _simplex(k: int, samples: int) -> list[np.ndarray]:
    if k == 1:
        return [np.ones(1)]
    pts = []
    for combo in itertools.product(range(samples + 1), repeat=k):
        if sum(combo) == samples:
            pts.append(np.array(combo, float) / samples)
    return pts


def _distinct(outcomes, tol=1e-8):
    out = []
    for o in outcomes:
        scale = 1 + np.abs(o.v_plus).max()
        if not any(np.abs(o.v_plus - p.v_plus).max() <= tol * scale for p in out):
            out.append(o)
    return out


def lcp_impact(system: ContactSystem, q, v_minus, contacts, *, d: int = 4,
               friction: bool = True, solver: Lemke | None = None) -> ImpactOutcome:
    """Velocity-level inelastic impact with friction as one LCP (Stewart–Trinkle, h → 0):
    0 ≤ J_N v₊ ⊥ Λ_N ≥ 0 with the friction complementarity of (3.11)–(3.13)
    (``friction=False``: frictionless, the projection of v₋ onto J_N v ≥ 0 in the
    kinetic-energy metric)."""
    idx = _indices(system, contacts)
    v_minus = np.asarray(v_minus, float)
    Pi = _inverse_inertia(system, q)
    Jn, Jt = system.J_n(q)[idx], system.J_t(q)
    D = np.array([[1.0, -1.0]]) if system.planar else _basis(d)
    fr = [i for i in idx if friction and system.contacts[i].tangent_rows
          and system.contacts[i].mu > 0]
    Jd = [D.T @ Jt[list(system.contacts[i].tangent_rows)] for i in fr]
    J = np.vstack([Jn] + Jd) if Jd else Jn
    k, nd, nf, dd = len(idx), sum(len(x) for x in Jd), len(fr), D.shape[1]
    n = k + nd + nf
    M = np.zeros((n, n))
    M[:k + nd, :k + nd] = J @ Pi @ J.T
    for f, i in enumerate(fr):
        r = k + f * dd
        M[r:r + dd, k + nd + f] = 1.0
        M[k + nd + f, r:r + dd] = -1.0
        M[k + nd + f, idx.index(i)] = system.contacts[i].mu
    b = np.concatenate([J @ v_minus, np.zeros(nf)])
    z = (solver or Lemke()).solve(M, b).z
    v_plus = v_minus + Pi @ J.T @ z[:k + nd]
    lam_n, lam_t = np.zeros(system.n_contacts), np.zeros(system.n_tangent)
    lam_n[idx] = z[:k]
    for f, i in enumerate(fr):
        lam_t[list(system.contacts[i].tangent_rows)] = D @ z[k + f * dd:k + (f + 1) * dd]
    return ImpactOutcome(v_plus, lam_n, lam_t, tuple(idx), resolution="velocity LCP")


def _basis(d):
    from ..model import friction_basis_2d
    return friction_basis_2d(d)


@dataclass(frozen=True)
class InelasticLaw:
    """Frictionless inelastic impact: (3.2)–(3.3) for one contact, the frictionless
    velocity LCP (a projection, so unique) for several."""

    def __call__(self, system, q, v_minus, contacts) -> ImpactOutcome:
        if len(contacts) == 1:
            return inelastic_impact(system, q, v_minus, contacts[0])
        return lcp_impact(system, q, v_minus, contacts, friction=False)


@dataclass(frozen=True)
class RouthLaw:
    """Routh's method; several contacts resolved ``mode``-wise, taking one outcome
    (uniform weights, or the contacts' own order); the whole set is available from
    :func:`simultaneous_impact`."""

    mode: str = "simultaneous"

    def __call__(self, system, q, v_minus, contacts) -> ImpactOutcome:
        if len(contacts) == 1:
            return routh_impact(system, q, v_minus, contacts[0])
        k = len(contacts)
        w = np.ones(k) / k if self.mode == "simultaneous" else None
        return simultaneous_impact(system, q, v_minus, contacts, mode=self.mode,
                                   weights=w, max_orders=1).outcomes[0]


@dataclass(frozen=True)
class LCPLaw:
    """The velocity-level LCP impact (frictional; polyhedral with ``d`` sides in 3D)."""

    d: int = 4

    def __call__(self, system, q, v_minus, contacts) -> ImpactOutcome:
        return lcp_impact(system, q, v_minus, contacts, d=self.d)
