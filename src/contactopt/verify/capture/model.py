"""The model class of chapter 7 (7.1.1): control-affine polynomial dynamics with box inputs,
a fixed step period, reset maps affine in the step location, implicit impulses, unsafe sets.

A :class:`CaptureModel` is an immutable description:

- continuous dynamics ẋ = f(x) + g(x) u, u ∈ [−1, 1]^m (7.1.1), each f_i and g_ij a
  :class:`~contactopt.sos.Poly` over the state names;
- a step taken every ``period`` T seconds: x⁺ = r(x⁻, s, Λ), affine in the step location
  s ∈ [−1, 1], with the impulse Λ defined implicitly by h(x⁻, s, Λ) = 0 (7.1) (no impulse
  for zero-impact models);
- unsafe sets {ζ_i(x) ≥ 0} (7.3.1), e.g. |z − z̄| ≥ z_max as ζ = (z − z̄)² − z_max²;
- ``scale``: the typical magnitude of each state. Every SOS program of this package works
  in the normalized state x / scale (so that monomials are of comparable size); results
  record the scale and evaluate on physical states.

Numeric evaluation (``dynamics``, ``step``) is vectorized over rows of states.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ...errors import DimensionError, ModelError
from ...sos import Poly, as_poly, variable
from ...sos.monomials import unique_rows
from ...sos.polynomial import monomial_values

STEP_VAR = "s"
IMPULSE_VAR = "lam"
TIME_VAR = "t"


@dataclass(frozen=True)
class CaptureModel:
    """A planar walking model of the class 7.1.1 (see module docstring)."""

    name: str
    states: tuple
    f: tuple
    g: tuple                     # g[j] is the column of input j: a tuple of n polynomials
    period: float
    reset: tuple                 # r(x, s, lam): n polynomials over states + (s, lam)
    impulse: Poly | None = None  # h(x, s, lam) = 0 (7.1); None for zero-impact models
    unsafe: tuple = ()           # ζ_i(x) ≥ 0 is unsafe
    scale: tuple = ()
    description: str = ""
    parameters: dict = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.states)
        if n == 0 or len(set(self.states)) != n:
            raise ModelError(f"{self.name}: states must be distinct names, got {self.states}")
        if STEP_VAR in self.states or IMPULSE_VAR in self.states or TIME_VAR in self.states:
            raise ModelError(f"{self.name}: the names {STEP_VAR!r}, {IMPULSE_VAR!r}, "
                             f"{TIME_VAR!r} are reserved for the step, impulse and time")
        for what, polys in (("f", self.f), ("reset", self.reset)):
            if len(polys) != n:
                raise DimensionError(f"{self.name}: {what} has {len(polys)} entries for {n} states")
        for j, col in enumerate(self.g):
            if len(col) != n:
                raise DimensionError(f"{self.name}: input column {j} of g has {len(col)} "
                                     f"entries for {n} states")
        if not self.period > 0:
            raise ModelError(f"{self.name}: the step period T must be positive, got {self.period}")
        scale = self.scale or (1.0,) * n
        if len(scale) != n or min(scale) <= 0:
            raise DimensionError(f"{self.name}: scale needs {n} positive entries, got {scale}")
        object.__setattr__(self, "scale", tuple(float(s) for s in scale))
        xs = self.states
        full = xs + (STEP_VAR, IMPULSE_VAR)
        object.__setattr__(self, "f", tuple(as_poly(p, xs).with_vars(xs) for p in self.f))
        object.__setattr__(self, "g", tuple(tuple(as_poly(p, xs).with_vars(xs) for p in col)
                                            for col in self.g))
        object.__setattr__(self, "reset", tuple(as_poly(p, full).with_vars(full)
                                                for p in self.reset))
        object.__setattr__(self, "unsafe", tuple(as_poly(p, xs).with_vars(xs)
                                                 for p in self.unsafe))
        if self.impulse is not None:
            object.__setattr__(self, "impulse", as_poly(self.impulse, full).with_vars(full))
        for k, r in enumerate(self.reset):
            if r.degree_in(STEP_VAR) > 1:
                raise ModelError(f"{self.name}: reset entry {k} is not affine in the step "
                                 f"location s (degree {r.degree_in(STEP_VAR)}); 7.1.1 needs it "
                                 "affine")
            if self.impulse is None and r.degree_in(IMPULSE_VAR) > 0:
                raise ModelError(f"{self.name}: reset entry {k} uses the impulse {IMPULSE_VAR!r} "
                                 "but no implicit impulse constraint h was given")

    # ---- sizes --------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.g)

    @property
    def has_impacts(self) -> bool:
        """True when the reset map involves an implicit impulse h(x⁻, s, Λ) = 0 (7.1)."""
        return self.impulse is not None

    # ---- normalized coordinates -------------------------------------------------------
    def normalized(self) -> "CaptureModel":
        """The same model in the normalized state x / scale (names unchanged)."""
        d = np.asarray(self.scale)
        if np.all(d == 1.0):
            return self
        xs = self.states
        full = xs + (STEP_VAR, IMPULSE_VAR)
        sub = {v: variable(v, xs) * float(di) for v, di in zip(xs, d)}
        f = tuple(p.subs(sub) / float(di) for p, di in zip(self.f, d))
        g = tuple(tuple(p.subs(sub) / float(di) for p, di in zip(col, d)) for col in self.g)
        subf = {v: variable(v, full) * float(di) for v, di in zip(xs, d)}
        reset = tuple(p.subs(subf) / float(di) for p, di in zip(self.reset, d))
        h = None if self.impulse is None else self.impulse.subs(subf)
        unsafe = tuple(p.subs(sub) for p in self.unsafe)
        return CaptureModel(self.name, xs, f, g, self.period, reset, h, unsafe,
                            (1.0,) * self.n, self.description, dict(self.parameters))

    # ---- numerics ------------------------------------------------------------------------
    def _rows(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        x = x.reshape(1, -1) if x.ndim == 1 else x
        if x.shape[1] != self.n:
            raise DimensionError(f"{self.name}: states need {self.n} columns {self.states}, "
                                 f"got {x.shape[1]}")
        return x

    @cached_property
    def _fg_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(exponents, coefficients) of f and every g_ij at once: one monomial evaluation
        serves all of them (simulation calls this thousands of times)."""
        polys = list(self.f) + [p for col in self.g for p in col]
        exps, inverse = unique_rows(np.vstack([p.exps for p in polys]))
        C = np.zeros((exps.shape[0], len(polys)))
        start = 0
        for k, p in enumerate(polys):
            C[inverse[start:start + p.nterms], k] += p.const
            start += p.nterms
        return exps, C

    def _fg(self, x) -> tuple[np.ndarray, np.ndarray]:
        exps, C = self._fg_table
        vals = monomial_values(x, exps) @ C
        n = self.n
        return vals[:, :n], vals[:, n:].reshape(x.shape[0], self.m, n).transpose(0, 2, 1)

    def drift(self, x) -> np.ndarray:
        """The drift f(x) of ẋ = f(x) + g(x)u at each row of x."""
        return self._fg(self._rows(x))[0]

    def input_matrix(self, x) -> np.ndarray:
        """g(x) for every row: an N × n × m array."""
        return self._fg(self._rows(x))[1]

    def dynamics(self, x, u) -> np.ndarray:
        """ẋ = f(x) + g(x) u for rows of states and inputs (inputs clipped to [−1, 1])."""
        x = self._rows(x)
        u = np.clip(np.asarray(u, dtype=float).reshape(x.shape[0], self.m), -1.0, 1.0)
        f, g = self._fg(x)
        return f + np.einsum("kij,kj->ki", g, u)

    def impulse_value(self, x, s) -> np.ndarray:
        """Λ solving h(x⁻, s, Λ) = 0 (7.1): the real root of smallest magnitude per row."""
        x = self._rows(x)
        s = np.broadcast_to(np.asarray(s, dtype=float).reshape(-1), (x.shape[0],))
        if self.impulse is None:
            return np.zeros(x.shape[0])
        h = self.impulse
        k_lam = h.vars.index(IMPULSE_VAR)
        deg = h.degree_in(IMPULSE_VAR)
        pts = np.column_stack([x, s, np.zeros(x.shape[0])])
        out = np.zeros(x.shape[0])
        coeffs = np.zeros((x.shape[0], deg + 1))
        for k in range(deg + 1):
            rows = h.exps[:, k_lam] == k
            part = Poly(h.vars, h.exps[rows] - np.eye(len(h.vars), dtype=np.int64)[k_lam] * k,
                        h.const[rows])
            coeffs[:, deg - k] = part.evaluate(pts)
        if deg == 1:                      # affine in Λ (massless-leg impacts): one root
            if np.any(np.abs(coeffs[:, 0]) < 1e-12):
                i = int(np.argmin(np.abs(coeffs[:, 0])))
                raise ModelError(f"{self.name}: h = 0 does not determine the impulse at "
                                 f"state {x[i]}")
            return -coeffs[:, 1] / coeffs[:, 0]
        for i in range(x.shape[0]):
            roots = np.roots(np.trim_zeros(coeffs[i], "f")) if np.any(coeffs[i, :-1]) else []
            real = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-9]
            if not real:
                raise ModelError(f"{self.name}: no real impulse solves h = 0 at state {x[i]}")
            out[i] = min(real, key=abs)
        return out

    def step(self, x, s) -> np.ndarray:
        """The reset x⁺ = r(x⁻, s, Λ) with Λ from h = 0; s is clipped to [−1, 1]."""
        x = self._rows(x)
        s = np.clip(np.broadcast_to(np.asarray(s, dtype=float).reshape(-1), (x.shape[0],)),
                    -1.0, 1.0)
        lam = self.impulse_value(x, s)
        pts = np.column_stack([x, s, lam])
        return np.stack([p.evaluate(pts) for p in self.reset], axis=1)

    def linearization(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) = (∂f/∂x, g) at the origin (the LQR initialization of Algorithm 7.1)."""
        zero = np.zeros((1, self.n))
        f0 = self.drift(zero)[0]
        if np.any(np.abs(f0) > 1e-9):
            raise ModelError(f"{self.name}: the origin is not an equilibrium (f(0) = {f0}); "
                             "shift the state so that the balancing equilibrium is at 0")
        A = np.array([[p.diff(v).evaluate(zero)[0] for v in self.states] for p in self.f])
        B = self.input_matrix(zero)[0]
        return A, B

