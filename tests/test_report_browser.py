"""The bench report in a real headless browser (Chromium): no sideways overflow, images load.

Needs Debian's ``chromium`` (``scripts/setup.sh`` installs it); skipped with that said
when it is missing.
"""

import json
import shutil
import struct
import subprocess
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from dancebench.bench.report import Section, Table, bench_title, write_bench_pages  # noqa: E402

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed "
                                "(Debian package chromium; scripts/setup.sh installs it)")
SMOKE = Path(__file__).parent / "data" / "smoke_metrics.json"
WIDTH, HEIGHT = 1280, 800
#: Appended to a copy of the page: measures it once loaded, into <pre id="probe">.
PROBE = """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const summary = document.getElementById('summary');
  const r = {width: window.innerWidth, scroll: document.documentElement.scrollWidth,
             images: imgs.length,
             broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length,
             summaryBottom: summary ? summary.getBoundingClientRect().bottom : null};
  const p = document.createElement('pre'); p.id = 'probe'; p.textContent = JSON.stringify(r);
  document.body.appendChild(p);
});
</script>"""


def _chromium(tmp_path, *args):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--user-data-dir={tmp_path / 'profile'}", f"--window-size={WIDTH},{HEIGHT}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout


def _measure(tmp_path, page):
    probe = page.with_name("probe-" + page.name)
    probe.write_text(page.read_text() + PROBE)
    dom = _chromium(tmp_path, "--virtual-time-budget=5000", "--dump-dom", probe.as_uri())
    start = dom.index('<pre id="probe">') + len('<pre id="probe">')
    return json.loads(dom[start:dom.index("</pre>", start)])


def _report(out):
    fig, ax = plt.subplots(figsize=(14, 3))  # wider than the window: must be scaled down
    ax.plot([0, 1], [0, 1])
    fig.savefig(out / "tracking_salsa-test.png", dpi=100)
    plt.close(fig)
    doc = json.loads(SMOKE.read_text())
    wide = Table(["metric"] + [f"column {i} (mm)" for i in range(30)],
                 [["tracking.salsa-test.apf.mpjpe_mm"] + [3.14159] * 30])
    world = Section("World 10000 (seed 10000)", "A paragraph. " * 80 + "\n\nAnother one.",
                    [wide], ["tracking_salsa-test.png"], folded=False)
    write_bench_pages(out, doc, [world], title=bench_title(doc), env={"seed": 10000})
    return out / "report.html"


def test_report_fits_1280_px_and_every_image_loads(tmp_path):
    out = tmp_path / "smoke"
    out.mkdir()
    page = _report(out)
    probe = _measure(tmp_path, page)
    assert probe["width"] == WIDTH
    assert probe["scroll"] <= probe["width"], probe  # the wide table scrolls inside itself
    assert probe["images"] == 1 and probe["broken"] == 0
    assert probe["summaryBottom"] <= HEIGHT  # the summary fits the first screen
    _chromium(tmp_path, f"--screenshot={tmp_path / 'shot.png'}", page.as_uri())
    head = (tmp_path / "shot.png").read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", head[16:24]) == (WIDTH,
                                                                                   HEIGHT)


def test_probe_sees_overflow_and_a_broken_image(tmp_path):
    page = tmp_path / "old.html"
    page.write_text("<!doctype html><html><body><pre>" + "x" * 600 + "</pre>"
                    "<img src='data:image/png;base64,AAAA'></body></html>")
    probe = _measure(tmp_path, page)
    assert probe["scroll"] > probe["width"] and probe["broken"] == 1
