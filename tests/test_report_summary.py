"""The report's summary (summary.json, targets, change line), number formats and HTML."""

import json
from pathlib import Path

import pytest

from dancebench.bench import summary
from dancebench.bench.formats import fmt, fmt_delta, fmt_interval, unit
from dancebench.bench.report import Section, Table, bench_title, write_bench_pages
from dancebench.outdir import MARKER

SMOKE = Path(__file__).parent / "data" / "smoke_metrics.json"


def _doc(mpjpe=(3.0, 4.0, 12.0), states=(0.0, 3.0), preset="smoke"):
    """A schema-2 metrics document of three worlds with a few headline metrics."""
    worlds = {}
    for i, mm in enumerate(mpjpe):
        worlds[str(10000 + i)] = {
            "tracking.salsa-test.apf.mpjpe_mm": mm,
            "tracking.salsa-test.triangulate.mpjpe_mm": mm / 2,
            "audio.mixed.f_measure": 0.95, "audio.mixed.librosa.f_measure": 0.80,
            "audio.mixed.essentia.f_measure": 0.10,  # a plugin's row is not ours
            "motion.salsa.state_count_error_lower": states[0],
            "motion.salsa.state_count_error_upper": states[1],
        }
    means = {n: sum(w[n] for w in worlds.values()) / len(worlds) for n in worlds["10000"]}
    return {"schema": 2, "preset": preset, "card": "family", "config": "default",
            "seeds": [int(w) for w in worlds], "metrics": means, "worlds": worlds}


def _row(rows, label):
    return next(r for r in rows if r["label"] == label)


def test_units_have_one_rule_each():
    assert [unit(n) for n in ("tracking.a.apf.mpjpe_mm", "tracking.a.apf.angle_error_deg_lower",
                              "audio.a.estimated_bpm", "genre.a.max_change_delay_s",
                              "synthesis.a.boundary_offset_p95_ms", "audio.a.acc1",
                              "tracking.a.apf.frames_over_50mm")] == [
        "mm", "deg", "bpm", "time", "time", "rate", "rate"]
    assert [unit(h) for h in ("MPJPE (mm)", "torso (deg)", "true BPM", "p95 (ms)", "F")] == [
        "mm", "deg", "bpm", "time", "rate"]
    assert fmt(0.7284, "x.f_measure") == "0.728" and fmt(1.111, "x.f_measure") == "1.11"
    assert fmt(33.75, "frames/s (CPU)") == "33.8" and fmt(1.578, "angle (deg)") == "1.58"
    assert fmt(float("nan"), "x.mpjpe_mm") == "n/a" and fmt(1234.5, "x.rate") == "1234"
    assert fmt_interval(10.0, 5.03, 14.97, "x.mpjpe_mm") == "10.0 [5.0, 15.0]"
    assert fmt_delta(0.0) == "0" and fmt_delta(0.3749, "x.mpjpe_mm") == "+0.4"


def test_summary_rows_judge_targets_on_the_figure_they_name():
    rows = summary.summary_rows(_doc())
    mpjpe = _row(rows, "MPJPE, APF (mm)")
    assert mpjpe["mean"] == pytest.approx(19 / 3) and mpjpe["worst"] == 12.0
    assert mpjpe["peer"] == pytest.approx(19 / 6) and mpjpe["peer_name"] == "triangulation"
    assert mpjpe["met"] is False  # the mean meets 10 mm, the worst rig does not
    beat = _row(rows, "beat F-measure")
    assert beat["mean"] == pytest.approx(0.95) and beat["peer"] == pytest.approx(0.80)
    assert beat["met"] is True
    states = _row(rows, "state counts within 2 (share)")
    assert states["mean"] == pytest.approx(0.5) and states["met"] is False
    assert "salsa 14/12/13" in states["paper"]
    genre = _row(rows, "window accuracy")
    assert genre["n"] == 0 and genre["mean"] is None and genre["met"] is None
    assert summary.summary_rows(_doc(mpjpe=(3.0, 4.0, 9.0)))[0]["met"] is True


def test_targets_are_one_table():
    used = {h.target for h in summary.HEADLINES if h.target}
    assert used == set(summary.TARGETS)
    stages = {h.stage for h in summary.HEADLINES}
    assert stages == {"tracking", "beats/tempo", "genre", "motion models", "synthesis"}


