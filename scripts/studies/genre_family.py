"""Genre classification on the world's music family, at development seeds only.

For every world seed the study builds in memory (:func:`synth_data.scenarios.build`,
card ``--card``, default ``family``; nothing rendered) what the bench trains the genre
classifier on, exactly as the bench reads it: the ``salsa-train`` and ``belly-train``
takes' audio cut to their runs of labelled repetitions (``segments.csv``; the lead-in and
the tail are not learnt from) and ``--music`` ``salsa-music`` / ``belly-music`` tracks per
genre (options ``index`` 0 ..), every clip rounded to 16-bit samples as its ``audio.wav``
stores them, as :func:`dancebench.motion.pipeline.train_model` does; it fits a
:class:`dancebench.audio.genre.GenreClassifier` with ``--set`` options and classifies
the same world's held-out ``salsa-test``, ``belly-test``, ``mixed`` and ``tempo-ramp``
tracks and one ``unknown`` track per unseen style (:data:`synth_data.music.UNKNOWN_STYLES`,
option ``style``). All tracks of a seed share its world card (genre tempi, meters, chord
rhythm, swing, timing). Scores: :func:`dancebench.metrics.genre.evaluate` (window
accuracy; on an unknown track, the share of windows rejected as ``unknown``).

Printed: per track kind the mean and worst over the worlds, the worst world, and with
``--stats`` the rejection statistics (margin, occupancy z) per kind.

Seeds: ``--seeds`` of the family must be development seeds (0-9999,
:data:`dancebench.bench.seeds.DEV_SEEDS`) -- report seeds are never used for tuning. The
``paper`` card is one named world, not a draw of the family; any seed may be given with
it (the bench runs it on its first report seed), to diagnose, never to choose a
threshold.

Usage (default-preset lengths; about 10 s of CPU per world, the first run builds the
audio too)::

    nice -n 10 python scripts/studies/genre_family.py --seeds 100-111
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from dancebench.audio.genre import GenreClassifier
from dancebench.bench.seeds import DEV_SEEDS
from dancebench.metrics.genre import evaluate
from dancebench.motion.pipeline import _genre_runs
from synth_data import music
from synth_data.scenarios import build

KINDS = ("salsa-test", "belly-test", "mixed", "tempo-ramp",
         *(f"unknown:{s}" for s in music.UNKNOWN_STYLES))


def seed_list(text):
    """Seeds from ``A-B`` (inclusive) or ``A,B,C``."""
    if "-" in text:
        low, high = (int(x) for x in text.split("-"))
        return list(range(low, high + 1))
    return [int(x) for x in text.split(",")]


def pcm16(audio):
    """The samples as the take's ``audio.wav`` stores them (16-bit PCM, read as float32)."""
    return (np.round(np.clip(np.asarray(audio, dtype=float), -1.0, 1.0) * 32767)
            / 32768).astype(np.float32)


def audio_of(name, seed, duration_s, card="family", cache=None, **options):
    """Audio (16-bit), rate, reference genre intervals and segments of a built scenario.

    The segments are ``(figure, genre, start_frame, end_frame)`` and the video rate
    (empty and 0 for a music track). With ``cache`` (a folder) they are kept in
    ``cache/SEED-NAME-OPTIONS.npz`` and read back on the next run, so that a study of
    classifier options builds nothing.
    """
    label = "-".join([str(seed), card, name, *map(str, options.values()), f"{duration_s:g}"])
    path = Path(cache) / f"{label}.npz" if cache else None
    if path is None or not path.exists():
        made = build(name, preset="default", seed=seed, duration_s=float(duration_s),
                     card=card, **options)
        segments = getattr(made, "segments", [])
        data = {"audio": pcm16(made.audio), "sr": made.sample_rate,
                "fps": float(getattr(made, "fps", 0.0)) if segments else 0.0,
                "genres": np.array([[str(x) for x in g] for g in made.genres]),
                "segments": np.array([[str(x) for x in s] for s in segments]).reshape(-1, 4)}
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            np.savez(path, **data)
    else:
        with np.load(path, allow_pickle=False) as stored:
            data = {k: stored[k] for k in stored.files}
    genres = [(float(a), float(b), str(g)) for a, b, g in data["genres"]]
    segments = [(f, g, int(a), int(b)) for f, g, a, b in data["segments"]]
    return data["audio"], int(data["sr"]), genres, segments, float(data["fps"])


