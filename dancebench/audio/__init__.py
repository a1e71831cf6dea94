"""Audio analysis: onsets, tempo, beats (Alonso et al. 2004) and genre (MFCC + HMM).

The audio half of Ofli et al. (ICASSP 2008). Modules:

- :mod:`~dancebench.audio.onsets` -- spectral energy flux onset envelope;
- :mod:`~dancebench.audio.tempo` -- autocorrelation periodicity, global tempo with an
  octave-error remedy, local tempo curve;
- :mod:`~dancebench.audio.beats` -- pulse-train phase and tempo-following beats, and
  librosa's tracker for comparison;
- :mod:`~dancebench.audio.harmony` -- chord changes in the bass, a cue to the metrical
  level;
- :mod:`~dancebench.audio.genre` -- 39-D MFCC features and the per-genre HMM classifier.

The entry point is :func:`analyze`, which runs the three rhythm stages on samples at
16 kHz mono (:func:`dancebench.io.load_audio` reads and resamples files) and returns an
:class:`AudioAnalysis`. Silence, noise and clips too short to hold two beats give an
explicit "no beat found" result (``tempo_bpm is None``, ``reason`` says why); bad
arrays raise :class:`~dancebench.errors.InputError`. "No beat" means: shorter than two
beats at ``bpm_min``; a silent envelope; fewer strong onset frames (at least 0.2 of the
largest) than ``MIN_ONSET_RATE`` (1) per second of audio; or a best tempo path whose
mean comb score is below ``MIN_SCORE`` (0.3; white and pink noise score 0.1-0.18, this
project's music 0.4-0.95).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dancebench.audio.beats import beat_tempo_curve, choose_level, librosa_beats
from dancebench.audio.harmony import bass_chroma
from dancebench.audio.onsets import spectral_flux, validate_samples
from dancebench.audio.tempo import global_tempo, tempo_curves
from dancebench.errors import InputError

SAMPLE_RATE = 16000
MIN_SCORE = 0.3
MIN_ONSET_RATE = 1.0


@dataclass
class AudioAnalysis:
    """Rhythm of one clip.

    Attributes
    ----------
    envelope : np.ndarray [shape=(K,)]
        Spectral-flux onset envelope in [0, 1].
    frame_rate : float
        Envelope frames per second.
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds (empty when no beat is found).
    tempo_bpm : float or None
        Global tempo in BPM, ``None`` when no beat is found.
    tempo_curve : np.ndarray [shape=(W, 2)]
        Local tempo rows ``(time_s, bpm)`` from the beats (the median of three
        inter-beat intervals, at interval midpoints; no rows when no beat is found).
    window_curve : np.ndarray [shape=(V, 2)]
        The autocorrelation tempo path ``(time_s, bpm)`` at the window centres, at the
        metrical level chosen for each stretch of music, that the beats followed.
    duration_s : float
        Length of the clip in seconds.
    seconds : float
        Wall-clock time of the analysis (onsets, tempo and beats).
    reason : str or None
        Why no beat was found, else ``None``.
    librosa : dict or None
        With ``compare=True``: ``beats``, ``tempo_bpm`` and ``seconds`` of
        :func:`~dancebench.audio.beats.librosa_beats` on the same samples.
    """

    envelope: np.ndarray
    frame_rate: float
    beats: np.ndarray
    tempo_bpm: float | None
    tempo_curve: np.ndarray
    window_curve: np.ndarray
    duration_s: float
    seconds: float
    reason: str | None = None
    librosa: dict | None = None


def analyze(samples, sr, *, bpm_min=60.0, bpm_max=200.0, compare=False, onset_options=None,
            tempo_options=None, beat_options=None):
    """Onset envelope, global and local tempo and beats of a mono clip.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono samples, finite; any rate, though the defaults are tuned for 16 kHz.
    sr : int
        Sample rate in Hz.
    bpm_min, bpm_max : float
        Tempo range in BPM.
    compare : bool
        Also run librosa's beat tracker on the same samples.
    onset_options, tempo_options, beat_options : dict or None
        Keyword options of :func:`~dancebench.audio.onsets.spectral_flux`,
        :func:`~dancebench.audio.tempo.tempo_curves` and
        :func:`~dancebench.audio.beats.choose_level` (and through it
        :func:`~dancebench.audio.beats.track_beats`).

    Returns
    -------
    AudioAnalysis
        The result; ``tempo_bpm is None`` and ``reason`` is set when no beat is found.

    Raises
    ------
    InputError
        If ``samples`` is not a finite 1-D array, is shorter than one STFT window, or
        ``sr`` is not a positive rate.
    """
    if not (isinstance(sr, int | np.integer) and sr > 0):
        raise InputError(f"sample rate must be a positive integer in Hz, got {sr!r}")
    samples = validate_samples(samples)
    began = time.perf_counter()
    duration = samples.size / sr
    envelope, frame_rate = spectral_flux(samples, sr, **(onset_options or {}))
    limits = {"bpm_min": bpm_min, "bpm_max": bpm_max}
    shortest = 2 * 60.0 / bpm_min
    reason = None
    if duration < shortest:
        reason = (f"no beat found: a clip of {duration:.2f} s is shorter than two beats at "
                  f"{bpm_min:g} BPM ({shortest:.2f} s)")
    elif not envelope.any():
        reason = "no beat found: the signal is silent"
    elif np.count_nonzero(envelope >= 0.2) < MIN_ONSET_RATE * duration:
        reason = ("no beat found: almost no onsets (fewer than one strong onset frame every "
                  f"{1 / MIN_ONSET_RATE:g} s: a steady tone, or silence after one click?)")
    else:
        candidates = tempo_curves(envelope, frame_rate, **limits, **(tempo_options or {}))
        if max(comb.mean() for _, comb in candidates.values()) < MIN_SCORE:
            reason = ("no beat found: the onsets have no periodicity in "
                      f"{bpm_min:g}-{bpm_max:g} BPM (noise, or no rhythm)")
    if reason is None:
        window_curve, beats = choose_level(envelope, frame_rate, candidates,
                                           chroma=bass_chroma(samples, sr),
                                           **(beat_options or {}))
        if len(beats) < 3:
            reason = "no beat found: fewer than three beats could be tracked"
    if reason is None:
        curve = beat_tempo_curve(beats)
        bpm = global_tempo(envelope, frame_rate, float(np.median(curve[:, 1])), **limits)
    else:
        beats, bpm, curve, window_curve = np.zeros(0), None, np.zeros((0, 2)), np.zeros((0, 2))
    seconds = time.perf_counter() - began
    result = AudioAnalysis(envelope, frame_rate, beats, bpm, curve, window_curve, duration,
                           seconds, reason)
    if compare:
        lib_beats, lib_bpm, lib_seconds = librosa_beats(samples, sr)
        result.librosa = {"beats": lib_beats, "tempo_bpm": lib_bpm, "seconds": lib_seconds}
    return result