def _write(out, doc, **kw):
    """A bench report folder as `dancebench bench` leaves it (its output marker included)."""
    write_bench_pages(out, doc, [Section("World 10000", "Tables.", [
        Table(["take", "MPJPE (mm)"], [["salsa-test", 3.04]])], folded=True)],
        title=bench_title(doc), env={"seed": 1}, **kw)
    (Path(out) / MARKER).touch()


def test_report_opens_on_the_summary_and_writes_summary_json(tmp_path):
    doc = json.loads(SMOKE.read_text())
    _write(tmp_path / "smoke", doc)
    md = (tmp_path / "smoke" / "report.md").read_text()
    assert md.index("## Summary") < md.index("## Distributions over the worlds")
    assert "| tracking | MPJPE, APF (mm) | 3 | 3.7 [3.0, 4.5] | 3.9 | - | 3.2 (triangulation) |" \
        in md
    assert "No previous run of this preset" in md
    summ = json.loads((tmp_path / "smoke" / "summary.json").read_text())
    assert summ["schema"] == 1 and summ["seeds"] == [10000, 10001, 10002]
    assert len(summ["rows"]) == len(summary.HEADLINES)
    assert summ["targets"] == len(summary.TARGETS) and summ["targets_met"] == 6
    assert summ["change"]["against"] is None


def test_change_line_against_the_previous_run_and_against_a_named_run(tmp_path):
    doc = json.loads(SMOKE.read_text())
    _write(tmp_path / "old", doc)
    _write(tmp_path / "other-preset", {**_doc(preset="default")})
    worse = json.loads(SMOKE.read_text())
    for world in worse["worlds"].values():
        world["tracking.salsa-test.apf.mpjpe_mm"] *= 1.1
    # beside them, folders dancebench did not make, or whose metrics.json is no file, are
    # never read: a user's folder, and one whose metrics.json is a link to /dev/zero
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "metrics.json").write_text(json.dumps(doc))
    (tmp_path / "zero").mkdir()
    (tmp_path / "zero" / MARKER).touch()
    (tmp_path / "zero" / "metrics.json").symlink_to("/dev/zero")
    _write(tmp_path / "new", worse)
    change = json.loads((tmp_path / "new" / "summary.json").read_text())["change"]
    assert change["against"] == str((tmp_path / "old" / "metrics.json").resolve())
    assert change["changed"] == ["tracking.salsa-test.apf.mpjpe_mm"]
    assert "1 metric(s) changed beyond the run-to-run spread" in change["line"]
    # restated against itself: nothing changed; only the summary block is replaced
    html_before = (tmp_path / "new" / "report.html").read_text()
    summary.restate(tmp_path / "new", tmp_path / "new")
    change = json.loads((tmp_path / "new" / "summary.json").read_text())["change"]
    assert change["changed"] == []
    md = (tmp_path / "new" / "report.md").read_text()
    assert "no metric changed beyond the run-to-run spread" in md and md.count("## Summary") == 1
    html = (tmp_path / "new" / "report.html").read_text()
    tail = html_before[html_before.index("<!-- /summary -->"):]
    assert html.endswith(tail) and "no metric changed" in html


def test_html_is_readable_and_self_contained(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    fig.savefig(tmp_path / "tracking_salsa-test.png")
    plt.close(fig)
    doc = _doc()
    write_bench_pages(tmp_path, doc, [Section(
        "World 10000", "First paragraph.\n\nSecond one.\n\n- a point\n- another",
        figures=["tracking_salsa-test.png"], folded=True)], title="t", env={})
    html = (tmp_path / "report.html").read_text()
    assert "<pre>" not in html and "<p>First paragraph.</p>" in html
    assert "<ul><li>a point</li><li>another</li></ul>" in html
    assert "<nav><h2>Contents</h2>" in html and "href='#s0'" in html and "id='s0'" in html
    assert "<details>" in html and "overflow-x:auto" in html and "<div class='scroll'>" in html
    assert "<figcaption>tracking_salsa-test: Angle error per body group" in html
    assert "data:image/png;base64," in html and "src='tracking" not in html