def training_audio(seed, args):
    """The bench's genre training clips of a world: (clips, labels, rate).

    Each training take's runs of labelled repetitions
    (:func:`dancebench.motion.pipeline._genre_runs`) and its genre's music tracks.
    """
    tracks, labels = [], []
    for genre in ("salsa", "belly"):
        audio, sr, _, segments, fps = audio_of(f"{genre}-train", seed, args.train_s,
                                               args.card, args.cache)
        runs, names = _genre_runs(audio, sr, segments, fps)
        tracks += runs
        labels += names
        for i in range(args.music):
            audio, sr, *_ = audio_of(f"{genre}-music", seed, args.music_s, args.card,
                                     args.cache, index=i)
            tracks.append(audio)
            labels.append(genre)
    return tracks, labels, sr


def world(seed, args, options):
    """Train on one world's training audio, score its held-out tracks: rows per kind."""
    tracks, labels, sr = training_audio(seed, args)
    classifier = GenreClassifier(**options).fit(tracks, labels, sr)
    rows = []
    for kind in args.kinds:
        name, _, style = kind.partition(":")
        extra = {"style": style} if style else {}
        length = args.test_s if name.endswith("-test") else args.track_s
        audio, sr, reference, _, _ = audio_of(name, seed, length, args.card, args.cache,
                                              **extra)
        windows = classifier.predict_windows(audio, sr)
        scores = evaluate(reference, windows, known_genres=classifier.genres_)
        row = {"seed": seed, "kind": kind, **scores,
               "labels": {g: sum(w[2] == g for w in windows)
                          for g in [*classifier.genres_, "unknown"]}}
        if args.stats:
            stats = classifier.rejection_statistics(audio, sr)
            centres = [(w[0] + w[1]) / 2 for w in windows]
            truth = [next((g for a, b, g in reference if a <= c < b), None) for c in centres]
            stats["expected"] = [None if t is None else t if t in classifier.genres_
                                 else "unknown" for t in truth]
            row["margin_scale"] = classifier.margin_scale_
            row["stats"] = {k: list(map(str, v)) if k in ("genre", "expected")
                            else [float(x) for x in v] for k, v in stats.items()}
        rows.append(row)
    return rows


def table(rows):
    """Print mean, worst and the worst world per track kind."""
    by_kind = defaultdict(list)
    for row in rows:
        by_kind[row["kind"]].append(row)
    print(f"{'kind':18s} {'n':>3s} {'mean':>6s} {'worst':>6s} worst seed  labels (worst)")
    for kind in KINDS:
        if kind not in by_kind:
            continue
        part = by_kind[kind]
        acc = np.array([r["window_accuracy"] for r in part])
        worst = part[int(np.argmin(acc))]
        print(f"{kind:18s} {len(part):3d} {acc.mean():6.3f} {acc.min():6.3f} "
              f"{worst['seed']:10d}  {worst['labels']}")
    known = [r["window_accuracy"] for r in rows if not r["kind"].startswith("unknown")]
    unknown = [r["window_accuracy"] for r in rows if r["kind"].startswith("unknown")]
    for name, part in (("known (all)", known), ("unknown (all)", unknown)):
        if part:
            print(f"{name:18s} {len(part):3d} {np.mean(part):6.3f} {np.min(part):6.3f}")


