"""contactopt.control: stabilizing nominal trajectories through contact (thesis 5.2, 5.3).

- :mod:`~contactopt.control.nominal` — :class:`Nominal`, the tracked trajectory and its
  mode schedule (active constraints per sample, impacts at duplicated knots).
- :mod:`~contactopt.control.linearize` — exact linearization of the constrained dynamics
  and the manifold constraint F of (5.18); full-rank row bases; the impact map (3.3).
- :mod:`~contactopt.control.riccati` — TVLQR (5.12), the null-space ODE (5.16) and the
  constrained Riccati sweep (5.17).
- :mod:`~contactopt.control.design` — :func:`design_lqr`: per-mode constrained LQR and the
  jump Riccati equation through impacts.
"""
from .design import TrackingLQR, design_lqr, state_weight, weight_matrix
from .linearize import ActiveSet, ConstrainedDynamics, Linearization, independent_rows
from .nominal import Nominal, Segment
from .riccati import (constrained_riccati, gains, manifold_residual, nullspace_basis,
                      nullspace_flow, riccati_sweep)

__all__ = ["ActiveSet", "ConstrainedDynamics", "Linearization", "Nominal", "Segment",
           "TrackingLQR", "constrained_riccati", "design_lqr", "gains", "independent_rows",
           "manifold_residual", "nullspace_basis", "nullspace_flow", "riccati_sweep",
           "state_weight", "weight_matrix"]
