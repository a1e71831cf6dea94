"""Peer beat trackers run beside ours on the same samples, for the side-by-side tables.

Offers :func:`librosa_beats` (``librosa.beat.beat_track``, Ellis 2007) and
:func:`librosa_summary` (the same on an audio file, JSON-ready).
"""

from __future__ import annotations

import time

import numpy as np

from dancebench.io import load_audio


def librosa_beats(samples, sr, *, hop_length=128, start_bpm=130.0, tightness=100.0):
    """Beats and tempo from ``librosa.beat.beat_track``, for the side-by-side table.

    Settings: a 128-sample hop at 16 kHz (the same 8 ms as our spectral flux) and
    librosa's tempo prior centred at 130 BPM instead of its default 120 (with that default
    and a 512-sample hop librosa halves a 185 BPM track). They were set on the paper
    world's music in an early version and are kept so that the peer's numbers stay
    comparable across versions; librosa searches its own tempo range.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono audio.
    sr : int
        Sample rate in Hz.
    hop_length : int
        Onset-envelope hop in samples.
    start_bpm : float
        Centre of librosa's tempo prior in BPM.
    tightness : float
        librosa's penalty on beats that stray from the tempo.

    Returns
    -------
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds.
    bpm : float or None
        librosa's tempo estimate, ``None`` when it finds no beat.
    seconds : float
        Wall-clock time of the call.
    """
    import librosa  # heavy import (start-up time), loaded only when librosa is compared

    began = time.perf_counter()
    tempo, frames = librosa.beat.beat_track(y=np.asarray(samples, dtype=np.float32), sr=sr,
                                            hop_length=hop_length, start_bpm=start_bpm,
                                            tightness=tightness, units="frames")
    seconds = time.perf_counter() - began
    bpm = float(np.atleast_1d(tempo)[0])
    times = librosa.frames_to_time(frames, sr=sr, hop_length=hop_length)
    return times, (bpm if bpm > 0 and len(times) else None), seconds


def librosa_summary(audio_path):
    """Beats, tempo and wall time of librosa's beat tracker on an audio file (JSON-ready)."""
    beats, bpm, seconds = librosa_beats(*load_audio(audio_path))
    return {"beats": [round(float(b), 4) for b in beats], "tempo_bpm": bpm, "seconds": seconds}
