"""Two study folders side by side: metrics with their difference, checks, figures."""
from __future__ import annotations

import html
from pathlib import Path

from .report import _asset, _fmt, _load_json, _row
from ..errors import ModelError


def write_comparison(first: str | Path, second: str | Path, out: str | Path) -> Path:
    """Write an HTML page comparing two runs (of the same or different studies)."""
    a, b = Path(first), Path(second)
    ma, mb = _load_json(a / "metrics.json"), _load_json(b / "metrics.json")
    if not ma or not mb:
        raise ModelError("compare needs two study folders, each with a metrics.json")
    rows = []
    for key in dict.fromkeys([*ma, *mb]):
        if key == "checks":
            continue
        va, vb = ma.get(key), mb.get(key)
        diff = ""
        if isinstance(va, (int, float)) and isinstance(vb, (int, float)) and \
                not isinstance(va, bool):
            diff = f"{vb - va:+.4g}" + (f" ({(vb - va) / abs(va):+.1%})" if va else "")
        rows.append(_row([html.escape(key), _fmt(va), _fmt(vb), diff]))
    ca, cb = ma.get("checks", {}), mb.get("checks", {})
    check_rows = [_row([html.escape(k), str(ca.get(k, "—")), str(cb.get(k, "—"))])
                  for k in dict.fromkeys([*ca, *cb])]
    fa = _load_json(a / "report.json").get("figures", [])
    fb = _load_json(b / "report.json").get("figures", [])
    names = dict.fromkeys([n for n, _ in fa] + [n for n, _ in fb])
    figure_rows = []
    for n in names:
        cells = []
        for folder in (a, b):
            uri = _asset(folder, n)
            cells.append(f"<img src='{uri}' style='max-width:100%'>" if uri else "—")
        figure_rows.append(_row([html.escape(n), *cells]))
    page = f"""<!doctype html><html><head><meta charset='utf-8'><title>compare</title>
<style>body{{font-family:sans-serif;margin:1em}}td{{padding:2px 8px;vertical-align:top}}
table{{border-collapse:collapse}}tr:nth-child(even){{background:#f2f2f2}}</style></head><body>
<h1>{html.escape(str(a))} vs {html.escape(str(b))}</h1>
<h2>Metrics</h2><table><tr><th>metric</th><th>first</th><th>second</th><th>change</th></tr>
{''.join(rows)}</table>
<h2>Checks</h2><table><tr><th>check</th><th>first</th><th>second</th></tr>
{''.join(check_rows)}</table>
<h2>Figures</h2><table>{''.join(figure_rows)}</table></body></html>"""
    path = Path(out)
    path.write_text(page)
    return path
