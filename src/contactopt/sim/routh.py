"""Routh's method in contact-velocity space: the piecewise-linear impulse path (3.2.1).

Work in the coordinates of k planar contacts: impulses ``P = [Λ_N (k), Λ_T (k)]`` and
contact velocities ``c = [J_N v̄, J_T v̄] = c₋ + W P`` with the Delassus matrix
``W = J H⁻¹ Jᵀ``. The normal impulse plays the role of time: along each phase the
slopes ``Λ'_N = w`` (convex weights over the active impacts 𝒥, 3.2.2) and ``Λ'_T`` are
constant and obey Coulomb's law (step 2 of Routh's method):

- a slipping contact (c_T,i ≠ 0) takes ``Λ'_T,i = −μ_i sgn(c_T,i) Λ'_N,i``;
- sticking contacts (c_T,i = 0) take the ``Λ'_T`` that keeps their c_T at zero, if it
  lies in the cone ``|Λ'_T,i| ≤ μ_i Λ'_N,i``; otherwise the contact slips along the
  cone's edge opposite to the impulse it would need (slip onset, or slip reversal when
  it was slipping the other way: Figure 3-1b).

A phase ends at the first event: a slipping contact's c_T reaches 0, an impacting
contact's c_N reaches 0 (it leaves 𝒥), or a separated contact's c_N reaches 0 from
above (it joins 𝒥). The impact terminates when 𝒥 is empty (step 3). Following the
footnote, a contact with c_N = 0 stays in (or enters) 𝒥 while the impulse of the current
phase would drive its c_N negative (Painlevé's paradox: impact without collision), so
termination requires that consistency no longer asks for an impulse. If a phase never
ends — the normal velocity can never be brought to zero — a SolveError is raised.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolveError

_TOL = 1e-12


@dataclass(frozen=True)
class RouthPath:
    """The impulse path: knots of P and c (K × 2k each), the phase labels, the end point."""

    P: np.ndarray
    c: np.ndarray
    phases: tuple[str, ...]

    @property
    def impulse(self) -> np.ndarray:
        """Impulse at the end of the compression/restitution path."""
        return self.P[-1]

    @property
    def velocity(self) -> np.ndarray:
        """Contact velocity at the end of the path."""
        return self.c[-1]


def routh_path(W: np.ndarray, c0: np.ndarray, mu: np.ndarray, *, allowed=None,
               weights=None, max_phases: int = 200) -> RouthPath:
    """Follow Routh's impulse path from contact velocity ``c0`` (see module docstring).

    ``allowed`` (bool, k) restricts which contacts may receive impulse (sequential
    resolution allows one); ``weights`` (k, ≥ 0) are the constant convex weights of
    Λ'_N over the impacting set 𝒥, renormalized as contacts enter and leave it (uniform
    when the impacting contacts all have weight 0). A contact at c_N = 0 that the others'
    impulse would push into penetration is held at c_N = 0 by its own impulse.
    """
    k = len(mu)
    W, c0, mu = np.asarray(W, float), np.asarray(c0, float), np.asarray(mu, float)
    allowed = np.ones(k, bool) if allowed is None else np.asarray(allowed, bool)
    weights = np.ones(k) if weights is None else np.asarray(weights, float)
    scale = 1.0 + np.abs(c0).max(initial=0.0)
    tol = 1e-10 * scale
    P, c = np.zeros(2 * k), c0.copy()
    knots_P, knots_c, phases = [P.copy()], [c.copy()], []
    for _ in range(max_phases):
        zero = allowed & (np.abs(c[:k]) <= tol)
        slipping = np.abs(c[k:]) > tol
        sigma = np.sign(c[k:])
        self_slope = np.diag(W)[:k] - mu * sigma * W[np.arange(k), k + np.arange(k)]
        painleve = zero & slipping & (mu > 0) & (self_slope < 0)
        impacting = allowed & (c[:k] < -tol) | painleve
        if not impacting.any():
            return RouthPath(np.array(knots_P), np.array(knots_c), tuple(phases))
        held = np.zeros(k, bool)
        for _ in range(2 * k + 2):
            dP, label = _phase(W, c, mu, impacting, held, weights, tol)
            pulling = held & (dP[:k] < -1e-12)
            if pulling.any():
                # holding it would need a pulling impulse: it impacts with the others
                held &= ~pulling
                impacting |= pulling
                continue
            dc = W @ dP
            # an impacting contact at c_N = 0 that this phase would lift needs no impulse
            lifting = impacting & zero & (dc[:k] > 1e-12 * scale)
            if lifting.any() and (impacting & ~lifting).any():
                impacting &= ~lifting
                continue
            push = zero & ~impacting & ~held & (dc[:k] < -1e-12 * scale)
            if not push.any():
                break
            held |= push
        dP, label = _phase(W, c, mu, impacting, held, weights, tol)   # the final sets
        dc = W @ dP
        lifted = (impacting | held) & (c[:k] >= -tol) & (dc[:k] > 1e-9 * scale)
        lifted |= held & (dP[:k] < -1e-12)
        if lifted.any():
            raise SolveError("Routh's method: no consistent impulse direction — contacts "
                             f"{np.flatnonzero(lifted).tolist()} would take impulse while "
                             "separating (a simultaneous Painlevé configuration); try other "
                             "weights or sequential resolution", status="inconsistent",
                             last_iterate=P.copy(), problem=(W, c0, mu))
        s, i = _next_event(c, dc, impacting, held, allowed, mu, tol)
        if not np.isfinite(s):
            raise SolveError("Routh's method cannot terminate: the impulse grows without "
                             "bound while a normal contact velocity stays negative "
                             "(Painlevé's paradox without a consistent impulse)",
                             status="unbounded_impulse", last_iterate=P.copy(),
                             problem=(W, c0, mu))
        P, c = P + s * dP, c + s * dc
        c[np.abs(c) <= tol] = 0.0
        knots_P.append(P.copy())
        knots_c.append(c.copy())
        phases.append(label)
    raise SolveError(f"Routh's method did not terminate in {max_phases} phases",
                     status="phase_limit", last_iterate=P, problem=(W, c0, mu))


def _phase(W, c, mu, impacting, held, weights, tol):
    """Slopes dP = (Λ'_N, Λ'_T) of one phase and its label (step 2 of Routh's method).

    Impacting contacts take Λ'_N from the weights; held contacts take the Λ'_N that keeps
    their c_N at 0; sticking contacts the Λ'_T that keeps c_T at 0, while it lies in the
    cone; slipping contacts Λ'_T = −μ σ Λ'_N.
    """
    k = len(mu)
    dP0 = np.zeros(2 * k)
    imp = np.flatnonzero(impacting)
    w = weights[imp]
    dP0[imp] = w / w.sum() if w.sum() > 0 else np.full(imp.size, 1.0 / imp.size)
    involved = [i for i in range(k) if impacting[i] or held[i]]
    slip = {i: np.sign(c[k + i]) for i in involved if abs(c[k + i]) > tol and mu[i] > 0}
    stick = [i for i in involved if i not in slip and mu[i] > 0]
    hold = [i for i in involved if held[i]]
    for _ in range(k + 2):
        base = dP0.copy()
        for i, sg in slip.items():
            if not held[i]:
                base[k + i] = -mu[i] * sg * base[i]
        cols = []
        for i in hold:
            g = np.zeros(2 * k)
            g[i] = 1.0
            if i in slip:
                g[k + i] = -mu[i] * slip[i]
            cols.append(g)
        for i in stick:
            g = np.zeros(2 * k)
            g[k + i] = 1.0
            cols.append(g)
        dP = base
        if cols:
            G = np.column_stack(cols)
            rows = hold + [k + i for i in stick]
            y = np.linalg.lstsq((W @ G)[rows], -(W @ base)[rows], rcond=None)[0]
            dP = base + G @ y
        t = np.array([dP[k + i] for i in stick])
        excess = np.abs(t) - mu[stick] * dP[stick] if stick else np.zeros(0)
        if not stick or excess.max() <= 1e-12 * (1 + np.abs(t).max()):
            break
        worst = int(np.argmax(excess))
        i = stick.pop(worst)
        slip[i] = -np.sign(t[worst])     # friction saturates against the impulse it needs
    return dP, ",".join(_label(i, stick, slip, held) for i in involved)


def _label(i, stick, slip, held) -> str:
    mode = ("stick" if i in stick else f"slip{'+' if slip[i] > 0 else '-'}" if i in slip
            else "frictionless")
    return f"{i}:{mode}{' (held)' if held[i] else ''}"


def _next_event(c, dc, impacting, held, allowed, mu, tol):
    """Length of the phase and the contact whose event ends it."""
    k = len(mu)
    best, which = np.inf, -1
    for i in range(k):
        cn, dn, ct, dt = c[i], dc[i], c[k + i], dc[k + i]
        candidates = []
        if impacting[i] and cn < 0 and dn > 0:
            candidates.append(-cn / dn)              # normal velocity reaches zero
        if allowed[i] and not (impacting[i] or held[i]) and cn > 0 and dn < 0:
            candidates.append(cn / -dn)              # a separated contact closes
        if (impacting[i] or held[i]) and mu[i] > 0 and abs(ct) > tol and ct * dt < 0:
            candidates.append(-ct / dt)              # slip stops (stick or reversal)
        for s in candidates:
            if s < best:
                best, which = s, i
    return best, which
