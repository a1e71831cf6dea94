"""Figure 3 of Ofli et al. (ICASSP 2008) for any clip: waveform, spectrogram, onsets, beats.

Three stacked panels over a shared time axis in seconds: (a) the waveform, (b) the
log-magnitude spectrogram (dB, 0-8 kHz at 16 kHz), (c) the spectral energy flux onset
envelope with the detected beats (solid red lines) and, when given, the true beats
(dashed black lines). Uses matplotlib's Agg backend (no display needed).

Offers :func:`plot_figure3`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def plot_figure3(samples, sr, analysis, *, true_beats=None, span_s=None, path=None):
    """Draw the paper's Figure 3 for a clip and its analysis.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono audio.
    sr : int
        Sample rate in Hz.
    analysis : dancebench.audio.AudioAnalysis
        The result of :func:`dancebench.audio.analyze` on ``samples``.
    true_beats : np.ndarray [shape=(B,)] or None
        Reference beat times in seconds, drawn dashed.
    span_s : (float, float) or None
        Time range to show; default the whole clip.
    path : str or Path or None
        Write the figure there (PNG, written aside then renamed) and close it.

    Returns
    -------
    figure : matplotlib.figure.Figure
    """
    import matplotlib  # heavy import (start-up time), loaded only when a figure is drawn

    matplotlib.use("Agg")
    import librosa  # heavy import, as above
    import matplotlib.pyplot as plt  # heavy import, as above

    samples = np.asarray(samples, dtype=np.float32)
    start, end = span_s if span_s is not None else (0.0, len(samples) / sr)
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    times = np.arange(len(samples)) / sr
    axes[0].plot(times, samples, lw=0.4, color="0.2")
    axes[0].set_ylabel("amplitude")
    axes[0].set_title("(a) waveform")
    spec = librosa.amplitude_to_db(np.abs(librosa.stft(samples, n_fft=512, hop_length=128)),
                                   ref=np.max)
    axes[1].imshow(spec, origin="lower", aspect="auto", cmap="magma",
                   extent=[0, len(samples) / sr, 0, sr / 2000], vmin=-80, vmax=0)
    axes[1].set_ylabel("frequency (kHz)")
    axes[1].set_title("(b) spectrogram (dB)")
    env = analysis.envelope
    axes[2].plot(np.arange(len(env)) / analysis.frame_rate, env, lw=0.8, color="tab:blue",
                 label="spectral energy flux")
    for k, t in enumerate(analysis.beats):
        axes[2].axvline(t, color="tab:red", lw=0.9, label="detected beats" if k == 0 else None)
    for k, t in enumerate([] if true_beats is None else true_beats):
        axes[2].axvline(t, color="k", lw=0.8, ls="--", label="true beats" if k == 0 else None)
    tempo = "no beat found" if analysis.tempo_bpm is None else f"{analysis.tempo_bpm:.1f} BPM"
    axes[2].set_title(f"(c) onset envelope and beats ({tempo})")
    axes[2].set_xlabel("time (s)")
    axes[2].set_ylabel("flux")
    axes[2].legend(loc="upper right", fontsize=8)
    axes[2].set_xlim(start, end)
    fig.tight_layout()
    if path is not None:
        path = Path(path)
        tmp = path.with_name(f".{path.stem}.tmp.png")
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
        plt.close(fig)
    return fig
