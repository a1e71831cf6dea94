"""Audio analysis: onsets, tempo, beats (Alonso et al. 2004) and genre (MFCC + HMM).

The audio half of Ofli et al. (ICASSP 2008). Modules:

- :mod:`~dancebench.audio.onsets` -- spectral energy flux onset envelope;
- :mod:`~dancebench.audio.tempo` -- autocorrelation periodicity, global tempo with an
  octave-error remedy, local tempo curve;
- :mod:`~dancebench.audio.pulse` -- whether there is a beat at all (surrogate test);
- :mod:`~dancebench.audio.beats` -- pulse-train phase and tempo-following beats;
- :mod:`~dancebench.audio.levels` -- the metrical level of the beat, per stretch of music;
- :mod:`~dancebench.audio.harmony` -- chord changes in the bass: every how many beats
  the harmony changes;
- :mod:`~dancebench.audio.genre` -- 39-D MFCC features and the per-genre HMM classifier
  (its parts: ``genre_features``, ``genre_hmm``, ``genre_rejection``, ``genre_storage``).

The entry point is :func:`analyze`, which runs the three rhythm stages on samples at
16 kHz mono (:func:`dancebench.io.load_audio` reads and resamples files) and returns an
:class:`AudioAnalysis`; bad arrays raise :class:`~dancebench.errors.InputError`.

No beat, and the confidence of a beat
-------------------------------------
Every result carries its pulse evidence ``confidence``
(:func:`~dancebench.audio.pulse.pulse_evidence`): how many standard deviations the
periodicity of its onsets stands above that of the same onsets shuffled in blocks,
surrogates with every onset and no beat. "No beat" is reserved for audio whose pulse
is indistinguishable from such noise, not for music below a score fitted on some music:
the clip is shorter than two beats at ``bpm_min``, or its envelope is silent, or its
evidence is below ``NOISE_Z`` (5) standard deviations, or fewer than three beats could
be tracked. ``NOISE_Z`` is a significance level, set by the null distribution rather
than by any music: with 32 surrogates the z-score of an envelope without a pulse
follows roughly a Student t with 31 degrees of freedom, which exceeds 5 with
probability about 1e-5 (more in practice: shuffled blocks are not quite exchangeable
with the envelope, whose z-scores on noise centre a little above 0; decision record
0002 measures the rate). Beside it, ``presence`` says how reliably the tracked beats
meet an onset (:func:`~dancebench.audio.beats.beat_presence`) and ``harmonic_period``
every how many of them the bass harmony changes
(:func:`~dancebench.audio.harmony.harmonic_period`), both estimated from the music and
neither used to decide the beat.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dancebench.audio.beats import beat_presence, beat_tempo_curve
from dancebench.audio.harmony import bass_chroma, chord_novelty, harmonic_period
from dancebench.audio.levels import choose_level
from dancebench.audio.onsets import spectral_flux, validate_samples
from dancebench.audio.pulse import pulse_evidence
from dancebench.audio.tempo import TEMPO_RANGE_BPM, global_tempo, tempo_curves
from dancebench.errors import InputError

SAMPLE_RATE = 16000
NOISE_Z = 5.0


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
    confidence : float
        Pulse evidence in standard deviations above block-shuffled surrogates of the
        envelope (:func:`~dancebench.audio.pulse.pulse_evidence`); 0 for a silent or
        too short clip. No beat is reported below ``NOISE_Z``.
    presence : float
        :func:`~dancebench.audio.beats.beat_presence` of the beats (0 without beats).
    harmonic_period : int or None
        Every how many beats the bass harmony changes
        (:func:`~dancebench.audio.harmony.harmonic_period`); ``None`` without evidence
        (a drone, no beats, too few of them).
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
    confidence: float = 0.0
    presence: float = 0.0
    harmonic_period: int | None = None


def analyze(samples, sr, *, bpm_min=TEMPO_RANGE_BPM[0], bpm_max=TEMPO_RANGE_BPM[1],
            onset_options=None, tempo_options=None, beat_options=None):
    """Onset envelope, global and local tempo and beats of a mono clip.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono samples, finite; any rate, though the defaults are tuned for 16 kHz.
    sr : int
        Sample rate in Hz.
    bpm_min, bpm_max : float
        Tempo range in BPM; :data:`~dancebench.audio.tempo.TEMPO_RANGE_BPM` (50-240) by
        default, a setting from the field's trackers, not the range of any simulated
        music (:mod:`dancebench.audio.tempo` says where it comes from).
    onset_options, tempo_options, beat_options : dict or None
        Keyword options of :func:`~dancebench.audio.onsets.spectral_flux`,
        :func:`~dancebench.audio.tempo.tempo_curves` and
        :func:`~dancebench.audio.levels.choose_level` (and through it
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
    reason, confidence = None, 0.0
    if duration < shortest:
        reason = (f"no beat found: a clip of {duration:.2f} s is shorter than two beats at "
                  f"{bpm_min:g} BPM ({shortest:.2f} s)")
    elif not envelope.any():
        reason = "no beat found: the signal is silent"
    else:
        confidence = pulse_evidence(envelope, frame_rate, **limits)
        if confidence < NOISE_Z:
            reason = (f"no beat found: the onsets have no periodicity in {bpm_min:g}-"
                      f"{bpm_max:g} BPM distinguishable from noise (evidence "
                      f"{confidence:.1f} < {NOISE_Z:g} standard deviations)")
    if reason is None:
        candidates = tempo_curves(envelope, frame_rate, **limits, **(tempo_options or {}))
        window_curve, beats = choose_level(envelope, frame_rate, candidates,
                                           **(beat_options or {}))
        if len(beats) < 3:
            reason = "no beat found: fewer than three beats could be tracked"
    period = None
    if reason is None:
        curve = beat_tempo_curve(beats)
        bpm = global_tempo(envelope, frame_rate, float(np.median(curve[:, 1])), **limits)
        period = harmonic_period(chord_novelty(*bass_chroma(samples, sr), beats))
    else:
        beats, bpm, curve, window_curve = np.zeros(0), None, np.zeros((0, 2)), np.zeros((0, 2))
    seconds = time.perf_counter() - began
    result = AudioAnalysis(envelope, frame_rate, beats, bpm, curve, window_curve, duration,
                           seconds, reason, confidence,
                           beat_presence(envelope, frame_rate, beats), period)
    return result
