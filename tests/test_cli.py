"""The command line: list, model show, run model-check (the study contract)."""
import json

import pytest

from contactopt.cli import main


def test_list_prints_studies_and_models(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "model-check" in out and "spring-flamingo" in out and "finger-ellipse" in out


def test_model_show_draws(tmp_path, capsys):
    png = tmp_path / "wheel.png"
    assert main(["model", "show", "rimless-wheel", "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert "nq=3 nv=3 nu=0" in out and "spoke7" in out
    assert png.stat().st_size > 5000


def test_unknown_names_are_usage_errors(capsys):
    assert main(["model", "show", "unicorn"]) == 2
    assert "unknown model 'unicorn'" in capsys.readouterr().err
    assert main(["run", "no-such-study"]) == 2


def test_model_check_study(tmp_path):
    out = tmp_path / "mc"
    assert main(["run", "model-check", "--quick", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["study"] == "model-check" and metrics["success"] is True
    for name in ("five-link-biped", "spring-flamingo", "four-bar", "finger-ellipse"):
        assert metrics[f"{name}_mass_matrix_symmetric_pd"] is True
        assert metrics[f"{name}_energy_drift"] <= 1e-6
    assert all(metrics["checks"].values())
    html = (out / "report.html").read_text()
    assert "data:image/png;base64" in html and "model-check" in html
