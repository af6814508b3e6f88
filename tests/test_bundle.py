import json

import numpy as np
import pytest

from contactopt.bundle import read_bundle, write_bundle
from contactopt.errors import DimensionError, ModelError


def test_roundtrip_keeps_arrays_and_metadata_even_with_dotted_stems(tmp_path):
    out = write_bundle(tmp_path / "run.certificate", {"kind": "K", "x": np.float64(2.5)},
                       {"a": np.arange(6.0).reshape(2, 3)})
    assert out.name == "run.certificate.json" and (tmp_path / "run.certificate.npz").is_file()
    meta, arrays = read_bundle(out, key="kind", expected="K", required=("a",),
                               shapes={"a": (2, 3)})
    assert meta["x"] == 2.5
    np.testing.assert_array_equal(arrays["a"], np.arange(6.0).reshape(2, 3))


def test_refusals_name_the_file_and_the_problem(tmp_path):
    write_bundle(tmp_path / "r", {"kind": "K"}, {"a": np.zeros(3)})
    with pytest.raises(ModelError, match="kind 'K', expected 'L'"):
        read_bundle(tmp_path / "r", key="kind", expected="L")
    with pytest.raises(ModelError, match=r"lacks arrays \['b'\]"):
        read_bundle(tmp_path / "r", required=("b",))
    with pytest.raises(DimensionError, match="array a has shape"):
        read_bundle(tmp_path / "r", shapes={"a": (4,)})
    with pytest.raises(ModelError, match="not found"):
        read_bundle(tmp_path / "missing")
    np.savez(tmp_path / "evil.npz", a=np.array([object()], dtype=object))
    (tmp_path / "evil.json").write_text(json.dumps({"kind": "K"}))
    with pytest.raises(ModelError, match="cannot read the arrays"):
        read_bundle(tmp_path / "evil")
    (tmp_path / "list.json").write_text("[1]")
    with pytest.raises(ModelError, match="top level is not an object"):
        read_bundle(tmp_path / "list")
    with pytest.raises(TypeError, match="cannot write object"):
        write_bundle(tmp_path / "w", {"f": object()}, {})
