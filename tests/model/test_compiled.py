"""The JIT path (C via gcc, called through ctypes) agrees with CasADi's VM."""
import numpy as np
import pytest

from contactopt.model.compiled import compiler
from contactopt.robots import build_model

pytest.importorskip("ctypes")


@pytest.fixture(autouse=True)
def _needs_compiler():
    try:
        compiler()
    except Exception as err:  # no C compiler: the JIT option says so itself
        pytest.skip(str(err))


@pytest.mark.parametrize("name", ["finger-ellipse", "five-link-biped"])
def test_native_equals_vm(name, rng):
    vm = build_model(name)
    jit = build_model(name, jit=True)
    for _ in range(3):
        q = vm.nominal_q + rng.uniform(-0.3, 0.3, vm.nq)
        v = rng.normal(size=vm.nv)
        for a, b in zip(vm.contact_terms(q, v), jit.contact_terms(q, v)):
            np.testing.assert_allclose(a, b, atol=1e-12, rtol=1e-12)
        np.testing.assert_allclose(vm.Jdot_v(q, v)[0], jit.Jdot_v(q, v)[0], atol=1e-12)
        assert vm.energy(q, v) == pytest.approx(jit.energy(q, v), rel=1e-13)
        pv, Rv = vm.body_poses(q)
        pj, Rj = jit.body_poses(q)
        np.testing.assert_allclose(pv, pj, atol=1e-13)
        np.testing.assert_allclose(Rv, Rj, atol=1e-13)
