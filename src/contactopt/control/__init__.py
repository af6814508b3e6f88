"""contactopt.control: stabilizing nominal trajectories through contact (thesis 5.2, 5.3).

- :mod:`~contactopt.control.nominal` — :class:`Nominal`, the tracked trajectory and its
  mode schedule (active constraints per sample, impacts at duplicated knots).
- :mod:`~contactopt.control.linearize` — exact linearization of the constrained dynamics
  and the manifold constraint F of (5.18); full-rank row bases; the impact map (3.3).
- :mod:`~contactopt.control.riccati` — TVLQR (5.12), the null-space ODE (5.16) and the
  constrained Riccati sweep (5.17).
- :mod:`~contactopt.control.design` — :func:`design_lqr`: per-mode constrained LQR and the
  jump Riccati equation through impacts.
- :mod:`~contactopt.control.qp` — :class:`QPController`, the QP feedback controller (5.19)
  on DAQP (default) or OSQP (:mod:`~contactopt.control.qp_solvers`).
- :mod:`~contactopt.control.closed_loop` — :func:`run_closed_loop` in the time-stepping
  simulator; :class:`ClosedLoopResult`; cost of transport.
- :mod:`~contactopt.control.equilibrium` — static nominals (standing still in contact).
"""
from .closed_loop import (ClosedLoopResult, SampledController, absolute_work,
                          cost_of_transport, run_closed_loop)
from .design import TrackingLQR, design_lqr, state_weight, weight_matrix
from .linearize import ActiveSet, ConstrainedDynamics, Linearization, independent_rows
from .equilibrium import static_equilibrium, static_nominal, touch_down
from .nominal import Nominal, Segment
from .qp import Fallback, QPController, QPOptions, QPStats
from .riccati import (constrained_riccati, gains, manifold_residual, nullspace_basis,
                      nullspace_flow, riccati_sweep)

__all__ = ["ActiveSet", "ClosedLoopResult", "ConstrainedDynamics", "Fallback",
           "Linearization", "Nominal", "QPController", "QPOptions", "QPStats",
           "SampledController", "Segment", "TrackingLQR", "absolute_work",
           "constrained_riccati", "cost_of_transport", "design_lqr", "gains",
           "independent_rows", "manifold_residual", "nullspace_basis", "nullspace_flow",
           "riccati_sweep", "run_closed_loop", "state_weight", "static_equilibrium",
           "static_nominal", "touch_down", "weight_matrix"]
