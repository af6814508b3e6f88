"""Validation of a certificate by simulation (the experiments of 6.4.2 and 6.4.4).

Initial states are sampled in a slice of state space; each is simulated with the
time-stepping scheme of :mod:`contactopt.sim` (closed loop with a feedback law when
given). A sample is *inside* the verified region when V < level and g_O < 1 on A (every
connected component of Ω_level ∩ A inside G_O satisfies the certified conditions, so it
is positively invariant). For an inside sample the simulation must never contradict the
certificate: V stays below the level (up to the time-stepping error ``tol``), it does not
increase by more than ``tol``, the unsafe predicate never holds, and, when convergence
is asked, the state ends near the equilibrium. The fraction of the converging (the true,
sampled) region that is verified is reported.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ...bundle import read_bundle, write_bundle
from ...errors import SolveError
from ...sim import TimeStepper, TimeSteppingOptions
from ...sos import Poly
from .polyform import PolynomialForm


@dataclass(frozen=True)
class SampleValidation:
    """Per-sample outcomes (arrays of length N) and the counts the studies report."""

    q0: np.ndarray
    v0: np.ndarray
    inside: np.ndarray
    converged: np.ndarray
    stayed: np.ndarray
    max_increase: np.ndarray
    final_distance: np.ndarray
    sim_failed: np.ndarray

    @property
    def n_samples(self) -> int:
        """Number of sampled initial states."""
        return int(self.inside.size)

    @property
    def n_inside(self) -> int:
        """Samples inside the verified region."""
        return int(self.inside.sum())

    @property
    def inside_that_failed(self) -> int:
        """Inside samples whose simulation contradicts the certificate (must be 0)."""
        return int(np.sum(self.inside & ~self.stayed))

    @property
    def inside_not_converged(self) -> int:
        """Inside samples whose simulation did not converge to the equilibrium."""
        return int(np.sum(self.inside & ~self.converged))

    @property
    def verified_fraction(self) -> float:
        """|inside ∩ converged| / |converged|: the share of the sampled region of
        attraction that the certificate verifies."""
        n = int(self.converged.sum())
        return float(np.sum(self.inside & self.converged) / n) if n else float("nan")

    def save(self, path) -> Path:
        """Write ``path.json`` (the counts) + ``path.npz`` (every sample); returns the JSON."""
        meta = {"kind": "SampleValidation", "n_samples": self.n_samples,
                "n_inside": self.n_inside, "inside_that_failed": self.inside_that_failed,
                "verified_fraction": self.verified_fraction}
        return write_bundle(path, meta, {k: getattr(self, k) for k in
                                         self.__dataclass_fields__})

    @staticmethod
    def load(path) -> "SampleValidation":
        """Read samples written by :meth:`save` (validated; never runs code)."""
        fields = tuple(SampleValidation.__dataclass_fields__)
        _, arrays = read_bundle(path, what="saved sample validation", key="kind",
                                expected="SampleValidation", required=fields)
        return SampleValidation(**{k: arrays[k] for k in fields})


def in_region(form: PolynomialForm, V: Poly, q, v, *, level: float = 1.0,
              g_O: Poly | None = None) -> np.ndarray:
    """V < level and g_O < 1 on A (see the module docstring)."""
    x = form.values(q, v)
    ok = V.with_vars(form.vars).evaluate(x) < level
    if g_O is not None:
        ok &= g_O.with_vars(form.vars).evaluate(x) < 1.0
    for phi in form.phi:
        ok &= phi.with_vars(form.vars).evaluate(x) >= -1e-12
    return ok


def validate_by_simulation(system, form: PolynomialForm, V: Poly, q0, v0, *,
                           duration: float, h: float = 1e-3, level: float = 1.0,
                           g_O: Poly | None = None, tol: float = 2e-2,
                           converge_tol: float | None = 5e-2,
                           controller: Callable | None = None,
                           unsafe: Callable | None = None) -> SampleValidation:
    """Simulate every sample (rows of ``q0``, ``v0``) and compare with the certificate."""
    q0, v0 = np.atleast_2d(q0), np.atleast_2d(v0)
    stepper = TimeStepper(system, TimeSteppingOptions(h=h))
    Vf = V.with_vars(form.vars)
    inside = in_region(form, V, q0, v0, level=level, g_O=g_O)
    n = q0.shape[0]
    converged = np.zeros(n, bool)
    stayed = np.ones(n, bool)
    increase = np.zeros(n)
    distance = np.zeros(n)
    failed = np.zeros(n, bool)
    origin = form.origin()
    for k in range(n):
        try:
            res = stepper.simulate(q0[k], v0[k], duration, controller=controller)
        except SolveError as err:
            failed[k] = True
            res = err.last_iterate
            if res is None:
                stayed[k] = False
                continue
        x = form.values(res.q, res.v)
        values = Vf.evaluate(x)
        rising = float(np.max(values - np.minimum.accumulate(values)))
        increase[k] = rising
        distance[k] = float(np.linalg.norm(x[-1] - origin))
        converged[k] = converge_tol is None or distance[k] < converge_tol
        ok = not failed[k]
        if inside[k]:
            ok &= bool(np.all(values < level + tol)) and rising <= tol
            if g_O is not None:
                ok &= bool(np.all(g_O.with_vars(form.vars).evaluate(x) < 1.0 + tol))
            if unsafe is not None:
                ok &= not bool(np.any(unsafe(res.q, res.v)))
            if converge_tol is not None:
                ok &= bool(converged[k])
        stayed[k] = ok
    return SampleValidation(q0, v0, inside, converged, stayed, increase, distance, failed)


__all__ = ["SampleValidation", "in_region", "validate_by_simulation"]
