import numpy as np
import pytest
from motion_fixtures import default_body, make_take

from dancebench.errors import InputError
from dancebench.motion.timing import figure_timing

#: Detected beats are jittered by this much (s), about what a beat tracker does.
BEAT_JITTER_S = 0.01
#: Tempo target of the issue: within 2 %.
TEMPO_TOL = 0.02


def test_beats_and_tempo_of_each_figure():
    _, segments, beats = make_take(default_body(), n_reps=5)
    noisy = beats + np.random.default_rng(0).normal(0, BEAT_JITTER_S, len(beats))
    timing = figure_timing(noisy, segments, 30.0)
    assert timing["salsa_basic"].beats == 8 and timing["belly_hips"].beats == 3
    assert timing["salsa_basic"].beat_counts == (8,) * 5
    assert abs(timing["salsa_basic"].bpm / 185.0 - 1) < TEMPO_TOL
    assert abs(timing["belly_hips"].bpm / 134.0 - 1) < TEMPO_TOL


def test_a_missed_beat_does_not_change_the_length():
    _, segments, beats = make_take(default_body(), figures=("salsa_basic",), n_reps=5)
    timing = figure_timing(np.delete(beats, 10), segments, 30.0)
    assert timing["salsa_basic"].beats == 8
    assert sorted(timing["salsa_basic"].beat_counts) == [7, 8, 8, 8, 8]


def test_timing_errors_name_the_problem():
    with pytest.raises(InputError, match="seg.csv: need at least 2 increasing beat times"):
        figure_timing([1.0], [("a", "salsa", 0, 30)], 30.0, source="seg.csv")
    with pytest.raises(InputError, match="fewer than 2 detected beats inside every repetition"):
        figure_timing([0.0, 10.0, 20.0], [("a", "salsa", 30, 60)], 30.0)


@pytest.mark.parametrize("n_beats", [2, 3, 4, 6, 8, 12, 16])
def test_any_figure_length_of_the_family_is_counted(n_beats):
    # Repetitions of n beats at 60-200 BPM, the beats jittered as a tracker leaves them.
    rng = np.random.default_rng(n_beats)
    for bpm in (60.0, 120.0, 200.0):
        period, fps = 60.0 / bpm, 30.0
        beats = 0.4 + period * np.arange(6 * n_beats + 1)
        starts = np.round(beats[::n_beats] * fps).astype(int)
        segments = [("f", "g", a, b) for a, b in zip(starts[:-1], starts[1:], strict=True)]
        timing = figure_timing(beats + rng.normal(0, BEAT_JITTER_S, len(beats)), segments, fps)
        assert timing["f"].beats == n_beats, bpm
        assert abs(timing["f"].bpm / bpm - 1) < TEMPO_TOL
