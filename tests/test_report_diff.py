"""``dancebench diff``: every metric side by side, changes beyond the spread marked."""

import json
import math
from pathlib import Path

import pytest

from dancebench.bench import diff
from dancebench.cli import main
from dancebench.errors import InputError

SMOKE = Path(__file__).parent / "data" / "smoke_metrics.json"
PLANTED = "tracking.salsa-test.apf.mpjpe_mm"


def _runs(tmp_path, plant=1.10):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    doc = json.loads(SMOKE.read_text())
    (a / "metrics.json").write_text(json.dumps(doc))
    for world in doc["worlds"].values():
        world[PLANTED] *= plant
    doc["config"] = "other"
    (b / "metrics.json").write_text(json.dumps(doc))
    return a, b


def test_planted_mpjpe_regression_is_the_one_marked_and_every_metric_is_listed(tmp_path):
    a, b = _runs(tmp_path)
    ra, rb = diff.load_run(a), diff.load_run(b)
    rows = diff.compare(ra, rb)
    doc = json.loads(SMOKE.read_text())
    names = {n for world in doc["worlds"].values() for n in world} | set(doc["metrics"])
    assert {r["name"] for r in rows} == names
    assert [r["name"] for r in diff.changed(rows)] == [PLANTED]
    row = next(r for r in rows if r["name"] == PLANTED)
    assert row["rel"] == pytest.approx(0.10) and row["delta"] > row["limit"] > 0
    md = diff.diff_markdown(ra, rb, rows)
    assert md.count("\n| ") == len(rows) + 1  # header and one row per metric
    assert f"| **{PLANTED}** |" in md and "1 of " in md and "differ in config" in md


def test_a_change_within_the_spread_is_not_marked():
    # different worlds (no seed shared): unpaired, the world-to-world spread is wide
    a = {"path": "a", "meta": {}, "worlds": {"x.mpjpe_mm": {"1": 3.0, "2": 5.0, "3": 4.0}}}
    b = {"path": "b", "meta": {}, "worlds": {"x.mpjpe_mm": {"4": 3.2, "5": 5.2, "6": 4.2}}}
    (row,) = diff.compare(a, b)
    assert row["delta"] == pytest.approx(0.2) and row["mark"] == ""
    # the same worlds: the paired change is consistent, so it is marked
    b["worlds"]["x.mpjpe_mm"] = {"1": 3.2, "2": 5.2, "3": 4.3}
    assert diff.compare(a, b)[0]["mark"] == "changed"


def test_new_gone_and_unchanged_metrics():
    a = {"path": "a", "meta": {}, "worlds": {"x.f_measure": {"1": 0.9}, "y.acc1": {"1": 1.0}}}
    b = {"path": "b", "meta": {}, "worlds": {"x.f_measure": {"1": 0.9}, "z.acc1": {"1": 1.0}}}
    marks = {r["name"]: r["mark"] for r in diff.compare(a, b)}
    assert marks == {"x.f_measure": "", "y.acc1": "gone", "z.acc1": "new"}
    assert math.isnan(diff.compare(a, b)[1]["b"])


def test_cli_diff_prints_markdown_and_writes_html(tmp_path, capsys):
    a, b = _runs(tmp_path)
    assert main(["diff", str(a), str(b / "metrics.json"), "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# dancebench diff") and f"**{PLANTED}**" in out
    html = (tmp_path / "d" / "diff.html").read_text()
    assert "<tr class='marked'><td>" + PLANTED in html and "overflow-x:auto" in html
    assert (tmp_path / "d" / "diff.md").read_text().startswith("# dancebench diff")


def test_diff_names_a_bad_run(tmp_path, capsys):
    with pytest.raises(InputError, match="missing"):
        diff.load_run(tmp_path / "missing")
    (tmp_path / "metrics.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="'metrics' mapping"):
        diff.load_run(tmp_path)
    assert main(["diff", str(tmp_path), str(tmp_path)]) == 2
    assert "metrics.json" in capsys.readouterr().err


def test_bench_against_a_missing_run_fails_before_the_bench(tmp_path, capsys):
    code = main(["bench", "--preset", "smoke", "--against", str(tmp_path / "nothing"),
                 "--out", str(tmp_path / "run")])
    assert code == 2 and "nothing" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
