import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_collection_modifyitems(config, items):
    """Modules marked ``long(seconds)`` (whole ``--quick`` study chains) run first, the
    longest first, and the rest keep their order: with ``--dist loadfile
    --no-loadscope-reorder`` the xdist workers take modules in this order, so the long
    ones start at once and the short tests fill in around them (longest processing time
    first). Without it xdist ordered modules by their number of tests, and a long module
    with few tests could start last and run on alone."""
    def weight(item):
        mark = item.get_closest_marker("long")
        return -float(mark.args[0]) if mark else 0.0
    items.sort(key=weight)     # stable: the collection order within equal weights


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture
def run_study(tmp_path):
    """``run_study(name, *flags)`` runs ``contactopt run name --quick`` (plus ``flags``)
    into a scratch folder and returns (exit code, metrics, folder)."""
    import json

    from contactopt.cli import main

    def run(name: str, *flags: str):
        out = tmp_path / name
        code = main(["run", name, "--quick", "--out", str(out), *flags])
        return code, json.loads((out / "metrics.json").read_text()), out

    return run
