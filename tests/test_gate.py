import json

import pytest

from dancebench.bench import gate
from dancebench.errors import InputError

METRICS = {"tracking.salsa-test.apf.mpjpe_mm": 8.0, "audio.mixed.f_measure": 0.96,
           "genre.mixed.window_accuracy": 1.0, "ungated.thing": 3.0,
           "audio.mixed.librosa.f_measure": 0.5, "audio.mixed.acc1": 0.0}


def test_baseline_thresholds_are_measured_plus_margin():
    base = gate.make_baseline(METRICS, preset="smoke", seed=0)
    g = base["gates"]
    assert "ungated.thing" not in g
    assert "audio.mixed.librosa.f_measure" not in g  # the comparison is not our system
    assert "audio.mixed.acc1" not in g  # 0 cannot fall: the gate could never fail
    assert g["tracking.salsa-test.apf.mpjpe_mm"]["threshold"] == pytest.approx(10.0)
    assert g["audio.mixed.f_measure"]["threshold"] == pytest.approx(0.96 - 0.048)
    assert all(r["ok"] for r in gate.check(METRICS, base))


def test_regression_and_missing_metric_fail():
    base = gate.make_baseline(METRICS, preset="smoke", seed=0)
    worse = dict(METRICS, **{"tracking.salsa-test.apf.mpjpe_mm": 10.5})
    del worse["audio.mixed.f_measure"]
    rows = {r["name"]: r for r in gate.check(worse, base)}
    assert not rows["tracking.salsa-test.apf.mpjpe_mm"]["ok"]
    assert rows["tracking.salsa-test.apf.mpjpe_mm"]["margin"] == pytest.approx(-0.5)
    assert not rows["audio.mixed.f_measure"]["ok"]
    table = gate.format_table(list(rows.values()))
    assert "REGRESSION" in table and "missing" in table


def test_old_schema_is_refused(tmp_path):
    p = tmp_path / "baseline.json"
    p.write_text(json.dumps({"schema": 0, "gates": {}}))
    with pytest.raises(InputError, match="baseline schema 0, this version reads schema 1"):
        gate.load_baseline(p)
    with pytest.raises(InputError, match="metrics file .* not found"):
        gate.load_metrics(tmp_path / "nope.json")


def test_cli_gate_exit_codes(tmp_path, capsys):
    from dancebench.cli import main

    run = tmp_path / "metrics.json"
    run.write_text(json.dumps({"schema": 1, "preset": "smoke", "seed": 0, "metrics": METRICS}))
    base = tmp_path / "baseline.json"
    assert main(["gate", str(run), "--baseline", str(base), "--update"]) == 0
    assert main(["gate", str(run), "--baseline", str(base)]) == 0
    worse = dict(METRICS, **{"genre.mixed.window_accuracy": 0.5})
    run.write_text(json.dumps({"schema": 1, "preset": "smoke", "seed": 0, "metrics": worse}))
    assert main(["gate", str(run), "--baseline", str(base)]) == 1
    out = capsys.readouterr().out
    assert "genre.mixed.window_accuracy" in out and "regressions: genre.mixed" in out
