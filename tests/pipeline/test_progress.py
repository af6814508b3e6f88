"""Live progress and Ctrl-C: the board records what IPOPT reports, an interrupt keeps the
last iterate (not the initial guess) and is raised as a KeyboardInterrupt."""
import io
import os
import signal

import numpy as np
import pytest

from contactopt.pipeline.progress import ProgressBoard, keep_last_iterate
from contactopt.robots import PendulumParams, build_model, pendulum_state
from contactopt.trajopt.dircon import DirconProblem, Mode
from contactopt.trajopt.dircon_result import DirconResult
from contactopt.trajopt.result import Status
from contactopt.trajopt.solve import SolveInterrupted


def pendulum_swing(n=12):
    system = build_model("pendulum-maximal")
    prob = DirconProblem(system, [Mode("swing", (), n, 1.0)])
    prob.set_initial_state(pendulum_state(PendulumParams(), np.pi / 3), np.zeros(3))
    return system, prob


def test_board_records_every_iteration_and_the_solve_converges():
    system, prob = pendulum_swing()
    stream = io.StringIO()
    board = ProgressBoard(stream, every_s=0.0, live=False)
    result = prob.solve({"progress": board.solver_progress("dircon")})
    board.end("dircon", result.status.value)
    rows = board.history("dircon")
    assert result.success and len(rows) == result.program.iterations + 1
    # the board's infeasibility is the worst group residual: the solve's own at the end
    assert rows[-1]["infeasibility"] == pytest.approx(
        max(v for k, v in result.residuals.items() if k != "bounds"), abs=1e-12)
    assert rows[0]["infeasibility"] > 1e-3 > rows[-1]["infeasibility"]
    assert rows[-1]["objective"] == pytest.approx(result.objective, rel=1e-9, abs=1e-12)
    text = stream.getvalue().splitlines()
    assert text[-1].split()[:2] == ["dircon", "solved"]


def test_ctrl_c_keeps_the_last_iterate(tmp_path):
    system, prob = pendulum_swing()
    board = ProgressBoard(io.StringIO(), live=False)
    inner = board.solver_progress("dircon")

    def report(iteration, x, f, info):
        inner(iteration, x, f, info)
        if iteration == 4:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt) as info:
        prob.solve({"progress": report})
    assert isinstance(info.value, SolveInterrupted)
    last = info.value.last_iterate
    assert isinstance(last, DirconResult) and last.status is Status.INTERRUPTED
    assert not last.success and 3 <= last.program.iterations <= 5
    # the kept values are IPOPT's iterate, not the initial guess
    guess = prob.program.block("q").guess
    assert np.max(np.abs(last.q - guess)) > 1e-3
    path = keep_last_iterate(tmp_path, "dircon_last_iterate", last)
    again = DirconResult.load(path, system)
    np.testing.assert_array_equal(again.q, last.q)
    assert again.status is Status.INTERRUPTED
    # the handler is restored: a later solve runs normally
    assert prob.solve().success
