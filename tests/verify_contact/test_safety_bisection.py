"""verify_region_bisection's ``check_lo``: lo is solved only when no larger ρ passed, and the
answer (ρ and its certificate) is the one found with lo checked first; ``check_hi=False``:
hi (known to fail) is not solved."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from contactopt.verify.contact import programs


@pytest.fixture
def stub(monkeypatch):
    """Programs feasible exactly for ρ ≤ ``limit`` (ρ read off G_I = shape/ρ); each solve
    is recorded."""
    state = {"limit": 0.3, "solved": []}

    def solve(form, pieces, options, name):
        rho = 1.0 / pieces.G_I[0, 0]
        state["solved"].append(rho)
        check = SimpleNamespace(verified=rho <= state["limit"])
        res = SimpleNamespace(value=lambda V, rho=rho: ("V at", rho), solve_time_s=0.0)
        return SimpleNamespace(V=None, prog=None), res, check, 0.0

    monkeypatch.setattr(programs, "_solve", solve)
    monkeypatch.setattr(programs, "program_size", lambda prog: {})
    return state


def _run(check_lo, lo=0.01, hi=1.0, check_hi=True):
    return programs.verify_region_bisection(SimpleNamespace(name="stub"), degree=2,
                                            shape=np.eye(2), G_O=None, lo=lo, hi=hi,
                                            rel_tol=0.05, check_lo=check_lo,
                                            check_hi=check_hi)


def test_same_answer_with_one_solve_fewer(stub):
    first = _run(True)
    n_first = len(stub["solved"])
    stub["solved"].clear()
    later = _run(False)
    assert later.rho == first.rho and 0.3 * 0.95 <= later.rho <= 0.3
    assert later.V == first.V == ("V at", later.rho)
    assert len(stub["solved"]) == n_first - 1 and 0.01 not in stub["solved"]


def test_lo_solved_last_when_nothing_larger_passes(stub):
    stub["limit"] = 0.0101          # only lo (0.01) passes: every midpoint is above 0.0103
    res = _run(False, hi=0.02)
    assert res.rho == 0.01 and res.V == ("V at", 0.01)
    assert stub["solved"][-1] == 0.01 and res.history[-1] == {"rho": 0.01, "feasible": True}
    stub["limit"] = 0.001           # nothing feasible: the answer is "none", as with lo first
    res = _run(False, hi=0.02)
    assert math.isnan(res.rho) and res.V is None


def test_known_failing_hi_is_not_solved(stub):
    first = _run(False)
    n_first = len(stub["solved"])
    stub["solved"].clear()
    res = _run(False, check_hi=False)
    assert (res.rho, res.V) == (first.rho, first.V)
    assert 1.0 not in stub["solved"] and len(stub["solved"]) == n_first - 1
