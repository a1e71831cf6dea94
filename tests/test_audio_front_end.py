"""The band-balanced onset envelope and the passage-by-passage presence test."""

import numpy as np

from dancebench.audio.beats import beat_presence, local_presence
from dancebench.audio.onsets import spectral_flux

SR = 16000


def _burst(audio, at_s, freq_hz, gain, length_s=0.05):
    """Add a decaying sine burst to ``audio`` in place."""
    t = np.arange(int(length_s * SR)) / SR
    i = int(at_s * SR)
    audio[i:i + len(t)] += gain * np.sin(2 * np.pi * freq_hz * t) * np.exp(-t / 0.01)


def _peak_near(envelope, frame_rate, at_s, reach_s=0.03):
    k = int(round(at_s * frame_rate))
    reach = int(round(reach_s * frame_rate))
    return envelope[max(k - reach, 0):k + reach + 1].max()


def test_balanced_bands_weigh_a_quiet_high_onset_like_a_loud_low_one():
    audio = np.zeros(2 * SR, dtype=np.float32)
    _burst(audio, 0.5, 80.0, 1.0)     # a loud bass note
    _burst(audio, 1.2, 5000.0, 0.05)  # a quiet hi-hat-like burst
    plain, rate = spectral_flux(audio, SR)
    balanced, _ = spectral_flux(audio, SR, n_groups=2)
    ratio_plain = _peak_near(plain, rate, 1.2) / _peak_near(plain, rate, 0.5)
    ratio_balanced = _peak_near(balanced, rate, 1.2) / _peak_near(balanced, rate, 0.5)
    assert ratio_plain < 0.2
    assert 0.5 < ratio_balanced <= 1.0 / 0.5


def test_balanced_envelope_is_normalised_and_silence_is_zero():
    audio = np.zeros(SR, dtype=np.float32)
    envelope, _ = spectral_flux(audio, SR, n_groups=2)
    assert not envelope.any()
    _burst(audio, 0.3, 200.0, 0.5)
    envelope, _ = spectral_flux(audio, SR, n_groups=2)
    assert envelope.max() == 1.0 and envelope.min() >= 0.0


def _pulse_envelope(onsets_s, strengths, duration_s, frame_rate=125.0):
    envelope = np.zeros(int(duration_s * frame_rate))
    for t, s in zip(onsets_s, strengths, strict=True):
        envelope[int(round(t * frame_rate))] = s
    return envelope, frame_rate


def test_local_presence_forgives_a_quiet_passage_but_not_silent_off_beats():
    beats = np.arange(0.5, 20.0, 0.5)
    strengths = np.where((beats > 8) & (beats < 11), 0.05, 1.0)  # a soft passage
    envelope, rate = _pulse_envelope(beats, strengths, 21.0)
    assert beat_presence(envelope, rate, beats) < 0.18
    assert local_presence(envelope, rate, beats, 3.0) > 0.9
    doubled = np.arange(0.5, 20.0, 0.25)  # twice the tempo: every other pulse meets nothing
    assert local_presence(envelope, rate, doubled, 3.0) < 0.1
    assert local_presence(envelope, rate, beats[:1], 3.0) == 0.0
