"""A generated report opened in headless Chromium: every figure and the animation render,
and the page makes no network request (a recording proxy sees nothing). The screenshot is
kept in runs/report-screenshot.png.

Runs when Chromium is installed (``.ci/run`` installs Debian's package and then sets
CONTACTOPT_REQUIRE_BROWSER=1, so in CI a missing browser is a failure, not a skip).
"""
import http.server
import os
import re
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from contactopt.robots import build_model
from contactopt.studies import StudyRun

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
REQUIRED = os.environ.get("CONTACTOPT_REQUIRE_BROWSER") == "1"

pytestmark = pytest.mark.skipif(CHROMIUM is None and not REQUIRED,
                                reason="Chromium is not installed")


class _Recorder(http.server.BaseHTTPRequestHandler):
    seen: list = []

    def _refuse(self):
        _Recorder.seen.append(self.requestline)
        self.send_response(403)
        self.end_headers()

    do_GET = do_POST = do_CONNECT = do_HEAD = _refuse

    def log_message(self, *args):
        pass


# The browser's own background traffic (updates, clock, accounts), not the page's
_BROWSER_SERVICES = ("google.com", "googleapis.com", "gstatic.com")


def _page_requests() -> list[str]:
    def host(line):
        target = line.split()[1]
        return re.sub(r"^[a-z]+://", "", target).split("/")[0].split(":")[0]

    return [r for r in _Recorder.seen
            if not any(host(r) == s or host(r).endswith("." + s) for s in _BROWSER_SERVICES)]


def _chromium(args, tmp_path, proxy_port):
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}",
             f"--proxy-server=http://127.0.0.1:{proxy_port}", "--proxy-bypass-list=<-loopback>",
             "--virtual-time-budget=8000"]
    assert CHROMIUM, "CONTACTOPT_REQUIRE_BROWSER=1 but Chromium is not installed"
    return subprocess.run([CHROMIUM, *flags, *args], capture_output=True, text=True,
                          timeout=120)


def test_report_renders_offline(tmp_path):
    import matplotlib.pyplot as plt

    run = StudyRun(study="browser-demo", out=tmp_path / "run")
    fig, ax = plt.subplots()
    ax.plot(np.linspace(0, 1, 10), np.linspace(0, 1, 10) ** 2)
    run.figure(fig, "curve", "a curve")
    system = build_model("acrobot")
    t = np.linspace(0, 1, 21)
    q = np.column_stack([np.sin(2 * t), np.cos(3 * t)])
    run.animation(system, t, q, "swing", "an acrobot swinging")
    run.check("demo", True)
    run.write()
    report = (run.out / "report.html").resolve()

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Recorder)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        dom = _chromium(["--dump-dom", report.as_uri()], tmp_path, server.server_port)
        match = re.search(r"images rendered: (\d+) of (\d+)", dom.stdout)
        assert match, dom.stdout[-2000:] + dom.stderr[-2000:]
        rendered, total = map(int, match.groups())
        assert total == 2 and rendered == total
        shot = Path("runs") / "report-screenshot.png"
        shot.parent.mkdir(exist_ok=True)
        _chromium([f"--screenshot={shot.resolve()}", "--window-size=1100,2400",
                   report.as_uri()], tmp_path, server.server_port)
        assert shot.stat().st_size > 20_000
        assert _page_requests() == []
        _Recorder.seen.clear()
        # the detector works: a page that loads a remote image is seen
        probe = tmp_path / "probe.html"
        probe.write_text("<img src='http://figures.example.org/plot.png'>")
        _chromium(["--dump-dom", probe.as_uri()], tmp_path, server.server_port)
        assert any("figures.example.org" in r for r in _page_requests())
    finally:
        server.shutdown()
