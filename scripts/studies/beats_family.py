"""Beat and tempo tracking on the world's music family, at development seeds only.

Renders ``--n`` tracks of the music family (:func:`synth_data.music.render` with a style
from :func:`synth_data.music.draw_style`): genre uniform over salsa, belly and the
unknown styles, tempo uniform in ``--draw-bpm`` (60-200 BPM, the world family's range,
unless told; the world renders 40-300 BPM, so the draw may reach past the family), half
of the tracks at a constant tempo and half with a slow ``drift``
(:func:`synth_data.tempo.tempo_curve`), length uniform in 20-30 s. Each track is analysed
by :func:`dancebench.audio.analyze` and by librosa's tracker
(:func:`dancebench.plugins.beats.librosa_beats`) and scored with
:func:`dancebench.metrics.beats.evaluate` (mir_eval). Also white noise, pink noise and
silence clips, where the right answer is "no beat". ``--bpm-min``/``--bpm-max`` set
the tracker's tempo range (``analyze``'s defaults unless told) for every clip; the
"edge" row gathers the tracks whose tempo curve leaves 60-200 BPM.

Printed: Acc1, Acc2, beat F and the "no beat" rate, ours / librosa's, overall and per
meter, chord_every, swing, tempo band, genre and tempo curve; the worst tracks; the
"no beat" rate on the noise clips; our confidence on music and on noise.

With ``--scenario NAME`` the music tracks are instead the bench's own recordings of that
scenario (``unknown``, ``mixed``, ``tempo-ramp``, ...; :func:`synth_data.scenarios.build`
at the ``default`` preset, ``--duration-s`` long, 60 s as in the default bench), one per
world seed ``first_seed + i``: the family card's draw, the style's own defaults (a
``style=None`` section plays the genre's native meter, straight unless the genre swings).

With ``--paper SEED ...`` also the world's old music (the paper card) of
:func:`dancebench.studies.beats.world_tracks` at those seeds: the constant-tempo sweep
(salsa, belly, rock, waltz at 60-200 BPM) and the scenario tracks, ours only.

Seeds: track ``i`` draws everything from ``np.random.default_rng([first_seed, i])``;
``first_seed`` must be a development seed (0-9999, :data:`dancebench.bench.seeds.DEV_SEEDS`)
-- report seeds are never used for tuning.

Usage (a few minutes on one core)::

    nice -n 10 python scripts/studies/beats_family.py --n 48 --first-seed 100
    nice -n 10 python scripts/studies/beats_family.py --n 48 --first-seed 300 \
        --draw-bpm 50 230 --bpm-min 60 --bpm-max 200 --no-librosa
    nice -n 10 python scripts/studies/beats_family.py --n 120 --first-seed 100 \
        --scenario unknown --noise 0
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import numpy as np

from dancebench.audio import SAMPLE_RATE, analyze
from dancebench.bench.seeds import DEV_SEEDS
from dancebench.metrics.beats import evaluate
from dancebench.plugins.beats import librosa_beats
from dancebench.studies.beats import world_tracks
from synth_data import music, scenarios
from synth_data.tempo import DRIFT_DEPTH, tempo_curve

GENRES = ("salsa", "belly", *music.UNKNOWN_STYLES)
BPM_RANGE = (60.0, 200.0)
DURATION_S = (20.0, 30.0)
BANDS = ((0, 60), (60, 90), (90, 120), (120, 160), (160, 200), (200, 400))


def family_track(first_seed, index, bpm_range=BPM_RANGE):
    """One track of the family: (audio, reference beats, tempo curve, description)."""
    rng = np.random.default_rng([first_seed, index])
    genre = GENRES[int(rng.integers(len(GENRES)))]
    style = music.draw_style(genre, rng)
    bpm = float(rng.uniform(*bpm_range))
    duration = float(rng.uniform(*DURATION_S))
    kind = "drift" if index % 2 else "constant"
    curve = tempo_curve(kind, bpm, duration, depth=DRIFT_DEPTH if kind == "drift" else None,
                        rng=rng)
    audio, beats = music.render(genre, curve, duration_s=duration, sample_rate=SAMPLE_RATE,
                                first_beat_s=float(rng.uniform(0.0, 1.0)), rng=rng,
                                style=style)
    info = {"index": index, "genre": genre, "bpm": bpm, "curve": kind, "duration_s": duration,
            **style}
    return audio.astype(np.float32), beats[:, 0], curve, info


def scenario_track(name, seed, duration_s):
    """The bench's recording of scenario ``name`` at world ``seed``, as :func:`family_track`."""
    track = scenarios.build(name, preset="default", seed=seed, duration_s=duration_s)
    if track.sample_rate != SAMPLE_RATE:
        raise SystemExit(f"scenario {name} renders at {track.sample_rate} Hz, not {SAMPLE_RATE}")
    genre = track.config.get("style") or track.genres[0][2]
    spec = music.GENRES.get(genre, {"meter": "?"})
    info = {"index": seed, "genre": genre, "bpm": float(np.median(track.tempo[:, 1])),
            "curve": name, "duration_s": duration_s, "meter": spec["meter"],
            "chord_every": "own", "swing": spec.get("swing", 0.0)}
    return track.audio.astype(np.float32), track.beats[:, 0], track.tempo, info


