import numpy as np
import pytest

from synth_data.errors import InputError
from synth_data.music import GENRES, render
from synth_data.tempo import beat_times, phase_to_time, tempo_curve, time_to_phase, validate_tempo

SR = 16000
#: A truth beat counts as heard when an audio onset lies this close (s); librosa's onset
#: peaks lag the attack by about one hop (8 ms here) plus the humanised timing (<= 6 ms sd).
ONSET_TOLERANCE_S = 0.05
#: Fraction of truth beats that must coincide with an onset.
MIN_BEAT_RECALL = 0.95


@pytest.mark.parametrize("genre", sorted(GENRES))
def test_truth_beats_coincide_with_audio_onsets(genre):
    import librosa

    bpm = GENRES[genre]["bpm"]
    audio, beats = render(genre, tempo_curve("constant", bpm, 6.0), duration_s=6.0,
                          first_beat_s=0.3, rng=11)
    assert audio.shape == (6 * SR,) and np.abs(audio).max() <= 1.0
    onsets = librosa.onset.onset_detect(y=audio.astype(np.float32), sr=SR, hop_length=128,
                                        units="time")
    gaps = np.abs(beats[:, 0][:, None] - onsets[None, :]).min(axis=1)
    assert np.mean(gaps < ONSET_TOLERANCE_S) >= MIN_BEAT_RECALL


def test_beats_follow_a_slowing_then_speeding_curve():
    curve = tempo_curve("slow-fast", 185.0, 12.0)
    audio, beats = render("salsa", curve, duration_s=12.0, rng=0)
    period = np.diff(beats[:, 0])
    slowest, fastest = 60 / 185.0 / 0.75, 60 / 185.0 / 1.25
    assert period.max() == pytest.approx(slowest, rel=1e-6)
    assert period.min() == pytest.approx(fastest, rel=1e-6)
    assert np.argmax(period) < np.argmin(period)
    np.testing.assert_array_equal(beats[:4, 1], [1, 2, 3, 4])


def test_waltz_bars_have_three_beats():
    _, beats = render("waltz", tempo_curve("constant", 90, 4.0), duration_s=4.0, rng=0)
    np.testing.assert_array_equal(beats[:6, 1], [1, 2, 3, 1, 2, 3])


def test_same_seed_same_audio_other_seed_differs():
    curve = tempo_curve("constant", 134.0, 2.0)
    a, _ = render("belly", curve, duration_s=2.0, rng=4)
    b, _ = render("belly", curve, duration_s=2.0, rng=4)
    c, _ = render("belly", curve, duration_s=2.0, rng=5)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.05


def test_constant_tempo_beats_are_evenly_spaced():
    beats = beat_times(tempo_curve("constant", 120.0, 10.0), duration_s=10.0, first_beat_s=0.25)
    np.testing.assert_allclose(beats[:, 0], 0.25 + 0.5 * np.arange(20), atol=1e-12)
    np.testing.assert_array_equal(beats[:5, 1], [1, 2, 3, 4, 1])


def test_ramp_beat_count_is_the_integral_of_the_tempo():
    # 60 -> 180 BPM over 60 s: 120 BPM on average, so 120 beats
    curve = tempo_curve("ramp", 60.0, 60.0, end_bpm=180.0)
    assert time_to_phase(curve, [60.0])[0] == pytest.approx(120.0, abs=1e-9)
    assert len(beat_times(curve, duration_s=60.0 + 1e-9)) == 121
    t = np.linspace(-1.0, 70.0, 101)
    np.testing.assert_allclose(phase_to_time(curve, time_to_phase(curve, t)), t, atol=1e-9)


def test_a_tempo_step_between_sections_is_allowed():
    curve = validate_tempo([[0, 100], [5, 100], [5, 200], [10, 200]])
    assert time_to_phase(curve, [7.0])[0] == pytest.approx(5 * 100 / 60 + 2 * 200 / 60)


@pytest.mark.parametrize("bpm", [30.0, 400.0])
def test_tempo_outside_the_supported_range_is_rejected_with_the_limits(bpm):
    with pytest.raises(InputError, match="outside the supported 40-300 BPM"):
        tempo_curve("constant", bpm, 10.0)


def test_bad_tempo_curves_and_genres_are_rejected():
    with pytest.raises(InputError, match="non-decreasing"):
        validate_tempo([[1.0, 120.0], [0.0, 120.0]])
    with pytest.raises(InputError, match=r"rows of \(time_s, bpm\)"):
        validate_tempo([[1.0, 2.0, 3.0]])
    with pytest.raises(InputError, match="unknown tempo curve kind 'wobble'"):
        tempo_curve("wobble", 120.0, 10.0)
    with pytest.raises(InputError, match="needs end_bpm"):
        tempo_curve("ramp", 120.0, 10.0)
    with pytest.raises(InputError, match="unknown music genre 'polka'; known: belly"):
        render("polka", tempo_curve("constant", 120.0, 1.0), duration_s=1.0)
    with pytest.raises(InputError, match="first beat"):
        beat_times(tempo_curve("constant", 120.0, 1.0), duration_s=1.0, first_beat_s=2.0)


def test_more_bad_tempo_and_music_settings_are_rejected():
    with pytest.raises(InputError, match=r"slow-fast depth must be in \(0, 1\), got 1.5"):
        tempo_curve("slow-fast", 120.0, 10.0, depth=1.5)
    with pytest.raises(InputError, match="duration must be > 0 s, got 0"):
        tempo_curve("constant", 120.0, 0)
    with pytest.raises(InputError, match="non-finite"):
        validate_tempo([[0.0, np.nan]])
    with pytest.raises(InputError, match="beats_per_bar must be a positive integer, got 2.5"):
        beat_times(tempo_curve("constant", 120.0, 1.0), duration_s=1.0, beats_per_bar=2.5)
    with pytest.raises(InputError, match="sample_rate >= 8000 Hz, got 1.0 s at 100 Hz"):
        render("rock", tempo_curve("constant", 120.0, 1.0), duration_s=1.0, sample_rate=100)
