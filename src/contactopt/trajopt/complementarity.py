"""Complementarity strategies: explicit reformulation passes for ``0 ≤ G ⊥ H ≥ 0``.

Each strategy turns every complementarity group of a program into ordinary NLP rows with
the slack variables of Fletcher et al. (4.14)–(4.16), ``α = G``, ``β = H``, and one scalar
NLP parameter ``p`` that a schedule moves between warm-started solves:

- :class:`Relaxation` — ``α, β ≥ 0``, ``α_i β_i ≤ ε`` (4.17 relaxed), ε from a schedule
  ending at 0 for strict feasibility (4.1.2).
- :class:`ExactPenalty` — ``α, β ≥ 0`` and the cost ``ρ Σ α_i β_i`` (one solve).
- :class:`FischerBurmeister` — ``α + β − sqrt(α² + β² + 2ε) = 0``, i.e. α, β > 0 with
  ``α_i β_i = ε`` (the smoothing of 4.3 [34]), ε driven to a tiny final value.

The pass remembers nothing the result needs: the slacks equal G and H at a solution, so
the answer maps back to the original variables unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError


@dataclass(frozen=True)
class Reformulated:
    """The NLP rows one complementarity group became."""

    slacks: ca.SX             # new decision variables (2n)
    lower: np.ndarray
    upper: np.ndarray
    guess: np.ndarray
    g: ca.SX                  # new constraint rows
    g_lower: np.ndarray
    g_upper: np.ndarray
    cost: ca.SX               # added to the objective


class _Strategy:
    name = ""
    schedule: tuple = ()

    def __post_init__(self):
        s = tuple(float(e) for e in self.schedule)
        if not s or any(e < 0 for e in s):
            raise ModelError(f"{self.name}: the schedule must be nonempty and nonnegative, "
                             f"got {self.schedule}")
        object.__setattr__(self, "schedule", s)

    def _slacks(self, name, G, H, G0, H0, lower):
        n = G.numel()
        a, b = ca.SX.sym(f"alpha_{name}", n), ca.SX.sym(f"beta_{name}", n)
        guess = np.concatenate([np.maximum(G0, 0.0), np.maximum(H0, 0.0)])
        return a, b, ca.vertcat(a, b), np.full(2 * n, lower), np.full(2 * n, np.inf), guess

    def reformulate(self, name: str, G: ca.SX, H: ca.SX, G0, H0, p: ca.SX) -> Reformulated:
        raise NotImplementedError


@dataclass(frozen=True)
class Relaxation(_Strategy):
    """α_i β_i ≤ ε with ε from ``schedule`` (4.14)–(4.17); the last entry should be 0.

    ``tighten_first``: the ε = 0 stage first solves the tightened NLP (of each pair the
    smaller of α_i, β_i at the last relaxed stage fixed at 0) and falls back to the plain
    α_i β_i ≤ 0 solve only when that is not certified; ``False`` tries the plain solve
    first. The plain one lacks constraint qualifications and often wanders hundreds of
    iterations before failing (measured on the finger and the flamingo).

    ``accept_acceptable``: also keep a tightened solve that IPOPT ended at its acceptable
    level (``Solved_To_Acceptable_Level``) when every constraint group's residual is within
    the feasibility tolerance (the test the final result passes anyway). Off by default;
    on the flamingo's nominal gait the tightened NLP is degenerate (redundant flat-foot
    rows), stops acceptable after 20 iterations, and the plain fallback took 412 more to
    reach the same point.

    ``tighten_guess``: a schedule that starts at ε = 0 solves, as its first stage, the
    tightened NLP on the initial guess's branch (of each pair the smaller of α_i, β_i at
    the guess fixed at 0), with no plain fallback: the mode sequence of a warm start
    kept while a continuation moves the task (the runner's terrain variants)."""

    schedule: tuple = (1e-2, 1e-4, 1e-6, 0.0)
    tighten_first: bool = True
    accept_acceptable: bool = False
    tighten_guess: bool = False
    name = "relaxation"

    def reformulate(self, name, G, H, G0, H0, p):
        """Slack reformulation (4.14)–(4.17): α = G, β = H, α, β ≥ 0, αβ ≤ ε."""
        a, b, s, lo, up, x0 = self._slacks(name, G, H, G0, H0, 0.0)
        n = G.numel()
        g = ca.vertcat(a - G, b - H, a * b - p)
        return Reformulated(s, lo, up, x0, g, np.r_[np.zeros(2 * n), np.full(n, -np.inf)],
                            np.zeros(3 * n), ca.SX(0))


@dataclass(frozen=True)
class ExactPenalty(_Strategy):
    """min J + ρ Σ α_i β_i with α, β ≥ 0; ``schedule`` lists ρ (one entry: one solve)."""

    schedule: tuple = (1000.0,)
    name = "exact-penalty"

    def reformulate(self, name, G, H, G0, H0, p):
        """Elastic mode: α = G, β = H, α, β ≥ 0, with ρ αᵀβ added to the cost."""
        a, b, s, lo, up, x0 = self._slacks(name, G, H, G0, H0, 0.0)
        n = G.numel()
        return Reformulated(s, lo, up, x0, ca.vertcat(a - G, b - H), np.zeros(2 * n),
                            np.zeros(2 * n), p * ca.dot(a, b))


@dataclass(frozen=True)
class FischerBurmeister(_Strategy):
    """α + β − sqrt(α² + β² + 2ε) = 0, so α, β > 0 and α_i β_i = ε; ε from ``schedule``."""

    schedule: tuple = (1e-1, 1e-2, 1e-4, 1e-6, 1e-8, 1e-14)
    name = "fischer-burmeister"

    def __post_init__(self):
        super().__post_init__()
        if self.schedule[-1] <= 0:
            raise ModelError("fischer-burmeister: ε must stay positive (the function is "
                             "not differentiable at ε = 0); end the schedule at e.g. 1e-14")

    def reformulate(self, name, G, H, G0, H0, p):
        """Smoothed Fischer–Burmeister: α + β − √(α² + β² + 2μ) = 0."""
        a, b, s, lo, up, x0 = self._slacks(name, G, H, G0, H0, -np.inf)
        n = G.numel()
        x0 = np.maximum(x0, 1e-3)
        fb = a + b - ca.sqrt(a * a + b * b + 2 * p)
        return Reformulated(s, lo, up, x0, ca.vertcat(a - G, b - H, fb), np.zeros(3 * n),
                            np.zeros(3 * n), ca.SX(0))


def natural_residual(G: np.ndarray, H: np.ndarray) -> float:
    """max_i |min(G_i, H_i)|: zero exactly when 0 ≤ G ⊥ H ≥ 0 holds."""
    if np.size(G) == 0:
        return 0.0
    return float(np.max(np.abs(np.minimum(G, H))))


STRATEGIES = {"relaxation": Relaxation, "exact-penalty": ExactPenalty,
              "fischer-burmeister": FischerBurmeister}


def strategy_named(name) -> _Strategy:
    """A strategy object from its name (or pass one through)."""
    if isinstance(name, _Strategy):
        return name
    if name not in STRATEGIES:
        raise ModelError(f"unknown complementarity strategy {name!r}; choose one of "
                         f"{', '.join(STRATEGIES)}")
    return STRATEGIES[name]()
