"""The example of docs/sim.md runs."""
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "sim.md"


def test_docs_example_runs(tmp_path, monkeypatch):
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    code = code.replace("/tmp/biped_run", str(tmp_path / "biped_run"))
    exec(compile(code, str(DOC), "exec"), {})
