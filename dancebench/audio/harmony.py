"""Chord changes in the bass: the harmonic rhythm at given beats (Goto & Muraoka 1999).

Method
------
Goto & Muraoka (Speech Communication 27, 1999) find where chords change to settle the
beat and bar levels of pop music, whose chords change at bar lines. Music at large
changes chords every beat, every 2, 4 or 8 beats or irregularly, so the period of the
changes, measured in beats, describes the music but does not tell the beat from its
subdivisions (chords every 2 beats counted in eighths meet a change every 4 pulses,
like chords every 4 beats counted in beats); :func:`dancebench.audio.analyze` reports
it and does not use it to choose the beat. This module measures chord changes at given
beats:

1. Bass chromagram (:func:`bass_chroma`): the audio decimated (soxr) to about 4 kHz, a
   short-time Fourier transform (0.512 s Hann window, 64 ms hop, centred frames), and
   the power of the bins from 41 to 330 Hz (E1-E4: the open E string of a bass guitar
   and three octaves above, where the bass line and the chord roots sound) pooled by
   pitch class (the nearest equal-tempered semitone, A = 440 Hz), a bass chromagram
   like that of Mauch & Dixon's chord transcription (2010). Below the melody, the bass
   follows the chord root; music over a drone (a maqsum) shows no change at all.
2. Chord-change novelty at each beat (:func:`chord_novelty`): the cosine distance
   between the mean pitch-class amplitude (root of the mean power) over the ``span``
   (4) beats before and the ``span`` beats after it, a checkerboard kernel in the
   manner of Foote (2000) on beat-synchronous frames. Four pulses hold the same drum
   pattern whether they are beats (a 4/4 bar) or eighths (two beats), so pitched drums
   in the bass band weigh the same on both sides and cancel.
3. Harmonic period (:func:`harmonic_period`): for each period ``P`` of 2, 3, 4, 6 and 8
   beats the fold score ``C(P)``, the largest mean novelty over the beats of one phase
   ``k, k + P, k + 2P, ...``. Chords changing every ``P`` beats give ``C(2P) = C(P)``
   and less to the periods that miss some of the changes; the period is the shortest
   ``P`` whose score is within ``tolerance`` (a factor 1.3) of the largest. No period
   is reported (no evidence) when the mean novelty at that period's phase is below
   ``min_change`` (0.04), or when fewer than two cycles of every period fit.

The novelty compares ``span`` beats on either side, so a harmonic rhythm shorter than
``span`` beats averages out and is not seen (no period, or a longer one).

Conventions: audio as in :mod:`dancebench.audio.onsets`; chroma frame ``k`` is centred
at ``k / frame_rate`` seconds; pitch class 0 is A.

Offers :func:`bass_chroma`, :func:`chord_novelty` and :func:`harmonic_period`.
"""

from __future__ import annotations

import numpy as np
import soxr
from scipy.fft import rfft

BASS_HZ = (41.2, 329.6)
ANALYSIS_SR = 4000
PERIODS = (2, 3, 4, 6, 8)
BLOCK_FRAMES = 1024


def bass_chroma(samples, sr, *, window_s=0.512, hop_s=0.064, fmin_hz=BASS_HZ[0],
                fmax_hz=BASS_HZ[1]):
    """Power per pitch class in the bass register, frame by frame.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono audio samples, finite floats.
    sr : int
        Sample rate in Hz.
    window_s, hop_s : float
        STFT window length and hop in seconds.
    fmin_hz, fmax_hz : float
        Frequency range pooled into the chroma, in Hz.

    Returns
    -------
    chroma : np.ndarray [shape=(F, 12)]
        Summed power of the bins of each pitch class (0 = A) per frame.
    frame_rate : float
        Frames per second.
    """
    down = max(1, int(round(sr / ANALYSIS_SR)))
    rate = sr / down
    audio = np.asarray(samples, dtype=np.float32)
    if down > 1:  # soxr, not scipy.signal.resample_poly: importing scipy.signal costs start-up
        audio = soxr.resample(audio, sr, rate, quality="HQ")
    n_fft = int(round(window_s * rate))
    hop = max(1, int(round(hop_s * rate)))
    frames = np.lib.stride_tricks.sliding_window_view(np.pad(audio, n_fft // 2), n_fft)[::hop]
    freqs = np.fft.rfftfreq(n_fft, 1.0 / rate)
    bins = np.flatnonzero((freqs >= fmin_hz) & (freqs <= fmax_hz))
    window = np.hanning(n_fft + 1)[:-1].astype(np.float32)
    pitch_class = np.round(12 * np.log2(freqs[bins] / 440.0)).astype(int) % 12
    pool = pitch_class[:, None] == np.arange(12)
    # A block of frames at a time (the same numbers), so a long file's spectra never
    # sit in memory at once.
    blocks = [np.abs(rfft(frames[i:i + BLOCK_FRAMES] * window, axis=1)[:, bins]) ** 2 @ pool
              for i in range(0, len(frames), BLOCK_FRAMES)]
    return np.concatenate(blocks), rate / hop


def chord_novelty(chroma, frame_rate, beats, *, span=4):
    """How much the bass harmony changes at each beat.

    Parameters
    ----------
    chroma : np.ndarray [shape=(F, 12)]
        Power per pitch class (see :func:`bass_chroma`).
    frame_rate : float
        Chroma frames per second.
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds, increasing.
    span : int
        Beats on either side compared.

    Returns
    -------
    novelty : np.ndarray [shape=(max(B - 2 * span, 0),)]
        Cosine distance in [0, 1] between the pitch-class amplitudes of the ``span``
        beats before and after ``beats[span + i]``; 0 where either side is silent.
    """
    edges = np.clip(np.round(np.asarray(beats) * frame_rate).astype(int), 0, len(chroma))
    if len(edges) <= 2 * span:
        return np.zeros(0)
    total = np.vstack([np.zeros((1, chroma.shape[1])), np.cumsum(chroma, axis=0)])
    before = np.sqrt(np.maximum(total[edges[span:-span]] - total[edges[:-2 * span]], 0.0))
    after = np.sqrt(np.maximum(total[edges[2 * span:]] - total[edges[span:-span]], 0.0))
    norms = np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1)
    cosine = np.divide((before * after).sum(axis=1), norms, out=np.ones(len(norms)),
                       where=norms > 0)
    return np.clip(1.0 - cosine, 0.0, 1.0)


def harmonic_period(novelty, *, periods=PERIODS, tolerance=1.3, min_change=0.04):
    """Every how many beats the chords change, from the novelty at the beats.

    Parameters
    ----------
    novelty : np.ndarray [shape=(B,)]
        Chord-change novelty at consecutive beats (see :func:`chord_novelty`).
    periods : sequence of int
        Candidate periods in beats.
    tolerance : float
        The shortest period whose fold score is within this factor of the largest is
        reported.
    min_change : float
        Least mean novelty at the reported period's phase (else no evidence).

    Returns
    -------
    period : int or None
        The harmonic period in beats; ``None`` without evidence (no chord changes,
        or fewer than two cycles of every period).
    """
    novelty = np.asarray(novelty, dtype=float)
    phases = {p: max(novelty[k::p].mean() for k in range(p)) for p in periods
              if len(novelty) >= 2 * p}
    if not phases:
        return None
    best = max(phases.values())
    period = min(p for p, value in phases.items() if value * tolerance >= best)
    return period if phases[period] >= min_change else None
