"""Genre window metrics: accuracy at window centres, unknown, change-detection delay."""

import numpy as np
import pytest

from dancebench.errors import InputError
from dancebench.metrics.genre import (
    change_delays,
    evaluate,
    unknown_rate,
    window_accuracy,
)
from dancebench.studies.genre import measure

MIXED = [(0.0, 10.0, "salsa"), (10.0, 20.0, "belly"), (20.0, 30.0, "salsa")]
#: A held-out salsa take of the smoke bench (a classifier of one take, two music tracks).
MIN_MEASURED_ACCURACY = 0.9
#: Its waltz track (a 20 s smoke track): at least this share of windows rejected.
MIN_MEASURED_REJECTED = 0.5


def _windows(labels, *, length=3.0, hop=0.5):
    return [(i * hop, i * hop + length, g, {}) for i, g in enumerate(labels)]


def _truthful(reference, *, lag_s=0.0, length=3.0, hop=0.5, end=30.0):
    labels = []
    for i in range(int((end - length) / hop) + 1):
        centre = i * hop + length / 2 - lag_s
        labels.append(next((g for a, b, g in reference if a <= centre < b), reference[0][2]))
    return _windows(labels, length=length, hop=hop)


def test_perfect_windows():
    windows = _truthful(MIXED)
    assert window_accuracy(MIXED, windows) == 1.0
    assert np.allclose(change_delays(MIXED, windows), 0.0, atol=0.26)
    assert unknown_rate(windows) == 0.0


def test_late_detection_is_measured():
    windows = _truthful(MIXED, lag_s=1.5)
    delays = change_delays(MIXED, windows)
    assert delays.shape == (2,) and np.allclose(delays, 1.5, atol=0.26)
    assert window_accuracy(MIXED, windows) == pytest.approx(1 - 6 / 55, abs=0.02)


def test_unknown_reference_expects_unknown():
    reference = [(0.0, 10.0, "none")]
    rejected = _windows(["unknown"] * 15)
    accepted = _windows(["salsa"] * 15)
    assert window_accuracy(reference, rejected, known_genres={"salsa", "belly"}) == 1.0
    assert window_accuracy(reference, accepted, known_genres={"salsa", "belly"}) == 0.0
    assert unknown_rate(rejected) == 1.0


def test_never_detected_change_is_infinite():
    windows = _windows(["salsa"] * 55)
    delays = change_delays(MIXED, windows)
    assert np.isinf(delays[0]) and delays[1] == pytest.approx(0.0, abs=0.26)


def test_evaluate_keys_and_degenerate_input():
    scores = evaluate(MIXED, _truthful(MIXED))
    assert list(scores) == ["window_accuracy", "unknown_rate", "n_windows", "n_changes",
                            "max_change_delay_s"]
    single = evaluate([(0.0, 30.0, "salsa")], _truthful([(0.0, 30.0, "salsa")]))
    assert single["n_changes"] == 0 and np.isnan(single["max_change_delay_s"])
    with pytest.raises(InputError, match="none given"):
        window_accuracy(MIXED, [])
    with pytest.raises(InputError, match="end_s > start_s"):
        window_accuracy([(5.0, 5.0, "salsa")], _truthful(MIXED))


@pytest.mark.smoke
def test_measure_trains_like_the_bench_and_scores_held_out_tracks():
    # the smoke preset's two music tracks per genre (music=None)
    rows = measure(train_seeds=(0,), test_offsets=(10,), bench="smoke",
                   tests=(("salsa-test", {}), ("unknown", {"style": "waltz"})),
                   options={"n_iter": 5})
    assert [(r["name"], r["train_seed"], r["seed"]) for r in rows] == [
        ("salsa-test", 0, 10), ("unknown:waltz", 0, 10)]
    salsa, waltz = rows
    assert salsa["window_accuracy"] >= MIN_MEASURED_ACCURACY
    # music of neither genre expects "unknown": right windows are the rejected ones
    assert waltz["window_accuracy"] == waltz["unknown_rate"] >= MIN_MEASURED_REJECTED
    assert all(r["realtime_x"] > 0 for r in rows)
    with pytest.raises(InputError, match="offset of 0 scores the training seed"):
        measure(train_seeds=(0,), test_offsets=(0,), bench="smoke")
