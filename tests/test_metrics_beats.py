"""Beat and tempo metrics: known answers, the 5 s trim rule, degenerate input."""

import numpy as np
import pytest

from dancebench.errors import InputError
from dancebench.metrics.beats import (
    acc1,
    acc2,
    beat_scores,
    evaluate,
    local_tempo_within,
    reference_tempo,
    tempo_error_bpm,
)
from dancebench.studies.beats import markdown_table, summarize

REF = np.arange(0.0, 30.0, 0.5)  # 120 BPM for 30 s
CURVE = np.array([[0.0, 120.0], [30.0, 120.0]])


def test_perfect_and_shifted_beats():
    perfect = beat_scores(REF, REF)
    assert perfect["f_measure"] == pytest.approx(1.0)
    assert perfect["cmlt"] == pytest.approx(1.0) and perfect["amlt"] == pytest.approx(1.0)
    assert perfect["trim_s"] == 5.0
    offbeat = beat_scores(REF, REF + 0.25)  # anti-phase: no F, but AMLt accepts it
    assert offbeat["f_measure"] == 0.0 and offbeat["amlt"] >= 0.95  # first beat has no context
    within = beat_scores(REF, REF + 0.06)  # inside the 70 ms window
    assert within["f_measure"] == pytest.approx(1.0) and within["cemgil"] < 1.0


def test_trim_rule_for_short_clips():
    short = np.arange(0.0, 10.0, 0.5)
    assert beat_scores(short, short)["trim_s"] == 0.0
    missing_start = short[short >= 5.0]
    # untrimmed, the first half is counted missing: F = 2 * 10/20 * 1 / (10/20 + 1)
    assert beat_scores(short, missing_start)["f_measure"] == pytest.approx(2 / 3, abs=0.03)
    assert beat_scores(short, missing_start, trim_s=5.0)["f_measure"] == pytest.approx(1.0)
    with pytest.raises(InputError, match="fewer than two after the first 5 s"):
        beat_scores(np.array([1.0, 2.0]), np.array([1.0]), trim_s=5.0)


def test_empty_estimate_scores_zero():
    scores = beat_scores(REF, [])
    assert list(scores.values())[:4] == [0.0, 0.0, 0.0, 0.0]


def test_tempo_accuracies():
    assert acc1(120, 124.5) and not acc1(120, 125.5)
    assert acc2(120, 60.5) and acc2(120, 359) and acc2(120, 40.5) and not acc2(120, 90)
    assert not acc1(120, None) and not acc2(120, None)
    assert tempo_error_bpm(120, 118.0) == -2.0 and np.isnan(tempo_error_bpm(120, None))
    assert reference_tempo(np.array([[0, 100], [10, 100], [10.05, 140], [12, 140]])) == 100


def test_local_tempo_within():
    ramp = np.array([[0.0, 100.0], [10.0, 150.0]])
    assert local_tempo_within(ramp, ramp) == 1.0
    flat = np.array([[0.0, 125.0], [10.0, 125.0]])
    # within 4 % of 125 only where the ramp is in [120.2, 130.2]: about 20 % of the span
    assert local_tempo_within(ramp, flat) == pytest.approx(0.2, abs=0.03)
    assert local_tempo_within(ramp, np.zeros((0, 2))) == 0.0


def test_evaluate_orders_its_scores():
    scores = evaluate(REF, REF, CURVE, estimated_bpm=121.0, estimated_curve=CURVE)
    assert list(scores) == ["f_measure", "cmlt", "amlt", "cemgil", "trim_s", "reference_bpm",
                            "estimated_bpm", "tempo_error_bpm", "acc1", "acc2",
                            "local_tempo_within"]
    assert scores["acc1"] and scores["tempo_error_bpm"] == pytest.approx(1.0)
    missing = evaluate(REF, [], CURVE)
    assert np.isnan(missing["estimated_bpm"]) and not missing["acc2"]


def test_summary_table():
    rows = [dict(name="salsa@185", seed=0, tracker="dancebench", f_measure=1.0, acc1=True,
                 realtime_x=300.0),
            dict(name="salsa@120", seed=0, tracker="dancebench", f_measure=0.5, acc1=False,
                 realtime_x=100.0)]
    summary = summarize(rows)
    assert summary[0]["group"] == "sweep" and summary[0]["n"] == 2
    assert summary[0]["f_measure"] == 0.75 and summary[0]["realtime_x"] == 200.0
    assert "| sweep | dancebench | 2 | 0.750 |" in markdown_table(summary)


def test_invalid_input():
    with pytest.raises(InputError, match="strictly increasing"):
        beat_scores([1.0, 0.5, 2.0], REF)
    with pytest.raises(InputError, match="finite seconds"):
        beat_scores(REF, [np.nan])
    with pytest.raises(InputError, match="at least two needed"):
        beat_scores([1.0], REF)
    with pytest.raises(InputError, match="rows \\(time_s, bpm\\)"):
        reference_tempo(np.zeros(3))
    with pytest.raises(InputError, match="bpm > 0"):
        local_tempo_within(np.array([[0.0, -1.0]]), CURVE)
