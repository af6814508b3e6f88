"""contactopt.sim: simulation of ContactSystems (thesis 3.2).

- :mod:`~contactopt.sim.lcp` — LCP solvers: Lemke (native + NumPy), PGS, enumeration.
- :mod:`~contactopt.sim.timestepping` — the time-stepping LCP scheme (3.7)–(3.13).
- :mod:`~contactopt.sim.impact` — impact laws: inelastic (3.2)–(3.3), Routh, simultaneous.
- :mod:`~contactopt.sim.hybrid` — event-driven simulation with an impact law.
- :mod:`~contactopt.sim.result` — the savable :class:`SimulationResult`.
"""
from .lcp import LCPSolution, LCPStatus, Lemke, enumerate_solutions, lemke, pgs
from .result import SimStatus, SimulationResult
from .timestepping import Disturbance, TimeStepper, TimeSteppingOptions, simulate

__all__ = ["Disturbance", "LCPSolution", "LCPStatus", "Lemke", "SimStatus",
           "SimulationResult", "TimeStepper", "TimeSteppingOptions", "enumerate_solutions",
           "lemke", "pgs", "simulate"]
