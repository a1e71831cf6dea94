"""Scores of the audio stage: beats and tempo (ours and librosa's) and genre per window."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from dancebench.audio import analyze
from dancebench.audio.figure import plot_figure3
from dancebench.bench import plots
from dancebench.bench.report import Section, Table
from dancebench.bench.scoring.plugins import plugin_error_table, plugin_outcomes
from dancebench.io import load_audio
from dancebench.metrics import beats as beat_metrics
from dancebench.metrics import genre as genre_metrics
from dancebench.metrics.truth import load_truth
from dancebench.plugins.beats import librosa_summary


def _read_rows(path):

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def audio_scores(recording, analysis_dir, *, known_genres=None, peers=None):
    """Scores of one ``analyze-audio`` output against a take's or track's truth.

    Parameters
    ----------
    recording : path-like
        The take or track directory (its ``truth/`` and ``audio.wav``).
    analysis_dir : path-like
        What ``dancebench analyze-audio`` wrote.
    known_genres : collection of str, optional
        Genres of the classifier, for the genre scores (with ``genre.csv``).
    peers : dict, optional
        ``{name: {"beats", "tempo_bpm", "seconds"}}`` of beat-tracker plugins on the same
        audio (the bench's plugin stage); default: librosa's, run now.

    Returns
    -------
    scores : dict
        ``ours`` and each peer's beat and tempo scores under its name
        (:func:`dancebench.metrics.beats.evaluate`), ``peers`` (their names), ``genre``
        scores when ``genre.csv`` exists, ``speed`` (times real time of each), and the
        parsed ``curve`` and ``windows``.
    """
    d = Path(analysis_dir)
    truth = load_truth(recording)
    info = json.loads((d / "analysis.json").read_text())
    ours = np.array([r["time_s"] for r in _read_rows(d / "beats.csv")], dtype=float)
    curve = np.loadtxt(d / "tempo.csv", delimiter=",", skiprows=1, ndmin=2).reshape(-1, 2)
    if peers is None:
        peers = {"librosa": librosa_summary(Path(recording) / "audio.wav")}
    out = {"curve": curve, "windows": [], "speed": {}, "truth": truth, "peers": list(peers)}
    runs = [("ours", ours, info["tempo_bpm"], curve if len(curve) else None, info["seconds"])]
    runs += [(name, np.asarray(p["beats"], dtype=float), p["tempo_bpm"], None, p["seconds"])
             for name, p in peers.items()]
    for who, beats, bpm, est_curve, seconds in runs:
        out[who] = beat_metrics.evaluate(truth["beats"][:, 0], beats, truth["tempo"],
                                         estimated_bpm=bpm, estimated_curve=est_curve)
        out["speed"][who] = info["duration_s"] / max(seconds, 1e-9)
    if (d / "genre.csv").exists():
        out["windows"] = [(float(r["start_s"]), float(r["end_s"]), r["genre"])
                          for r in _read_rows(d / "genre.csv")]
        out["genre"] = genre_metrics.evaluate(truth["genres"], out["windows"],
                                              known_genres=known_genres)
    return out


def score_audio(recordings, audio, model, out, *, plugins=None):
    """Tempo, beats (ours and every beat-tracker plugin's) and genre of every recording."""
    known = {f["genre"] for f in json.loads((Path(model) / "model.json")
                                             .read_text())["figures"].values()}
    metrics, speed, rows, genre_rows, figures = {}, {}, [], [], []
    outcomes = plugin_outcomes(plugins, "beat_tracker")
    for scenario, d in audio.items():
        peers = {name: done[scenario]["data"] for name, (_, done) in outcomes.items()
                 if done.get(scenario, {}).get("ok")}
        result = audio_scores(recordings[scenario], d, known_genres=known,
                              peers=peers if plugins is not None else None)
        truth, curve, windows = result["truth"], result["curve"], result["windows"]
        for who in ["ours", *result["peers"]]:
            scores = result[who]
            prefix = f"audio.{scenario}" + ("" if who == "ours" else f".{who}")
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
    text = ("Tempo and beats after Alonso, David & Richard (2004) beside every beat-tracker "
            "plugin on the same audio (librosa's beat_track, essentia's "
            "RhythmExtractor2013); beat scores by mir_eval (first 5 s skipped on clips "
            "over 15 s). Genre by 39-D MFCC HMMs over sliding windows; music of "
            "neither genre should be called unknown.")
    tables = [Table(header, rows, "tempo and beats"), Table(genre_header, genre_rows, "genre")]
    errors = plugin_error_table(outcomes)
    tables += [errors] if errors is not None else []
    return metrics, speed, Section("Tempo, beats and genre", text, tables, figures)
