"""Self-contained ``report.html`` for a study folder (figures embedded, no network)."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path


def _row(name, value, verdict=""):
    return (f"<tr><td>{html.escape(str(name))}</td><td>{html.escape(str(value))}</td>"
            f"<td>{verdict}</td></tr>")


def write_report(out: Path, metrics: dict, check_details: dict, figures: list,
                 parameters: dict, notes: list) -> Path:
    """Write ``out/report.html``; every string from the run is escaped."""
    out = Path(out)
    checks = metrics.get("checks", {})
    rows = []
    for name, passed in checks.items():
        verdict = ("<b style='color:green'>passed</b>" if passed
                   else "<b style='color:red'>FAILED</b>")
        rows.append(_row(name, check_details.get(name, ""), verdict))
    metric_rows = [_row(k, v) for k, v in metrics.items() if k != "checks"]
    figs = []
    for name, caption in figures:
        data = base64.b64encode((out / name).read_bytes()).decode()
        figs.append(f"<figure><img src='data:image/png;base64,{data}' style='max-width:100%'>"
                    f"<figcaption>{html.escape(caption or name)}</figcaption></figure>")
    params = html.escape(json.dumps(parameters, indent=2, default=str))
    note_items = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
    title = html.escape(str(metrics.get("study", "study")))
    status = "success" if metrics.get("success") else "FAILED"
    page = f"""<!doctype html><html><head><meta charset='utf-8'><title>{title}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:auto}}td{{padding:2px 8px}}
table{{border-collapse:collapse}}tr:nth-child(even){{background:#f2f2f2}}</style></head><body>
<h1>{title}: {status}</h1>
<h2>Checks</h2><table><tr><th>check</th><th>detail</th><th>verdict</th></tr>{''.join(rows)}</table>
<h2>Metrics</h2><table>{''.join(metric_rows)}</table>
<h2>Figures</h2>{''.join(figs)}
<h2>Notes</h2><ul>{note_items}</ul>
<h2>Parameters</h2><pre>{params}</pre>
</body></html>"""
    path = out / "report.html"
    path.write_text(page)
    return path
