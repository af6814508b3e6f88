"""Every method page in docs/methods/ runs: its Python example executes as written
(in a scratch directory), and every figure it shows exists."""
import re
from pathlib import Path

import pytest

METHODS = Path(__file__).resolve().parents[1] / "docs" / "methods"
PAGES = sorted(p for p in METHODS.glob("*.md") if p.name != "index.md")


def _examples(page: Path) -> list[str]:
    """The Python blocks of ``page``, each padded with blank lines so that a traceback
    names the line of the page."""
    text = page.read_text()
    return ["\n" * text[:m.start(1)].count("\n") + m.group(1)
            for m in re.finditer(r"```python\n(.*?)```", text, re.S)]


def test_every_page_has_one_example_and_a_figure():
    assert len(PAGES) >= 12
    for page in PAGES:
        text = page.read_text()
        assert len(_examples(page)) == 1, page.name
        figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
        assert figures, f"{page.name} shows no figure"
        for fig in figures:
            assert (page.parent / fig).resolve().is_file(), f"{page.name}: {fig} is missing"
        assert re.search(r"\(\d\.\d+\)", text), f"{page.name} cites no thesis equation"


@pytest.mark.parametrize("page", PAGES, ids=[p.stem for p in PAGES])
def test_the_example_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(_examples(page)[0], str(page), "exec"), {"__name__": "__doc_example__"})
