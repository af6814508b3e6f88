"""``run_closed_loop(keep_failure=True)``: a failed time step ends the run with the motion
up to it (climb-step-tracked judges a fall instead of losing it)."""
import numpy as np
import pytest

from contactopt.control import Nominal, run_closed_loop
from contactopt.errors import SolveError
from contactopt.sim import SimStatus, SimulationResult


class _Controller:
    class stats:
        @staticmethod
        def arrays():
            return {"qp_failed": np.zeros(3)}

    def __call__(self, t, q, v):
        return np.zeros(1)


class _FailingStepper:
    """Raises like the time stepper does when a step's LCP is unsolved, carrying
    ``partial`` (a SimulationResult, or None) as the last iterate."""

    class options:
        h = 0.1

    def __init__(self, partial):
        self.partial = partial

    def simulate(self, *args, **kwargs):
        raise SolveError("time step 3 failed", last_iterate=self.partial)


def _nominal_and_partial(k=4):
    t = np.linspace(0.0, 1.0, 11)
    nominal = Nominal.build(t, np.c_[t, 2 * t], np.ones((11, 2)) * [1, 2],
                            np.zeros((11, 1)), [()] * 11)
    sim = SimulationResult(t[:k], np.c_[t[:k], 2 * t[:k]] + 0.1, np.ones((k, 2)),
                           np.zeros((k - 1, 1)), np.zeros((k - 1, 0)), np.zeros((k - 1, 0)),
                           np.zeros((k - 1, 0), bool), np.zeros(k - 1), np.zeros(k - 1, bool),
                           status=SimStatus.FAILED, message="LCP unsolved")
    return t, nominal, sim


def test_a_failed_time_step_is_judged_not_lost():
    """The motion up to the failing step comes back with the nominal sampled at its times
    and the controller's statistics; its status and message are the stepper's."""
    t, nominal, sim = _nominal_and_partial()
    res = run_closed_loop(None, _Controller(), nominal, control_rate=10.0,
                          stepper=_FailingStepper(sim), keep_failure=True)
    assert not res.sim.success and res.sim.message == "LCP unsolved"
    assert res.t[-1] == pytest.approx(0.3)
    assert res.q_nominal == pytest.approx(np.c_[t[:4], 2 * t[:4]])
    assert np.abs(res.position_error()).max() == pytest.approx(0.1)
    assert list(res.stats) == ["qp_failed"]


@pytest.mark.parametrize("keep, partial", [(False, True), (True, False)])
def test_failures_raise_by_default_or_without_a_motion(keep, partial):
    """Without ``keep_failure``, or when the error carries no simulation, the error is
    raised as before."""
    _, nominal, sim = _nominal_and_partial()
    with pytest.raises(SolveError, match="time step 3 failed"):
        run_closed_loop(None, _Controller(), nominal, control_rate=10.0,
                        stepper=_FailingStepper(sim if partial else None), keep_failure=keep)
