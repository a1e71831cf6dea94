"""Scores of the audio stage: beats and tempo (ours and librosa's) and genre per window."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from dancebench.audio import analyze
from dancebench.audio.figure import plot_figure3
from dancebench.audio.peers import librosa_summary
from dancebench.bench import plots
from dancebench.bench.report import Section, Table
from dancebench.io import load_audio
from dancebench.metrics import beats as beat_metrics
from dancebench.metrics import genre as genre_metrics
from dancebench.metrics.truth import load_truth


def _read_rows(path):

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _librosa_result(analysis_dir, audio_path):
    """The bench's stored ``librosa.json`` beside an analysis, else librosa run now."""
    path = Path(analysis_dir) / "librosa.json"
    if path.exists():
        return json.loads(path.read_text())

    return librosa_summary(audio_path)


def audio_scores(recording, analysis_dir, *, known_genres=None):
    """Scores of one ``analyze-audio`` output against a take's or track's truth.

    Parameters
    ----------
    recording : path-like
        The take or track directory (its ``truth/`` and ``audio.wav``).
    analysis_dir : path-like
        What ``dancebench analyze-audio`` wrote.
    known_genres : collection of str, optional
        Genres of the classifier, for the genre scores (with ``genre.csv``).

    Returns
    -------
    scores : dict
        ``ours`` and ``librosa`` beat and tempo scores (:func:`dancebench.metrics.beats.
        evaluate`), ``genre`` scores when ``genre.csv`` exists, ``speed`` (times real
        time of both), and the parsed ``curve`` and ``windows``.
    """
    d = Path(analysis_dir)
    truth = load_truth(recording)
    info = json.loads((d / "analysis.json").read_text())
    ours = np.array([r["time_s"] for r in _read_rows(d / "beats.csv")], dtype=float)
    curve = np.loadtxt(d / "tempo.csv", delimiter=",", skiprows=1, ndmin=2).reshape(-1, 2)
    lib = _librosa_result(d, Path(recording) / "audio.wav")
    out = {"curve": curve, "windows": [], "speed": {}, "truth": truth}
    for who, beats, bpm, est_curve, seconds in (
            ("ours", ours, info["tempo_bpm"], curve if len(curve) else None, info["seconds"]),
            ("librosa", np.asarray(lib["beats"]), lib["tempo_bpm"], None, lib["seconds"])):
        out[who] = beat_metrics.evaluate(truth["beats"][:, 0], beats, truth["tempo"],
                                         estimated_bpm=bpm, estimated_curve=est_curve)
        out["speed"][who] = info["duration_s"] / max(seconds, 1e-9)
    if (d / "genre.csv").exists():
        out["windows"] = [(float(r["start_s"]), float(r["end_s"]), r["genre"])
                          for r in _read_rows(d / "genre.csv")]
        out["genre"] = genre_metrics.evaluate(truth["genres"], out["windows"],
                                              known_genres=known_genres)
    return out


def score_audio(recordings, audio, model, out):
    """Tempo, beats (ours and librosa's) and genre of every analysed recording."""
    known = {f["genre"] for f in json.loads((Path(model) / "model.json")
                                             .read_text())["figures"].values()}
    metrics, speed, rows, genre_rows, figures = {}, {}, [], [], []
    for scenario, d in audio.items():
        result = audio_scores(recordings[scenario], d, known_genres=known)
        truth, curve, windows = result["truth"], result["curve"], result["windows"]
        for who in ("ours", "librosa"):
            scores = result[who]
            prefix = f"audio.{scenario}" + ("" if who == "ours" else ".librosa")
            for k, v in scores.items():
                metrics[f"{prefix}.{k}"] = float(v)
            speed[f"{prefix}.x_realtime"] = result["speed"][who]
            rows.append([scenario, who, scores["reference_bpm"], scores["estimated_bpm"],
                         float(scores["acc1"]), float(scores["acc2"]), scores["f_measure"],
                         scores["cmlt"], scores["amlt"], scores["cemgil"],
                         scores.get("local_tempo_within", float("nan")),
                         result["speed"][who]])
        g = result["genre"]
        for k, v in g.items():
            metrics[f"genre.{scenario}.{k}"] = float(v)
        genre_rows.append([scenario, g["window_accuracy"], g["unknown_rate"], g["n_windows"],
                           g["max_change_delay_s"]])
        if scenario == "tempo-ramp" and len(curve):
            figures.append(plots.tempo_curves(out / "tempo_ramp.png", truth=truth["tempo"],
                                              estimate=curve, title="tempo-ramp: local tempo")
                           .name)
        if scenario == "mixed":
            figures.append(plots.genre_timeline(out / "genre_mixed.png", truth=truth["genres"],
                                                windows=windows, title="mixed: genre windows")
                           .name)
        if scenario == "salsa-test":
            samples, sr = load_audio(Path(recordings[scenario]) / "audio.wav")
            plot_figure3(samples, sr, analyze(samples, sr), true_beats=truth["beats"][:, 0],
                         span_s=(0.0, min(6.0, len(samples) / sr)),
                         path=out / "figure3_beats.png")
            figures.append("figure3_beats.png")
    header = ["recording", "tracker", "true BPM", "estimated BPM", "Acc1", "Acc2", "F",
              "CMLt", "AMLt", "Cemgil", "local tempo within 4 %", "x real time"]
    genre_header = ["recording", "window accuracy", "unknown rate", "windows",
                    "change delay (s)"]
    text = ("Tempo and beats after Alonso, David & Richard (2004) beside librosa's "
            "beat_track on the same audio; beat scores by mir_eval (first 5 s skipped on "
            "clips over 15 s). Genre by 39-D MFCC HMMs over sliding windows; music of "
            "neither genre should be called unknown.")
    return metrics, speed, Section("Tempo, beats and genre", text,
                            [Table(header, rows, "tempo and beats"),
                             Table(genre_header, genre_rows, "genre")], figures)
