"""The files of ``dancebench analyze-audio``: one audio file in, a folder of tables out.

Layout of ``OUT/`` (times in seconds, tempi in BPM):

- ``beats.csv`` -- column ``time_s``, one row per detected beat;
- ``tempo.csv`` -- columns ``time_s, bpm``, the local tempo curve (from the beats);
- ``onsets.npy`` -- the spectral-flux onset envelope, float64 (K,), frame ``k`` at
  ``k / frame_rate`` seconds;
- ``analysis.json`` -- sample rate, duration, ``frame_rate``, global ``tempo_bpm``
  (``null`` when no beat is found), ``reason`` for no beat, the pulse evidence
  ``confidence`` (standard deviations above noise; "no beat" below ``noise_z``), the
  beats' ``presence`` and the ``harmonic_period`` in beats (see
  :class:`dancebench.audio.AudioAnalysis`), wall time;
- ``genre.csv`` (with a model) -- columns ``start_s, end_s, genre`` then
  ``loglik_<genre>`` per trained genre (mean log-likelihood per 10 ms frame, nats).

Silence, noise, a lone onset (one beat is no pulse) and clips shorter than two beats at
the slowest tempo are not errors: the tables are written empty, the command exits 0 and
``analysis.json`` says why (``tempo_bpm`` null, ``reason``). A clip shorter than one
STFT window (32 ms) is an error, as is every file that is not audio. ``OUT`` follows
the output-folder contract (:class:`dancebench.outdir.OutputDir`): written aside and
renamed into place whole, so no file of an older analysis survives beside the new ones
and a failed run leaves the old folder as it was.

Input: any sound file libsndfile reads (WAV, FLAC, OGG, MP3, AIFF, ...) or any file
with an audio stream ffmpeg decodes (m4a, video files), at any rate and channel count,
recognised by its content rather than its suffix and read by
:func:`dancebench.io.load_audio` at 16 kHz mono; a file that is not audio is refused
with its name and the reason.

Offers :func:`analyze_file`.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from dancebench.audio import NOISE_Z, SAMPLE_RATE, analyze
from dancebench.errors import InputError
from dancebench.outdir import OutputDir


def _write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def analyze_file(audio_path, out, *, model=None, figure=False, force=False):
    """Analyse one audio file and write the tables of the module docstring.

    Parameters
    ----------
    audio_path : str or Path
        A sound file (see :func:`dancebench.io.load_audio`).
    out : str or Path
        Output folder (:class:`dancebench.outdir.OutputDir`).
    model : str or Path or None
        A genre model folder written by
        :meth:`dancebench.audio.genre.GenreClassifier.save`, or a trained model folder
        holding one as ``genre/``; ``None`` skips ``genre.csv``.
    figure : bool
        Also write ``figure3.png`` (:func:`dancebench.audio.figure.plot_figure3`).
    force : bool
        Replace an existing non-empty ``out`` (one dancebench made) whole.

    Returns
    -------
    analysis : dancebench.audio.AudioAnalysis
        The rhythm analysis that was written.

    Raises
    ------
    InputError
        For a missing file, one that is not audio, corrupt or truncated, NaN or
        infinite samples, or a model folder that cannot be read.
    """
    audio_path = Path(audio_path)
    target = OutputDir(out, force=force, what="audio analysis",
                       inputs=[audio_path] + ([model] if model is not None else []))
    from dancebench.io import load_audio

    samples, sr = load_audio(audio_path, sr=SAMPLE_RATE)
    classifier = None
    if model is not None:
        from dancebench.audio.genre import GenreClassifier

        model = Path(model)
        if not (model / "genre.json").exists() and (model / "genre" / "genre.json").exists():
            model = model / "genre"
        classifier = GenreClassifier.load(model)
    try:
        result = analyze(samples, sr)
    except InputError as err:
        raise InputError(f"{audio_path}: {err}") from None
    with target as tmp:
        _write_csv(tmp / "beats.csv", ["time_s"], [[f"{t:.4f}"] for t in result.beats])
        _write_csv(tmp / "tempo.csv", ["time_s", "bpm"],
                   [[f"{t:.4f}", f"{b:.3f}"] for t, b in result.tempo_curve])
        np.save(tmp / "onsets.npy", np.asarray(result.envelope, dtype=np.float64))
        meta = {"audio": str(audio_path), "sample_rate": sr, "duration_s": result.duration_s,
                "frame_rate": result.frame_rate, "tempo_bpm": result.tempo_bpm,
                "n_beats": int(len(result.beats)), "reason": result.reason,
                "confidence": result.confidence, "noise_z": NOISE_Z,
                "presence": result.presence, "harmonic_period": result.harmonic_period,
                "seconds": result.seconds}
        if classifier is not None:
            windows = classifier.predict_windows(samples, sr)
            _write_csv(tmp / "genre.csv",
                       ["start_s", "end_s", "genre"] + [f"loglik_{g}" for g in classifier.genres_],
                       [[f"{a:.3f}", f"{b:.3f}", g] + [f"{ll[k]:.4f}" for k in classifier.genres_]
                        for a, b, g, ll in windows])
            meta["genres"] = classifier.genres_
        if figure:
            from dancebench.audio.figure import plot_figure3

            plot_figure3(samples, sr, result, path=tmp / "figure3.png")
        (tmp / "analysis.json").write_text(json.dumps(meta, indent=2))
    return result
