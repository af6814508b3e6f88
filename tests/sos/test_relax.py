"""SosProgram(relax=(size, kind)): Gram blocks of at least ``size`` monomials become DSOS
or SDSOS (inner approximations), smaller ones stay PSD; the results are still SOS."""
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.sos import SosKind, SosProgram, variables

x, y = variables("x y")
P = (x - 2 * y) ** 2 + 0.1 * x ** 2      # Gram [[1.1, −2], [−2, 4]] on (x, y)
LAM = float(np.linalg.eigvalsh([[1.1, -2.0], [-2.0, 4.0]])[0])


def bound(relax):
    prog = SosProgram("relax", relax=relax)
    t = prog.new_scalar("t")
    con = prog.add_sos(P - t * (x ** 2 + y ** 2))
    prog.maximize(t)
    return prog, con, prog.solve()


@pytest.mark.parametrize("relax, expected, kind", [
    ((2, SosKind.DSOS), -0.9, SosKind.DSOS),     # 1.1 − t ≥ 2: diagonal dominance
    ((3, SosKind.DSOS), LAM, SosKind.SOS),       # the 2 × 2 block is below the size
    (None, LAM, SosKind.SOS)])
def test_relaxed_blocks_by_size(relax, expected, kind):
    prog, con, res = bound(relax)
    assert [g.kind for g in con.grams] == [kind]
    assert res.objective == pytest.approx(expected, abs=1e-6)
    assert res.check().valid
    assert np.linalg.eigvalsh(res.gram(con))[0] >= -1e-8


def test_sdsos_between_dsos_and_sos():
    t_s = bound((2, SosKind.SDSOS))[2].objective
    assert -0.9 - 1e-7 <= t_s <= LAM + 1e-7


def test_psd_matrices_are_not_relaxed():
    prog = SosProgram("m", relax=(1, SosKind.DSOS))
    assert prog.new_psd_matrix(3).gram.kind is SosKind.SOS


@pytest.mark.parametrize("relax", [(0, SosKind.DSOS), (4, SosKind.SOS), (4, "psd")])
def test_bad_relax_is_refused(relax):
    with pytest.raises((ModelError, ValueError), match="relax|SosKind|valid"):
        SosProgram("bad", relax=relax)
