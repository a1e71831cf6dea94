"""Known-answer tests of the rhythm analysis: click trains at known tempi, a ramp, bad input."""

import mir_eval
import numpy as np
import pytest

from dancebench.audio import NOISE_Z, analyze
from dancebench.audio.beats import beat_presence, beat_tempo_curve, track_beats
from dancebench.audio.harmony import bass_chroma, chord_novelty, harmonic_period
from dancebench.audio.onsets import spectral_flux, validate_samples
from dancebench.audio.pulse import pulse_evidence
from dancebench.audio.tempo import (
    parabolic_offset,
    periodicity,
    tempo_curves,
    tempo_grid,
)
from dancebench.errors import InputError
from dancebench.plugins.beats import librosa_beats

SR = 16000
#: A click train's global tempo must be within this relative error.
TEMPO_TOL = 0.02
#: Detected beats within mir_eval's +-70 ms window: at least this F-measure.
MIN_F = 0.95
#: The spectral-flux peak precedes a click by about 12 ms (documented latency).
ONSET_LATENCY_S = 0.02


def click_train(bpm_at, duration_s, *, seed=0, noise=0.01, accent_every=0):
    """Noise-burst clicks at a tempo given as a function of time; returns (audio, beats)."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * SR)
    audio = noise * rng.standard_normal(n)
    beats, t = [], 0.25
    while t < duration_s - 0.1:
        beats.append(t)
        t += 60.0 / bpm_at(t)
    length = int(0.03 * SR)
    burst = rng.standard_normal(length) * np.exp(-np.arange(length) / (0.005 * SR))
    for k, b in enumerate(beats):
        i = int(round(b * SR))
        gain = 1.0 if accent_every and k % accent_every == 0 else 0.6
        audio[i:i + length] += gain * burst[:n - i]
    return audio.astype(np.float32), np.array(beats)


@pytest.mark.parametrize("bpm", [52, 60, 120, 185, 200, 215, 240])
def test_click_train_tempo_and_beats(bpm):
    audio, beats = click_train(lambda t: bpm, 12.0)
    result = analyze(audio, SR)
    assert result.reason is None
    assert abs(result.tempo_bpm / bpm - 1) < TEMPO_TOL
    assert mir_eval.beat.f_measure(beats, result.beats) >= MIN_F
    assert np.all(np.abs(result.tempo_curve[:, 1] / bpm - 1) < 0.04)


def test_the_tempo_range_is_a_setting():
    # 225 BPM is past the old 60-200 default; a narrower range can still be asked for
    audio, _ = click_train(lambda t: 225, 12.0)
    assert abs(analyze(audio, SR).tempo_bpm / 225 - 1) < TEMPO_TOL
    narrow = analyze(audio, SR, bpm_min=60.0, bpm_max=200.0).tempo_bpm
    assert 60.0 * (1 - TEMPO_TOL) <= narrow <= 200.0 * (1 + TEMPO_TOL)


def test_accented_half_tempo_is_not_preferred():
    # accents every other beat make the half tempo periodic too; the beat is still sounded
    audio, beats = click_train(lambda t: 185, 12.0, accent_every=2)
    assert abs(analyze(audio, SR).tempo_bpm / 185 - 1) < TEMPO_TOL


def test_a_long_maqsum_is_not_followed_at_a_one_lag_subharmonic():
    # 30 s of belly music (seed 0) once locked the free path at 2/5 of its 134.5 BPM beat
    from synth_data.scenarios import get, get_preset

    preset = get_preset("default").replace(duration_s=30.0)
    scenario_seq, _ = np.random.SeedSequence(0).spawn(2)
    take = get("belly-train").factory(preset, np.random.default_rng(scenario_seq))
    result = analyze(take.audio, take.sample_rate)
    assert result.reason is None
    assert abs(result.tempo_bpm / take.config["bpm"] - 1) < TEMPO_TOL


def test_each_part_of_a_mixed_track_finds_its_own_level():
    # 60 s salsa-belly-salsa (seed 5): x2 of the path is needed in the salsa parts only;
    # tracked at half tempo throughout with the old 60-200 BPM range (a strict xfail then)
    from synth_data.scenarios import get, get_preset

    preset = get_preset("default").replace(duration_s=60.0)
    scenario_seq, _ = np.random.SeedSequence(5).spawn(2)
    track = get("mixed").factory(preset, np.random.default_rng(scenario_seq))
    result = analyze(track.audio, track.sample_rate)
    assert mir_eval.beat.f_measure(track.beats[:, 0], result.beats) >= MIN_F


def test_ramp_stays_locked():
    ramp = lambda t: 100 + 4.0 * t  # noqa: E731 -- 100 to 148 BPM over 12 s
    audio, beats = click_train(ramp, 12.0)
    result = analyze(audio, SR)
    assert mir_eval.beat.f_measure(beats, result.beats) >= 0.9
    err = np.abs(result.tempo_curve[:, 1] / ramp(result.tempo_curve[:, 0]) - 1)
    assert np.mean(err < 0.04) >= 0.9


def test_onset_peaks_at_clicks():
    audio, beats = click_train(lambda t: 120, 4.0)
    env, rate = spectral_flux(audio, SR)
    assert rate == SR / 128
    assert env.max() == pytest.approx(1.0) and env.min() >= 0.0
    for b in beats:
        window = (np.arange(len(env)) / rate > b - 0.1) & (np.arange(len(env)) / rate < b + 0.1)
        peak = np.flatnonzero(window)[np.argmax(env[window])] / rate
        assert abs(peak - b) < ONSET_LATENCY_S


def test_periodicity_peaks_at_the_pulse_period():
    rate = 100.0
    frames = np.arange(1000)
    env = np.exp(-0.5 * (((frames + 25) % 50 - 25) / 2.0) ** 2)  # 120 BPM pulses at 100 Hz
    bpm = tempo_grid(60, 200)
    score = periodicity(env, rate, bpm)
    assert abs(bpm[np.argmax(score)] / 120 - 1) < 0.01 or abs(bpm[np.argmax(score)] / 60 - 1) < 0.01
    assert score[np.argmin(np.abs(bpm - 120))] > 0.9
    assert score[np.argmin(np.abs(bpm - 160))] < 0.3


def test_tempo_grid_and_parabolic_offset():
    grid = tempo_grid(60, 200, step=0.01)
    assert grid[0] == pytest.approx(60) and grid[-1] == pytest.approx(200)
    assert np.allclose(grid[1:] / grid[:-1], grid[1] / grid[0])
    values = -(np.arange(5) - 2.3) ** 2
    assert parabolic_offset(values, 2) == pytest.approx(0.3)
    assert parabolic_offset(values, 0) == 0.0
    assert parabolic_offset(np.arange(5.0), 2) == 0.0  # not a peak
    with pytest.raises(InputError, match="bpm_min < bpm_max"):
        tempo_grid(200, 60)


def test_tempo_curves_offer_octave_levels():
    audio, _ = click_train(lambda t: 120, 10.0)
    env, rate = spectral_flux(audio, SR)
    candidates = tempo_curves(env, rate)
    assert 1.0 in candidates and len(candidates) >= 3
    medians = {m: np.median(c[:, 1]) for m, (c, _, _) in candidates.items()}
    assert any(abs(v / 120 - 1) < 0.02 for v in medians.values())


def test_beat_helpers():
    beats = np.arange(0.0, 10.0, 0.5)
    curve = beat_tempo_curve(beats)
    assert curve.shape == (len(beats) - 1, 2)
    assert np.allclose(curve[:, 1], 120.0)
    env = np.zeros(1250)
    env[np.round(beats * 125).astype(int)] = 1.0
    assert beat_presence(env, 125.0, beats) == pytest.approx(1.0)
    assert beat_presence(env, 125.0, beats + 0.25) == 0.0
    assert beat_presence(env, 125.0, beats[:1]) == 0.0
    tracked = track_beats(env, 125.0, np.array([[0.0, 120.0], [10.0, 120.0]]))
    assert np.allclose(tracked, beats, atol=0.01)


def test_same_input_same_output():
    audio, _ = click_train(lambda t: 134, 8.0, seed=3)
    a, b = analyze(audio, SR), analyze(audio, SR)
    assert np.array_equal(a.beats, b.beats) and a.tempo_bpm == b.tempo_bpm
    assert np.array_equal(a.envelope, b.envelope)


def test_librosa_side_by_side():
    audio, beats = click_train(lambda t: 185, 10.0)
    times, bpm, seconds = librosa_beats(audio, SR)
    assert bpm is not None and seconds >= 0 and len(times) > 0


def test_silence_noise_and_short_clip_report_no_beat():
    rng = np.random.default_rng(1)
    silent = analyze(np.zeros(SR * 5, dtype=np.float32), SR)
    assert silent.tempo_bpm is None and "silent" in silent.reason and len(silent.beats) == 0
    noisy = analyze(0.3 * rng.standard_normal(SR * 8).astype(np.float32), SR)
    assert noisy.tempo_bpm is None and "no periodicity" in noisy.reason
    tone = analyze(0.3 * np.sin(2 * np.pi * 440 * np.arange(SR * 6) / SR), SR)
    assert tone.tempo_bpm is None and "no periodicity" in tone.reason
    short = analyze(click_train(lambda t: 120, 0.5)[0], SR)
    assert short.tempo_bpm is None and "shorter than two beats" in short.reason
    assert short.tempo_curve.shape == (0, 2)


def test_bad_arrays_raise_clear_errors():
    audio, _ = click_train(lambda t: 120, 3.0)
    bad = audio.copy()
    bad[100] = np.nan
    with pytest.raises(InputError, match="1 NaN or infinite samples"):
        analyze(bad, SR)
    with pytest.raises(InputError, match="mono samples of shape"):
        analyze(np.stack([audio, audio]), SR)
    with pytest.raises(InputError, match="positive integer"):
        analyze(audio, 0)
    with pytest.raises(InputError, match="shorter than one STFT window"):
        spectral_flux(audio[:100], SR)
    with pytest.raises(InputError, match="mono samples"):
        validate_samples(np.zeros((2, 2)))


def test_banded_viterbi_matches_brute_force():
    from dancebench.audio.tempo import _viterbi

    rng = np.random.default_rng(0)
    score = rng.random((12, 40))
    octaves = np.log2(tempo_grid(60, 200, step=0.03))[:40]
    step = np.abs(octaves[:, None] - octaves[None, :])
    jump = np.where(step <= 0.1, 50.0 * step ** 2, 0.8)
    total, back = score[0].copy(), np.zeros(score.shape, dtype=int)
    for w in range(1, len(score)):
        cand = total[:, None] - jump
        back[w] = np.argmax(cand, axis=0)
        total = cand[back[w], np.arange(40)] + score[w]
    path = [int(np.argmax(total))]
    for w in range(len(score) - 1, 0, -1):
        path.insert(0, back[w, path[0]])
    assert list(_viterbi(score, octaves, 50.0, 0.1, 0.8)) == path


def test_level_follows_a_change_of_music():
    # salsa at 185 BPM then a maqsum at 134: one octave of the path cannot serve both
    from synth_data import music
    from synth_data.tempo import tempo_curve

    parts = [music.render(g, tempo_curve("constant", bpm, 7.0), duration_s=7.0, rng=seed)
             for g, bpm, seed in (("salsa", 185.0, 0), ("belly", 134.0, 1))]
    audio = np.concatenate([a for a, _ in parts])
    beats = np.concatenate([parts[0][1][:, 0], parts[1][1][:, 0] + 7.0])
    result = analyze(audio, SR)
    assert mir_eval.beat.f_measure(beats, result.beats) >= 0.9
    truth = np.where(result.window_curve[:, 0] < 7.0, 185.0, 134.0)
    assert np.mean(np.abs(result.window_curve[:, 1] / truth - 1) < 0.04) >= 0.75


def _family(genre, bpm, style, seconds=15.0, seed=0):
    """Music of the world's family at a constant tempo: (audio, true beat times).

    ``seed`` is anything :func:`numpy.random.default_rng` accepts.
    """
    from synth_data import music
    from synth_data.tempo import tempo_curve

    audio, beats = music.render(genre, tempo_curve("constant", float(bpm), seconds),
                                duration_s=seconds, rng=seed, style=style)
    return audio, beats[:, 0]


@pytest.mark.parametrize(("genre", "bpm", "style"), [
    ("belly", 100, {"meter": "6/8"}),            # a compound pulse: dotted quarters
    ("waltz", 60, None),                         # 3/4 at the slow end of the range
    ("jazz", 160, {"swing": 0.33}),              # triplet swing: off-beats at 2/3
    ("salsa", 185, {"chord_every": 2}),          # chords every 2 beats: not half notes
    ("salsa", 150, {"chord_every": 8}),          # chords every 8 beats: not eighths
    ("salsa", 170, {"meter": "6/8", "chord_every": 8}),
    ("rock", 140, {"chord_every": 8}),
])
def test_the_music_family_is_tracked_at_its_beat(genre, bpm, style):
    # the beat, not a level set by how often chords change (a rule that assumed a chord
    # every 4 beats tracked the last three at half their tempo)
    audio, beats = _family(genre, bpm, style)
    result = analyze(audio, SR)
    assert abs(result.tempo_bpm / bpm - 1) < TEMPO_TOL
    assert mir_eval.beat.f_measure(beats, result.beats) >= MIN_F
    assert result.confidence >= NOISE_Z and result.presence > 0


@pytest.mark.xfail(strict=True, reason="known limitation: rock at 60 BPM sounds every eighth "
                   "as evenly as its beats (hi-hats and an eighth-note bass) and is counted "
                   "in eighths; only a rule assuming chords change every 4 beats told them "
                   "apart")
def test_rock_at_60_bpm_is_counted_in_its_beats():
    audio, _ = _family("rock", 60, None, seconds=20.0, seed=[0, 60, 4])  # world_tracks sweep
    assert abs(analyze(audio, SR).tempo_bpm / 60 - 1) < TEMPO_TOL


def test_pulse_evidence_separates_a_pulse_from_noise():
    rng = np.random.default_rng(3)
    for noise in (rng.standard_normal(SR * 10), np.cumsum(rng.standard_normal(SR * 10))):
        envelope, rate = spectral_flux(0.3 * noise / np.abs(noise).max(), SR)
        assert pulse_evidence(envelope, rate) < NOISE_Z
    clicks, _ = click_train(lambda t: 120, 6.0)
    envelope, rate = spectral_flux(clicks, SR)
    assert pulse_evidence(envelope, rate) > 2 * NOISE_Z
    assert pulse_evidence(envelope, rate) == pulse_evidence(envelope, rate)  # fixed seed
    assert pulse_evidence(np.ones(500), rate) == 0.0  # no variation, no evidence
    with pytest.raises(InputError, match="shorter than a beat"):
        pulse_evidence(envelope, rate, block_s=0.5)


def test_onsets_without_a_steady_pulse_are_no_beat():
    # clicks at random (Poisson) times, 3 a second: onsets, but no beat to find
    rng = np.random.default_rng(0)
    audio = 0.01 * rng.standard_normal(10 * SR)
    burst = rng.standard_normal(480) * np.exp(-np.arange(480) / 80)
    for t in np.cumsum(rng.exponential(1 / 3.0, 40)):
        i = int(t * SR)
        if i < len(audio):
            audio[i:i + 480] += rng.uniform(0.3, 1.0) * burst[:len(audio) - i]
    result = analyze(audio, SR)
    assert result.tempo_bpm is None and result.confidence < NOISE_Z


def test_noise_result_says_how_far_from_a_pulse():
    noisy = analyze(0.3 * np.random.default_rng(5).standard_normal(SR * 8), SR)
    assert noisy.tempo_bpm is None and noisy.confidence < NOISE_Z
    assert f"< {NOISE_Z:g} standard deviations" in noisy.reason
    assert noisy.presence == 0.0 and noisy.harmonic_period is None


def _chord_track(bar_s, n_bars, *, roots=(0, 5, 7, 5), drone=False):
    """Bass notes (110 Hz = A2 times a root in semitones) changing every bar, or a drone."""
    t = np.arange(int(bar_s * n_bars * SR)) / SR
    bar = np.minimum((t // bar_s).astype(int), n_bars - 1)
    semitones = np.zeros(n_bars) if drone else np.resize(roots, n_bars)
    return 0.5 * np.sin(2 * np.pi * np.cumsum(110.0 * 2.0 ** (semitones[bar] / 12)) / SR)


def test_bass_chroma_names_the_pitch_class():
    t = np.arange(SR) / SR
    chroma, rate = bass_chroma(np.sin(2 * np.pi * 110.0 * t), SR)  # A2
    assert rate == pytest.approx(SR / 4 / 256)
    assert np.argmax(chroma.sum(axis=0)) == 0  # pitch class 0 is A
    assert np.argmax(bass_chroma(np.sin(2 * np.pi * 146.83 * t), SR)[0].sum(axis=0)) == 5  # D


def test_harmonic_period_counts_the_beats_per_chord():
    # chords every 2 s: beats every 0.5 s see a change every 4, eighths every 8
    audio = _chord_track(2.0, 12)
    beats = np.arange(0.0, 24.0, 0.5)
    chroma = bass_chroma(audio, SR)
    assert harmonic_period(chord_novelty(*chroma, beats)) == 4
    assert harmonic_period(chord_novelty(*chroma, np.arange(0.0, 24.0, 0.25))) == 8
    # no chord change (a drone): no evidence
    assert harmonic_period(chord_novelty(*bass_chroma(_chord_track(2.0, 12, drone=True), SR),
                                         beats)) is None
    # fewer beats than two cycles of any period: no evidence
    assert harmonic_period(chord_novelty(*chroma, beats[:10])) is None


def test_analysis_json_carries_the_confidence(tmp_path):
    import json

    import soundfile as sf

    from dancebench.audio.outputs import analyze_file

    audio, _ = click_train(lambda t: 120, 6.0)
    sf.write(tmp_path / "clicks.wav", audio, SR)
    result = analyze_file(tmp_path / "clicks.wav", tmp_path / "out")
    meta = json.loads((tmp_path / "out" / "analysis.json").read_text())
    assert meta["confidence"] == pytest.approx(result.confidence) and meta["noise_z"] == NOISE_Z
    assert meta["confidence"] > NOISE_Z and 0 < meta["presence"] <= 1
    assert "harmonic_period" in meta
