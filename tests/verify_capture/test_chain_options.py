"""run_chain with outer options per N, and the rule of which basins make up a reported
N-step basin (only verified ones; an outer union with an unverified piece is not one)."""
from dataclasses import replace

import math

import pytest

from contactopt.errors import ModelError
from contactopt.robots.capture_models import LipmParams, lipm_capture
from contactopt.verify.capture.exact import exact_area
from contactopt.verify.capture.inner import InnerOptions
from contactopt.verify.capture.outer import OuterOptions
from contactopt.verify.capture.pipeline import counted_basins, run_chain, union_area
from contactopt.verify.capture.slices import Slice

P = LipmParams()
SL = Slice((0, 1), (-1.0, -3.0), (1.0, 3.0), rows=200)


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    out = tmp_path_factory.mktemp("chain")
    ins, outs = run_chain(lipm_capture(P), 1, InnerOptions(radius=6.0, max_iters=1),
                          (OuterOptions(degree=4), OuterOptions(degree=2)), out,
                          log=lambda s: None, inner_steps=0)
    return ins, outs


def test_outer_options_per_n_are_used_in_order(chain):
    ins, outs = chain
    assert [b.degrees["V"] for b in outs] == [4, 2]
    assert all(b.verified for b in outs) and len(ins) == 1 and ins[0].verified
    # both are outer approximations of the exact regions (Koolen et al.): the degree-2
    # (O2) is looser but may not cut the exact 1-step region
    tol = 2 * SL.row_height
    assert union_area(outs, 0, SL) >= exact_area(P, 0) - tol
    assert union_area(outs, 1, SL) >= exact_area(P, 1) - tol
    assert union_area(ins, 0, SL) <= exact_area(P, 0) + tol


def test_unverified_basins_are_not_counted(chain):
    ins, outs = chain
    bad_outer = replace(outs[1], report=None)          # no valid check: not verified
    assert not bad_outer.verified
    assert counted_basins([outs[0], bad_outer], 1) == []
    assert math.isnan(union_area([outs[0], bad_outer], 1, SL))
    assert counted_basins([outs[0], bad_outer], 0) == [outs[0]]
    bad_inner = replace(ins[0], report=None)
    assert counted_basins([bad_inner], 0) == [] and union_area([bad_inner], 0, SL) == 0.0


def test_run_chain_rejects_bad_outer_options():
    with pytest.raises(ModelError, match="outer must be"):
        run_chain(lipm_capture(P), 0, InnerOptions(), (), log=lambda s: None)
    with pytest.raises(ModelError, match="outer must be"):
        run_chain(lipm_capture(P), 0, InnerOptions(), [{"degree": 4}], log=lambda s: None)


def test_dsos_and_sdsos_outer_programs_are_looser_outer_basins():
    """DSOS ⊂ SDSOS ⊂ SOS restrict V of (O1), so {V ≥ 0} is still an outer basin, looser
    (measured at degree 4: SOS 0.600 (exact), SDSOS 2.48, DSOS 3.52 m²/s)."""
    from contactopt.verify.capture.outer import balancing_outer
    from contactopt.verify.capture.slices import area, basin_rows

    m, exact = lipm_capture(P), exact_area(P, 0)
    areas = {}
    for kind in ("sos", "sdsos", "dsos"):
        b = balancing_outer(m, OuterOptions(degree=4, kind=kind))
        assert b.verified, b.message
        assert b.degrees.get("kind", "sos") == kind
        areas[kind] = area(basin_rows([b], SL), SL)
    assert abs(areas["sos"] - exact) <= 1e-3 * exact + 2 * SL.row_height
    assert exact * 2 < areas["sdsos"] < areas["dsos"]
    with pytest.raises(ModelError, match="kind must be one of"):
        OuterOptions(kind="psd")


def test_saved_outer_certificate_rechecks_every_multiplier(chain, tmp_path):
    """Every S-procedure multiplier σ_i of (O1)/(O2) is an SOS constraint of the program
    (terms.checked_sos_poly), so the certificate loaded from disk re-checks σ_i ⪰ 0: a
    σ_i pushed out of the cone (its Gram matrix's diagonal lowered, the identity then
    violated) makes the basin unverified."""
    from dataclasses import replace as dc_replace

    from contactopt.verify.capture.basin import Basin

    ob = chain[1][0]
    cert = ob.certificate
    names = {c.name for c in cert.sos_constraints}
    sigmas = [f"{cl.name}.sigma{i}.gram" for cl in cert.claims for i in range(len(cl.ineqs))]
    assert sigmas and set(sigmas) <= names
    loaded = Basin.load(ob.save(tmp_path / "o0"))
    assert loaded.verified and {c.name for c in loaded.certificate.sos_constraints} == names
    con = next(c for c in cert.sos_constraints if c.name == sigmas[0])
    x = cert.x.copy()
    x[con.grams[0].start] -= 1.0                  # Q_00 of σ_0 lowered by 1
    bad = dc_replace(cert, x=x).check()
    assert not bad.valid and any(i.name == sigmas[0] for i in bad.failures())


def test_outer_relax_puts_only_the_large_gram_blocks_in_the_sdsos_cone():
    """OuterOptions(relax=(size, kind)) passes the engine's SosProgram relax: Gram blocks
    of ≥ size monomials become SDSOS, smaller ones stay PSD, so the (O1) set lies between
    the SOS one and the all-SDSOS one (still an outer basin), and the degrees record it."""
    from contactopt.sos.handles import SosKind
    from contactopt.verify.capture.outer import balancing_outer
    from contactopt.verify.capture.slices import area, basin_rows

    m, exact = lipm_capture(P), exact_area(P, 0)
    b = balancing_outer(m, OuterOptions(degree=4, relax=(6, "sdsos")))
    assert b.verified, b.message
    assert b.degrees["relax"] == "sdsos>=6"
    kinds = {(g.size, g.kind) for c in b.certificate.sos_constraints for g in c.grams}
    assert any(k is SosKind.SDSOS for _, k in kinds) and any(k is SosKind.SOS for _, k in kinds)
    assert all((k is SosKind.SDSOS) == (n >= 6) for n, k in kinds if n > 1), kinds
    full = balancing_outer(m, OuterOptions(degree=4, kind="sdsos"))
    a = area(basin_rows([b], SL), SL)
    tol = 2 * SL.row_height
    assert exact - tol <= a <= area(basin_rows([full], SL), SL) + tol
    with pytest.raises(ModelError, match="relax must be"):
        OuterOptions(relax=(6, "sos"))


def test_inner_options_per_n_are_used_in_order(tmp_path):
    """``inner`` as a sequence (one InnerOptions per N, the last repeats): here the funnel
    gets one alternation iteration (two history rows, A and B) while N = 0 gets two."""
    ins, outs = run_chain(lipm_capture(P), 1,
                          [InnerOptions(radius=6.0, max_iters=2),
                           InnerOptions(radius=6.0, max_iters=1, homogeneous=True)],
                          OuterOptions(degree=2), tmp_path, log=lambda s: None)
    assert [b.verified for b in ins] == [True, True], [b.message for b in ins]
    assert max(h[0] for h in ins[1].history) == 0 and ins[1].degrees["homogeneous"]
    assert max(h[0] for h in ins[0].history) == 1 and "homogeneous" not in ins[0].degrees
    with pytest.raises(ModelError, match="inner must be"):
        run_chain(lipm_capture(P), 0, [], OuterOptions(degree=2), log=lambda s: None)
