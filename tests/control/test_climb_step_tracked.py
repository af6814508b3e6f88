"""climb-step-tracked --quick: the climb planned by hybrid DIRCON, executed by the
constrained/jump LQR + QP controller in the time stepper. Slow: the plan alone is an IPOPT
solve of several minutes here; the tracking adds a 3.4 s simulation at 2 kHz. It fails
while the plan misses its own knots (climb-step's integration_error): tracked to 0.011
until the right touchdown, then the foot lands 1.2 cm high and the robot falls."""
import json

import pytest

from contactopt.cli import main


@pytest.mark.slow
def test_climb_step_tracked_quick(tmp_path):
    out = tmp_path / "climb_tracked"
    code = main(["run", "climb-step-tracked", "--quick", "--out", str(out)])
    m = json.loads((out / "metrics.json").read_text())
    assert m["checks"]["plan_feasible"], m["checks"]
    assert m["lqr_jumps"] >= 1                       # the left touchdown's impact
    assert m["final_height_gain"] > 0.9 * m["nominal_height_gain"] > 0.27
    assert m["feet_on_step"] and m["max_tracking_error"] < 0.1
    assert m["qp_failures"] == 0 and m["qp_solve_time_median_s"] < 1e-3
    assert code == (0 if m["success"] else 1)


def test_a_failed_time_step_is_judged_not_lost(monkeypatch):
    """``execute``: when the time stepper raises (carrying the motion up to the failing
    step), the closed loop returns that motion with the nominal sampled at its times and
    the controller's statistics; a failure without a simulation is re-raised."""
    import numpy as np

    from contactopt.control import Nominal
    from contactopt.errors import SolveError
    from contactopt.sim import SimStatus, SimulationResult
    from contactopt.studies import climb_step_tracked as cst

    t = np.linspace(0.0, 1.0, 11)
    nominal = Nominal.build(t, np.c_[t, 2 * t], np.ones((11, 2)) * [1, 2], np.zeros((11, 1)),
                            [()] * 11)
    k = 4
    sim = SimulationResult(t[:k], np.c_[t[:k], 2 * t[:k]] + 0.1, np.ones((k, 2)),
                           np.zeros((k - 1, 1)), np.zeros((k - 1, 0)), np.zeros((k - 1, 0)),
                           np.zeros((k - 1, 0), bool), np.zeros(k - 1), np.zeros(k - 1, bool),
                           status=SimStatus.FAILED, message="LCP unsolved")

    class Controller:
        class stats:
            @staticmethod
            def arrays():
                return {"qp_failed": np.zeros(3)}

    def failing(*args, **kwargs):
        raise SolveError("time step 3 failed", last_iterate=sim)

    monkeypatch.setattr(cst, "run_closed_loop", failing)
    res = cst.execute(None, Controller(), nominal)
    assert not res.sim.success and res.sim.message == "LCP unsolved"
    assert res.t[-1] == pytest.approx(0.3)
    assert res.q_nominal == pytest.approx(np.c_[t[:k], 2 * t[:k]])
    assert np.abs(res.position_error()).max() == pytest.approx(0.1)
    assert list(res.stats) == ["qp_failed"]

    def bare(*args, **kwargs):
        raise SolveError("no simulation")

    monkeypatch.setattr(cst, "run_closed_loop", bare)
    with pytest.raises(SolveError, match="no simulation"):
        cst.execute(None, Controller(), nominal)