def noise_clip(kind, first_seed, index, duration_s=20.0):
    """White or pink noise, or silence, of ``duration_s``."""
    rng = np.random.default_rng([first_seed, 1_000_000 + index])
    n = int(duration_s * SAMPLE_RATE)
    if kind == "silence":
        return np.zeros(n, dtype=np.float32)
    white = rng.standard_normal(n)
    if kind == "pink":
        spectrum = np.fft.rfft(white)
        spectrum[1:] /= np.sqrt(np.arange(1, len(spectrum)))
        white = np.fft.irfft(spectrum, n)
    return (0.5 * white / np.max(np.abs(white))).astype(np.float32)


def groups(info):
    """The table rows a track belongs to."""
    band = next(f"{lo}-{hi}" for lo, hi in BANDS if info["bpm"] <= hi)
    low, high = info.get("curve_bpm", (info["bpm"], info["bpm"]))
    edge = ["edge (curve leaves 60-200)"] if low < 60 or high > 200 else []
    return ["overall", f"meter {info['meter']}", f"chord_every {info['chord_every']}",
            f"swing {'yes' if info['swing'] > 0 else 'no'}", f"bpm {band}",
            f"genre {info['genre']}", f"curve {info['curve']}", *edge]


def table(rows):
    """Print the per-group means, ours / librosa."""
    grouped = defaultdict(list)
    for row in rows:
        for name in groups(row["info"]):
            grouped[name].append(row)
    print(f"{'group':24s} {'n':>3s}  {'Acc1':>11s}  {'Acc2':>11s}  {'beat F':>11s}  "
          f"{'no beat':>11s}")
    for name in sorted(grouped, key=lambda g: (g != "overall", g)):
        members = grouped[name]
        cells = []
        for key in ("acc1", "acc2", "f_measure", "no_beat"):
            ours = np.mean([r["ours"][key] for r in members])
            lib = np.mean([r["librosa"][key] for r in members]) if "librosa" in members[0] \
                else float("nan")
            cells.append(f"{ours:5.3f}/{lib:5.3f}")
        print(f"{name:24s} {len(members):3d}  " + "  ".join(cells))


def paper_table(seeds, limits):
    """Print Acc1, beat F and the misses on the old music of ``world_tracks``."""
    rows = []
    for track in world_tracks(seeds=seeds):
        result = analyze(track["audio"], track["sr"], **limits)
        rows.append((track["name"], track["seed"],
                     score(result.beats, result.tempo_bpm, result.tempo_curve,
                           track["beats"], track["tempo"])))
    print(f"\nold music (paper card), seeds {seeds}:")
    for label, keep in (("sweep", lambda n: "@" in n), ("scenarios", lambda n: "@" not in n)):
        part = [r for r in rows if keep(r[0])]
        misses = [f"{n} seed {s} ({o['bpm'] or 0:.1f} BPM, F {o['f_measure']:.2f})"
                  for n, s, o in part if not o["acc1"] or o["f_measure"] < 0.9]
        print(f"  {label:9s} {len(part):3d}  Acc1 {np.mean([o['acc1'] for *_, o in part]):.3f}"
              f"  F {np.mean([o['f_measure'] for *_, o in part]):.3f}  misses: "
              f"{', '.join(misses) or 'none'}")


def score(beats, bpm, curve, ref_beats, ref_curve):
    """Acc1, Acc2, beat F and "no beat" of one tracker's output on one track."""
    scores = evaluate(ref_beats, beats, ref_curve, estimated_bpm=bpm,
                      estimated_curve=curve if len(curve) else None)
    return {"acc1": float(scores["acc1"]), "acc2": float(scores["acc2"]),
            "f_measure": scores["f_measure"], "no_beat": float(bpm is None),
            "bpm": bpm}


