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
    assert "data:image/gif;base64" in html  # the four-bar animation
    assert (out / "four_bar_passive.gif").stat().st_size > 10_000


def test_report_rebuild_and_compare(tmp_path):
    from contactopt.studies import StudyRun

    def fake_run(folder, value, passed):
        import matplotlib.pyplot as plt

        run = StudyRun(study="demo", out=folder)
        run.metric("score", value)
        run.check("score_small", passed, f"score {value} <script>alert(1)</script>")
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, value])
        run.figure(fig, "line", "a line")
        run.convergence("solver", [{"objective": 10.0 / (k + 1), "infeasibility": 10.0 ** -k}
                                   for k in range(5)])
        run.write()
        return run

    fake_run(tmp_path / "a", 1.0, True)
    fake_run(tmp_path / "b", 1.5, False)
    (tmp_path / "a" / "report.html").unlink()
    assert main(["report", str(tmp_path / "a")]) == 0
    page = (tmp_path / "a" / "report.html").read_text()
    assert "demo: success" in page and "&lt;script&gt;alert(1)" in page
    assert "<script>alert(1)" not in page
    assert page.count("data:image/png;base64") == 2  # the figure and the convergence plot
    assert "demo: FAILED" in (tmp_path / "b" / "report.html").read_text()
    out = tmp_path / "cmp.html"
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out)]) == 0
    cmp = out.read_text()
    assert "+0.5 (+50.0%)" in cmp
    assert main(["report", str(tmp_path / "missing")]) == 2


def test_report_refuses_paths_outside_the_folder(tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "metrics.json").write_text('{"study": "x", "checks": {}}')
    (folder / "report.json").write_text('{"figures": [["../secret.png", "x"]]}')
    assert main(["report", str(folder)]) == 2
    assert "only PNG/GIF files inside the run folder" in capsys.readouterr().err
