"""The field's beat trackers, shipped as plugins beside ours (harness only).

- :class:`LibrosaBeats` -- ``librosa.beat.beat_track`` (Ellis 2007): onset strength,
  tempo by autocorrelation with a log-normal prior, beats by dynamic programming;
  :func:`librosa_beats` and :func:`librosa_summary` run it directly.
- :class:`EssentiaBeats` -- essentia's ``RhythmExtractor2013`` (method ``multifeature``:
  Zapata, Davies & Gomez 2014, five onset functions whose beat candidates a committee
  selects), on the clip resampled to the 44.1 kHz it expects.

The system under test never imports this module (an import-linter contract of
``pyproject.toml``): the peers are read beside our tracker, not used by it.
"""

from __future__ import annotations

import time

import numpy as np

from dancebench.io import load_audio
from dancebench.plugins.base import Beats, BeatTracker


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


#: Length (s) and sample rate (Hz) of the noise a beat tracker warms up on.
WARM_UP_S, WARM_UP_RATE = 4.0, 16000


def warm_up_clip():
    """Seeded quiet noise that a beat tracker's :meth:`warm_up` runs on."""
    rng = np.random.default_rng(0)
    return (0.1 * rng.standard_normal(int(WARM_UP_S * WARM_UP_RATE))).astype(np.float32)


class LibrosaBeats(BeatTracker):
    """librosa's ``beat_track`` with the settings of :func:`librosa_beats`."""

    name = "librosa"

    def warm_up(self):
        """Import librosa and load its compiled kernels on :func:`warm_up_clip`."""
        self.beats(warm_up_clip(), WARM_UP_RATE)

    def beats(self, samples, sr):
        """Beats of a clip by :func:`librosa_beats`."""
        times, bpm, _ = librosa_beats(samples, sr)
        return Beats(np.asarray(times, dtype=float), bpm)


class EssentiaBeats(BeatTracker):
    """essentia's ``RhythmExtractor2013(method="multifeature")`` with its defaults."""

    name = "essentia"
    #: The sample rate RhythmExtractor2013 assumes (essentia's documentation).
    RATE = 44100

    def available(self):
        """True when ``essentia.standard`` imports."""
        try:
            import essentia.standard  # noqa: F401
        except ImportError as err:
            return False, f"essentia is not installed ({err}; pip install essentia)"
        return True, ""

    def warm_up(self):
        """Import essentia and librosa's resampler on :func:`warm_up_clip`."""
        self.beats(warm_up_clip(), WARM_UP_RATE)

    def beats(self, samples, sr):
        """Beats and BPM of a clip, resampled to 44.1 kHz (``soxr_hq``, as librosa does)."""
        import essentia.standard as es
        import librosa

        audio = np.asarray(samples, dtype=np.float32)
        if sr != self.RATE:
            audio = librosa.resample(audio, orig_sr=sr, target_sr=self.RATE)
        bpm, ticks, _, _, _ = es.RhythmExtractor2013(method="multifeature")(
            audio.astype(np.float32))
        times = np.asarray(ticks, dtype=float)
        return Beats(times, float(bpm) if bpm > 0 and len(times) else None)