def main(argv=None):
    """Run the study and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=48, help="music tracks")
    parser.add_argument("--noise", type=int, default=20, help="clips of each noise kind")
    parser.add_argument("--first-seed", type=int, default=100, help="a development seed")
    parser.add_argument("--no-librosa", action="store_true")
    parser.add_argument("--json", help="write every row to this file")
    parser.add_argument("--paper", type=int, nargs="*", default=[],
                        help="also the old music of world_tracks at these seeds")
    parser.add_argument("--bpm-min", type=float, help="the tracker's lowest tempo")
    parser.add_argument("--bpm-max", type=float, help="the tracker's highest tempo")
    parser.add_argument("--draw-bpm", type=float, nargs=2, default=BPM_RANGE,
                        metavar=("LO", "HI"), help="the family's tempo draw (BPM)")
    parser.add_argument("--crop-s", type=float,
                        help="keep only each track's first CROP_S seconds (short takes)")
    parser.add_argument("--scenario", help="the bench's recordings of this scenario instead "
                        "of the family's tracks (one per world seed)")
    parser.add_argument("--duration-s", type=float, default=60.0,
                        help="length of a --scenario recording (default bench: 60 s)")
    parser.add_argument("--options", default="{}",
                        help="JSON of analyze() keyword options, e.g. "
                             "'{\"onset_options\": {\"n_groups\": 2}}'")
    args = parser.parse_args(argv)
    limits = {key: value for key, value in (("bpm_min", args.bpm_min),
                                            ("bpm_max", args.bpm_max)) if value is not None}
    limits.update(json.loads(args.options))
    last = args.first_seed + args.n - 1 if args.scenario else args.first_seed
    if any(seed not in DEV_SEEDS for seed in [args.first_seed, last, *args.paper]):
        parser.error("a report seed was given; studies use "
                     f"development seeds {DEV_SEEDS.start}-{DEV_SEEDS.stop - 1}")
    began = time.perf_counter()
    rows, ours_s, audio_s = [], 0.0, 0.0
    for i in range(args.n):
        if args.scenario:
            audio, ref_beats, ref_curve, info = scenario_track(args.scenario, args.first_seed + i,
                                                               args.duration_s)
        else:
            audio, ref_beats, ref_curve, info = family_track(args.first_seed, i, args.draw_bpm)
        if args.crop_s:
            audio = audio[:int(args.crop_s * SAMPLE_RATE)]
            ref_beats = ref_beats[ref_beats < args.crop_s]
            ref_curve = ref_curve[ref_curve[:, 0] < args.crop_s]
        info["curve_bpm"] = [float(ref_curve[:, 1].min()), float(ref_curve[:, 1].max())]
        result = analyze(audio, SAMPLE_RATE, **limits)
        ours_s += result.seconds
        audio_s += result.duration_s
        row = {"info": info, "ours": score(result.beats, result.tempo_bpm, result.tempo_curve,
                                           ref_beats, ref_curve)}
        row["ours"]["confidence"] = result.confidence
        row["ours"]["reason"] = result.reason
        if not args.no_librosa:
            lib_beats, lib_bpm, _ = librosa_beats(audio, SAMPLE_RATE)
            row["librosa"] = score(lib_beats, lib_bpm, np.zeros((0, 2)), ref_beats, ref_curve)
        rows.append(row)
    table(rows)
    print("\nworst tracks (ours):")
    for row in sorted(rows, key=lambda r: r["ours"]["f_measure"])[:10]:
        info, ours = row["info"], row["ours"]
        est = "none" if ours["bpm"] is None else f"{ours['bpm']:.1f}"
        print(f"  #{info['index']:<3d} {info['genre']:6s} {info['meter']:4s} "
              f"chords {str(info['chord_every']):9s} swing {info['swing']:.2f} "
              f"{info['curve']:8s} {info['bpm']:6.1f} BPM -> {est:>6s}  "
              f"F {ours['f_measure']:.3f}  conf {ours['confidence']:.3f}")
    if args.noise:
        print("\nnoise clips (20 s): 'no beat' rate ours / librosa; our confidence")
    noise_rows = []
    for kind in ("white", "pink", "silence") if args.noise else ():
        ours, lib, conf = [], [], []
        for i in range(args.noise):
            clip = noise_clip(kind, args.first_seed, i)
            result = analyze(clip, SAMPLE_RATE, **limits)
            ours.append(result.tempo_bpm is None)
            conf.append(result.confidence)
            if not args.no_librosa:
                lib.append(librosa_beats(clip, SAMPLE_RATE)[1] is None)
            noise_rows.append({"kind": kind, "no_beat": bool(ours[-1]), "confidence": conf[-1]})
        print(f"  {kind:8s} {args.noise:3d}  {np.mean(ours):5.3f}/"
              f"{np.mean(lib) if lib else float('nan'):5.3f}  confidence max {np.max(conf):.3f}")
    if args.paper:
        paper_table(args.paper, limits)
    music_conf = [r["ours"]["confidence"] for r in rows]
    print(f"\nconfidence on music: min {np.min(music_conf):.3f}, median "
          f"{np.median(music_conf):.3f}")
    print(f"ours: {audio_s / max(ours_s, 1e-9):.0f}x real time (tempo and beats, this "
          f"machine's load); study took {time.perf_counter() - began:.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"music": rows, "noise": noise_rows}, f, indent=1, default=str)


if __name__ == "__main__":
    main()
