"""contactopt.sim: simulation of ContactSystems (thesis 3.2).

- :mod:`~contactopt.sim.lcp` — LCP solvers: Lemke (native + NumPy), PGS, enumeration.
- :mod:`~contactopt.sim.timestepping` — the time-stepping LCP scheme (3.7)–(3.13).
- :mod:`~contactopt.sim.impact` — impact laws: inelastic (3.2)–(3.3), Routh, simultaneous.
- :mod:`~contactopt.sim.hybrid` — event-driven simulation with an impact law.
- :mod:`~contactopt.sim.result` — the savable :class:`SimulationResult` (its ``check``
  recomputes the step residuals: :mod:`~contactopt.sim.residuals`).
"""
from .hybrid import HybridOptions, HybridSimulator, Mode, simulate_hybrid
from .impact import (ImpactOutcome, ImpactSet, InelasticLaw, LCPLaw, RouthLaw,
                     inelastic_impact, lcp_impact, routh_impact, simultaneous_impact)
from .lcp import LCPSolution, LCPStatus, Lemke, enumerate_solutions, lemke, pgs
from .result import SimStatus, SimulationResult
from .routh import RouthPath, routh_path
from .timestepping import Disturbance, TimeStepper, TimeSteppingOptions, simulate

__all__ = ["Disturbance", "HybridOptions", "HybridSimulator", "ImpactOutcome", "ImpactSet",
           "InelasticLaw", "LCPLaw", "LCPSolution", "LCPStatus", "Lemke", "Mode", "RouthLaw",
           "RouthPath", "SimStatus", "SimulationResult", "TimeStepper", "TimeSteppingOptions",
           "enumerate_solutions", "inelastic_impact", "lcp_impact", "lemke", "pgs",
           "routh_impact", "routh_path", "simulate", "simulate_hybrid",
           "simultaneous_impact"]
