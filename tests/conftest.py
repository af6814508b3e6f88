import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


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
