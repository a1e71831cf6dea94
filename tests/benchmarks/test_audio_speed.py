"""Speed of the audio analysis on 20 s of synthetic salsa (setup outside the timed call).

Targets (issue 5): tempo and beats faster than 200x real time, genre classification
faster than 100x, on one core; librosa's beat tracker beside for comparison. Real-time
factor = 20 s / the mean time reported by pytest-benchmark.
"""

import numpy as np
import pytest

from dancebench.audio import analyze
from dancebench.audio.genre import GenreClassifier
from dancebench.plugins.beats import librosa_beats
from synth_data import music
from synth_data.tempo import tempo_curve

SECONDS = 20.0


@pytest.fixture(scope="module")
def salsa():
    return music.render("salsa", tempo_curve("constant", 185.0, SECONDS), duration_s=SECONDS,
                        rng=0)[0].astype(np.float32)


@pytest.mark.benchmark(group="audio-rhythm")
def test_tempo_and_beats(benchmark, salsa):
    result = benchmark(analyze, salsa, 16000)
    assert result.tempo_bpm is not None


@pytest.mark.benchmark(group="audio-rhythm")
def test_librosa_beat_track(benchmark, salsa):
    librosa_beats(salsa, 16000)  # numba compilation outside the timing
    times, _, _ = benchmark(librosa_beats, salsa, 16000)
    assert len(times) > 0


@pytest.mark.benchmark(group="audio-genre")
def test_genre_windows(benchmark, salsa):
    belly = music.render("belly", tempo_curve("constant", 134.0, SECONDS), duration_s=SECONDS,
                         rng=1)[0]
    classifier = GenreClassifier(n_iter=5).fit([salsa, belly], ["salsa", "belly"])
    windows = benchmark(classifier.predict_windows, salsa, 16000)
    assert len(windows) > 0
