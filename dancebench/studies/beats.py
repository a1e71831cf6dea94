"""Beat and tempo tracking measured on the world's music, ours and librosa's side by side.

:func:`world_tracks` builds music with its truth in memory, :func:`measure` runs
:func:`dancebench.audio.analyze` (and librosa) on each and scores it with
:func:`dancebench.metrics.beats.evaluate`, :func:`summarize` and :func:`markdown_table`
make the side-by-side table.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from dancebench.audio import analyze
from dancebench.metrics.beats import evaluate
from dancebench.plugins.beats import librosa_beats
from synth_data import music
from synth_data import scenarios as registry
from synth_data.tempo import tempo_curve


def world_tracks(*, scenarios=("salsa-test", "belly-test", "tempo-ramp", "mixed", "unknown"),
                 seeds=(0, 1, 2), preset="default", sweep_bpm=(60, 90, 120, 150, 185, 200),
                 sweep_genres=("salsa", "belly", "rock", "waltz"), sweep_s=20.0):
    """Music with its truth from the world: scenario tracks and a constant-tempo sweep.

    Scenarios are built in memory exactly as ``dancebench generate`` seeds them (the
    scenario stream of ``SeedSequence(seed)``); the sweep renders
    :func:`synth_data.music.render` at each tempo for each genre and seed.

    Parameters
    ----------
    scenarios : sequence of str
        Registered scenario names.
    seeds : sequence of int
        Root seeds.
    preset : str
        Preset of the scenarios.
    sweep_bpm : sequence of float
        Tempi of the constant-tempo sweep (empty for none).
    sweep_genres : sequence of str
        Genres of the sweep.
    sweep_s : float
        Length of each sweep track in seconds.

    Yields
    ------
    track : dict
        ``name``, ``seed``, ``audio`` (N,), ``sr``, ``beats`` (B,), ``tempo`` (K, 2) and
        ``genres`` (list of ``(start_s, end_s, genre)``).
    """
    for seed in seeds:
        for name in scenarios:
            made = registry.build(name, preset=preset, seed=seed)
            yield {"name": name, "seed": seed, "audio": made.audio, "sr": made.sample_rate,
                   "beats": made.beats[:, 0], "tempo": made.tempo, "genres": made.genres}
        for genre in sweep_genres:
            for bpm in sweep_bpm:
                curve = tempo_curve("constant", float(bpm), sweep_s)
                audio, beats = music.render(genre, curve, duration_s=sweep_s,
                                            rng=[int(seed), int(bpm), len(genre)])
                yield {"name": f"{genre}@{bpm:g}", "seed": seed, "audio": audio, "sr": 16000,
                       "beats": beats[:, 0], "tempo": curve,
                       "genres": [(0.0, sweep_s, genre)]}


def measure(tracks, *, compare=True):
    """Analyse tracks with :func:`dancebench.audio.analyze` and score them (and librosa).

    Parameters
    ----------
    tracks : iterable of dict
        As yielded by :func:`world_tracks`.
    compare : bool
        Also score ``librosa.beat.beat_track`` on the same audio.

    Returns
    -------
    rows : list of OrderedDict
        Per track: ``name``, ``seed``, ``duration_s``, ``tracker`` ("dancebench" or
        "librosa"), the :func:`evaluate` scores and ``realtime_x`` (audio seconds per
        second of compute, tempo and beats).
    """
    rows = []
    for track in tracks:
        result = analyze(track["audio"], track["sr"])
        runs = [("dancebench", result.beats, result.tempo_bpm, result.tempo_curve,
                 result.seconds)]
        if compare:
            lib_beats, lib_bpm, lib_seconds = librosa_beats(track["audio"], track["sr"])
            runs.append(("librosa", lib_beats, lib_bpm, None, lib_seconds))
        for tracker, beats, bpm, curve, seconds in runs:
            row = OrderedDict([("name", track["name"]), ("seed", track["seed"]),
                               ("duration_s", result.duration_s), ("tracker", tracker)])
            row.update(evaluate(track["beats"], beats, track["tempo"], estimated_bpm=bpm,
                                estimated_curve=curve))
            row["realtime_x"] = result.duration_s / max(seconds, 1e-9)
            rows.append(row)
    return rows


def summarize(rows):
    """Mean scores per scenario group and tracker (sweep tracks grouped as "sweep").

    Parameters
    ----------
    rows : list of dict
        From :func:`measure`.

    Returns
    -------
    summary : list of OrderedDict
        Per (group, tracker): ``group``, ``tracker``, ``n`` and the mean of every
        numeric score, ``realtime_x`` as the median.
    """
    groups = OrderedDict()
    for row in rows:
        group = "sweep" if "@" in row["name"] else row["name"]
        groups.setdefault((group, row["tracker"]), []).append(row)
    summary = []
    for (group, tracker), members in groups.items():
        out = OrderedDict([("group", group), ("tracker", tracker), ("n", len(members))])
        for key in ("f_measure", "cmlt", "amlt", "cemgil", "acc1", "acc2",
                    "local_tempo_within"):
            values = [float(m[key]) for m in members if key in m]
            if values:
                out[key] = float(np.mean(values))
        out["realtime_x"] = float(np.median([m["realtime_x"] for m in members]))
        summary.append(out)
    return summary


def markdown_table(summary):
    """The side-by-side table of :func:`summarize` as Markdown text."""
    keys = ["group", "tracker", "n", "f_measure", "cmlt", "amlt", "cemgil", "acc1", "acc2",
            "local_tempo_within", "realtime_x"]
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in summary:
        cells = [row.get(k, "") for k in keys]
        lines.append("| " + " | ".join(f"{c:.3f}" if isinstance(c, float) else str(c)
                                       for c in cells) + " |")
    return "\n".join(lines)