def sweep(rows, llrs, shares, occupancies, copies=(np.inf,)):
    """Print window accuracy under other thresholds, from the stored statistics.

    Exact for the thresholds (the statistics do not depend on them); the smoothing and
    everything else are those the rows were measured with.
    """
    print(f"{'reject_llr':>10s} {'share':>5s} {'occupancy':>9s} {'copies':>6s}  "
          "known mean/worst  unknown mean/worst  worst kind")
    rules = list(itertools.product(llrs, shares, occupancies, copies))
    for llr, share, occupancy, copy in rules:
        accuracy = defaultdict(list)
        for row in rows:
            st = row["stats"]
            margin, z = np.array(st["margin"]), np.array(st["occupancy_z"])
            low = (margin < llr) | (np.array(st["margin_share"]) < share)
            far = (z > occupancy) & (np.array(st["occupancy_copies_z"]) > copy)
            label = np.where(low | far, "unknown", np.array(st["genre"]))
            keep = np.array([e != "None" for e in st["expected"]])
            right = label[keep] == np.array(st["expected"])[keep]
            accuracy[row["kind"]].append(right.mean())
        known = [a for k, v in accuracy.items() if not k.startswith("unknown") for a in v]
        unknown = [a for k, v in accuracy.items() if k.startswith("unknown") for a in v]
        worst = min(accuracy, key=lambda k: np.mean(accuracy[k]))
        print(f"{llr:10.2f} {share:5.2f} {occupancy:9.2f} {copy:6.2f}  "
              f"{np.mean(known):6.3f}/{np.min(known):5.3f}"
              f"      {np.mean(unknown):6.3f}/{np.min(unknown):5.3f}       {worst} "
              f"{np.mean(accuracy[worst]):.3f}")
    if len(rules) == 1:  # one rule: its table per kind
        for kind in KINDS:
            if kind in accuracy:
                print(f"  {kind:18s} {np.mean(accuracy[kind]):6.3f} "
                      f"{np.min(accuracy[kind]):6.3f}")


def main(argv=None):
    """Run the study and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=seed_list, default=seed_list("100-111"),
                        help="development world seeds, A-B or A,B,C")
    parser.add_argument("--card", default="family", choices=("family", "paper"),
                        help="world card of every seed (paper: the paper's world, whose "
                        "music still varies with the seed)")
    parser.add_argument("--train-s", type=float, default=20.0)
    parser.add_argument("--music", type=int, default=3)
    parser.add_argument("--music-s", type=float, default=20.0)
    parser.add_argument("--test-s", type=float, default=20.0)
    parser.add_argument("--track-s", type=float, default=60.0)
    parser.add_argument("--kinds", nargs="*", default=list(KINDS))
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=JSON",
                        help="GenreClassifier options, e.g. reject_llr=5")
    parser.add_argument("--stats", action="store_true",
                        help="also the rejection statistics per track")
    parser.add_argument("--json", help="write every row to this file")
    parser.add_argument("--cache", help="folder keeping the built audio between runs")
    parser.add_argument("--sweep", metavar="JSON",
                        help="instead of measuring, sweep the thresholds over the rows of a "
                        "--stats --json run")
    parser.add_argument("--llr", type=float, nargs="*", default=[3, 4, 5, 6, 7, 8])
    parser.add_argument("--share", type=float, nargs="*", default=[0.0, 0.5, 0.6])
    parser.add_argument("--occupancy", type=float, nargs="*", default=[2.0, 2.25, 2.5, 3.0])
    parser.add_argument("--copies", type=float, nargs="*", default=[1.5, 2.0, np.inf],
                        help="reject_occupancy_copies values (0: the occupancy test of "
                        "the clips alone)")
    args = parser.parse_args(argv)
    if args.sweep:
        with open(args.sweep) as handle:
            sweep(json.load(handle), args.llr, args.share, args.occupancy, args.copies)
        return
    if args.card == "family" and any(seed not in DEV_SEEDS for seed in args.seeds):
        parser.error("a report seed was given; studies use "
                     f"development seeds {DEV_SEEDS.start}-{DEV_SEEDS.stop - 1}")
    options = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    rows = []
    for seed in args.seeds:
        began = time.process_time()
        part = world(seed, args, options)
        rows += part
        print(f"seed {seed}: " + ", ".join(f"{r['kind']} {r['window_accuracy']:.3f}"
                                           for r in part)
              + f" ({time.process_time() - began:.0f} s)", flush=True)
    table(rows)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=1, default=float)


if __name__ == "__main__":
    main()
