"""Self-contained ``report.html`` of a study folder: no network, every asset embedded.

The report is rebuilt from what the folder holds (``metrics.json`` and the manifest
``report.json``), so ``contactopt report DIR`` regenerates it from a saved run. Every
string that came from a file is HTML-escaped, and only plain file names of PNG/GIF
files inside the folder are embedded (a manifest naming ``../x`` is refused).
"""
from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

from ..errors import ModelError

MAX_ASSET_BYTES = 50_000_000
_MIME = {".png": "image/png", ".gif": "image/gif"}

# After load, count the images that decoded; a browser test reads this status.
_RENDER_SCRIPT = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.getElementById('render-status').textContent =
    'images rendered: ' + ok + ' of ' + imgs.length;
});
</script>"""


def _load_json(path: Path) -> dict:
    try:
        value = json.loads(path.read_text())
    except FileNotFoundError:
        return {}
    except json.JSONDecodeError as err:
        raise ModelError(f"{path.name} is not valid JSON: {err}") from None
    if not isinstance(value, dict):
        raise ModelError(f"{path.name} must hold a JSON object")
    return value


def _asset(out: Path, name: str) -> str | None:
    """The data URI of a figure in ``out``, or None when it is missing or not allowed."""
    name = str(name)
    if Path(name).name != name or Path(name).suffix.lower() not in _MIME:
        raise ModelError(f"report manifest names {name!r}: only PNG/GIF files inside the "
                         "run folder may be embedded")
    path = out / name
    if not path.is_file() or path.stat().st_size > MAX_ASSET_BYTES:
        return None
    data = base64.b64encode(path.read_bytes()).decode()
    return f"data:{_MIME[path.suffix.lower()]};base64,{data}"


def _figure(uri: str | None, caption: str) -> str:
    if uri is None:
        return f"<p><i>missing figure: {html.escape(caption)}</i></p>"
    return (f"<figure><img src='{uri}' style='max-width:100%'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _history_png(name: str, rows: list[dict]) -> str | None:
    """A convergence plot of a solver history, as a data URI (log scale where positive)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    keys = [k for k in (rows[0] if rows else {}) if k not in ("iteration", "iter")]
    keys = [k for k in keys if all(isinstance(r.get(k), (int, float)) for r in rows)]
    if not rows or not keys:
        return None
    fig, ax = plt.subplots(figsize=(6, 3))
    for k in keys:
        values = [abs(r[k]) if r[k] is not None else float("nan") for r in rows]
        ax.plot(range(len(rows)), values, label=k)
    if all(all(abs(r[k] or 0) > 0 for r in rows) for k in keys):
        ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_title(name)
    ax.legend(fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def _row(cells) -> str:
    return "<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>"


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return html.escape(json.dumps(value) if isinstance(value, (list, dict)) else str(value))


def write_report(out: str | Path) -> Path:
    """(Re)write ``out/report.html`` from ``out/metrics.json`` and ``out/report.json``."""
    out = Path(out)
    if not (out / "metrics.json").is_file():
        raise ModelError(f"{out} holds no metrics.json: not a study folder")
    metrics = _load_json(out / "metrics.json")
    manifest = _load_json(out / "report.json")
    details = manifest.get("check_details", {})
    checks = metrics.get("checks", {})
    check_rows = []
    for name, passed in checks.items():
        verdict = ("<b style='color:green'>passed</b>" if passed
                   else "<b style='color:red'>FAILED</b>")
        check_rows.append(_row([html.escape(str(name)), html.escape(str(details.get(name, ""))),
                                verdict]))
    metric_rows = [_row([html.escape(str(k)), _fmt(v)]) for k, v in metrics.items()
                   if k != "checks"]
    figures = [_figure(_asset(out, n), c or n) for n, c in manifest.get("figures", [])]
    animations = [_figure(_asset(out, n), c or n) for n, c in manifest.get("animations", [])]
    histories = [_figure(_history_png(str(n), rows), f"convergence: {n}")
                 for n, rows in manifest.get("histories", {}).items() if rows]
    notes = "".join(f"<li>{html.escape(str(n))}</li>" for n in manifest.get("notes", []))
    params = html.escape(json.dumps(manifest.get("parameters", {}), indent=2, default=str))
    title = html.escape(str(metrics.get("study", "study")))
    status = ("success" if metrics.get("success") else
              "UNFINISHED" if metrics.get("finished") is False else "FAILED")
    page = f"""<!doctype html><html><head><meta charset='utf-8'><title>{title}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:auto;padding:1em}}
td{{padding:2px 8px;vertical-align:top}}table{{border-collapse:collapse}}
tr:nth-child(even){{background:#f2f2f2}}</style></head><body>
<h1>{title}: {status}</h1>
<p id='render-status'>images rendered: not yet counted</p>
<h2>Checks</h2><table><tr><th>check</th><th>detail</th><th>verdict</th></tr>
{''.join(check_rows)}</table>
<h2>Metrics</h2><table>{''.join(metric_rows)}</table>
<h2>Animation</h2>{''.join(animations) or '<p>none</p>'}
<h2>Figures</h2>{''.join(figures) or '<p>none</p>'}
<h2>Solver convergence</h2>{''.join(histories) or '<p>none recorded</p>'}
<h2>Notes</h2><ul>{notes}</ul>
<h2>Parameters</h2><pre>{params}</pre>
{_RENDER_SCRIPT}
</body></html>"""
    path = out / "report.html"
    path.write_text(page)
    return path
