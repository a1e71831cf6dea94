"""Beat and tempo tracking on recorded-sounding music, per style, at development seeds only.

Renders ``--per-style`` tracks of every style of :data:`synth_data.arrangement.STYLES`
at ``--realism`` (``lab`` unless told; :func:`synth_data.music.render`), each with a
style from :func:`synth_data.music.draw_style` (meter, harmony, swing, timing), a tempo
uniform in 60-200 BPM, constant for even tracks and a slow ``drift`` for odd ones, and a
length uniform in 20-30 s. Each track is analysed by :func:`dancebench.audio.analyze`
and librosa's tracker (:func:`dancebench.audio.peers.librosa_beats`) and scored with
:func:`dancebench.metrics.beats.evaluate` (mir_eval), as ``beats_family.py`` does. The
``rubato`` style has no pulse: its row is the "no beat" rate, the right answer (it has
no ``studio`` rendering and is left out there).

Printed: per style, Acc1, beat F and the "no beat" rate, ours / librosa; the render cost
(CPU seconds of this process and of FluidSynth per second of audio) and our analysis
speed (CPU time of :func:`~dancebench.audio.analyze`, as a multiple of real time).
``--cache DIR`` keeps every rendered track in ``DIR`` (the world is deterministic in its
seed), so the tracker can be changed and scored again in seconds; ``--options`` passes
keyword options to ``analyze`` (side-by-side runs of a setting).

Seeds: track ``i`` of style ``s`` draws from ``np.random.default_rng([first_seed, s, i])``;
``first_seed`` must be a development seed (0-9999).

Usage::

    nice -n 10 python scripts/studies/beats_recorded.py --per-style 6 --first-seed 100
    nice -n 10 python scripts/studies/beats_recorded.py --per-style 6 --first-seed 100 \
        --cache /tmp/lab-tracks --no-librosa --options '{"beat_options": {"octave_ratio": 0.75}}'
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path

import numpy as np
from beats_family import score

from dancebench.audio import SAMPLE_RATE, analyze
from dancebench.bench.seeds import DEV_SEEDS
from dancebench.plugins.beats import librosa_beats
from synth_data import arrangement, music
from synth_data.tempo import DRIFT_DEPTH, tempo_curve

BPM_RANGE = (60.0, 200.0)
DURATION_S = (20.0, 30.0)


def _cpu():
    """CPU seconds of this process and its finished children (FluidSynth)."""
    child = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + child.ru_utime + child.ru_stime


def cached_track(cache, first_seed, s, index, realism):
    """:func:`track`, read from (or first written to) the directory ``cache`` if given.

    The world is deterministic in its seed, so a rendering can be reused while the
    tracker changes; the render cost of a cached track is 0.
    """
    if cache is None:
        return track(first_seed, s, index, realism)
    path = Path(cache) / f"{realism}-{first_seed}-{s}-{index}.npz"
    if path.exists():
        with np.load(path, allow_pickle=False) as data:
            info = json.loads(str(data["info"]))
            return data["audio"], data["beats"], data["curve"], info, 0.0
    audio, beats, curve, info, cost = track(first_seed, s, index, realism)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".part.npz")
    np.savez(partial, audio=audio, beats=beats, curve=curve, info=json.dumps(info, default=str))
    os.replace(partial, path)
    return audio, beats, curve, info, cost


def track(first_seed, s, index, realism):
    """One track: (audio, reference beats, tempo curve, description, render CPU s)."""
    genre = arrangement.STYLES[s]
    rng = np.random.default_rng([first_seed, s, index])
    style = music.draw_style("salsa" if genre == music.RUBATO else genre, rng)
    bpm = float(rng.uniform(*BPM_RANGE))
    duration = float(rng.uniform(*DURATION_S))
    kind = "drift" if index % 2 else "constant"
    curve = tempo_curve(kind, bpm, duration, depth=DRIFT_DEPTH if kind == "drift" else None,
                        rng=rng)
    began = _cpu()
    audio, beats = music.render(genre, curve, duration_s=duration, sample_rate=SAMPLE_RATE,
                                first_beat_s=float(rng.uniform(0.0, 1.0)), rng=rng,
                                style=style, realism=realism)
    info = {"genre": genre, "index": index, "bpm": bpm, "curve": kind, "duration_s": duration,
            **style}
    return audio.astype(np.float32), beats[:, 0], curve, info, _cpu() - began


def main(argv=None):
    """Run the study and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-style", type=int, default=6)
    parser.add_argument("--first-seed", type=int, default=100, help="a development seed")
    parser.add_argument("--realism", default="lab", choices=music.REALISMS)
    parser.add_argument("--styles", nargs="*", default=list(arrangement.STYLES))
    parser.add_argument("--json", help="write every row to this file")
    parser.add_argument("--cache", help="directory of rendered tracks, reused between runs")
    parser.add_argument("--no-librosa", action="store_true", help="skip librosa's tracker")
    parser.add_argument("--options", default="{}",
                        help="JSON of analyze() keyword options, e.g. "
                             "'{\"onset_options\": {\"mu\": 10}}'")
    args = parser.parse_args(argv)
    if args.first_seed not in DEV_SEEDS:
        parser.error(f"studies use development seeds {DEV_SEEDS.start}-{DEV_SEEDS.stop - 1}")
    if args.realism == "studio" and music.RUBATO in args.styles:  # synthesised: no rubato
        args.styles.remove(music.RUBATO)
    options = json.loads(args.options)
    rows, render_s, audio_s, analyse_s = [], 0.0, 0.0, 0.0
    for name in args.styles:
        s = arrangement.STYLES.index(name)
        for i in range(args.per_style):
            audio, ref, curve, info, cost = cached_track(args.cache, args.first_seed, s, i,
                                                         args.realism)
            render_s += cost
            audio_s += info["duration_s"]
            began = time.process_time()
            result = analyze(audio, SAMPLE_RATE, **options)
            analyse_s += time.process_time() - began
            lib_beats, lib_bpm = (np.zeros(0), None) if args.no_librosa else \
                librosa_beats(audio, SAMPLE_RATE)[:2]
            if name == music.RUBATO:  # no reference beats: only "no beat" is scored
                nan = {"acc1": np.nan, "f_measure": np.nan}
                row = {"info": info, "ours": {**nan, "no_beat": float(result.tempo_bpm is None)},
                       "librosa": {**nan, "no_beat": float(lib_bpm is None)}}
            else:
                row = {"info": info, "ours": score(result.beats, result.tempo_bpm,
                                                   result.tempo_curve, ref, curve),
                       "librosa": score(lib_beats, lib_bpm, np.zeros((0, 2)), ref, curve)}
            if args.no_librosa:  # not run: blank, not a score of 0
                row["librosa"] = {"acc1": np.nan, "f_measure": np.nan, "no_beat": np.nan}
            row["ours"]["confidence"] = result.confidence
            rows.append(row)
            est = "none" if result.tempo_bpm is None else f"{result.tempo_bpm:.1f}"
            print(f"  {name:7s} #{i} {info['meter']:4s} {info['curve']:8s} {info['bpm']:6.1f} "
                  f"BPM -> {est:>6s}  F {row['ours']['f_measure']:.3f} / librosa "
                  f"{row['librosa']['f_measure']:.3f}  conf {result.confidence:.1f}", flush=True)
    print(f"\n{args.realism}: {'style':8s} {'n':>2s}  {'Acc1':>11s}  {'beat F':>11s}  "
          f"{'no beat':>11s}   (ours/librosa)")
    pulse = [r for r in rows if r["info"]["genre"] != music.RUBATO]
    mean = np.nanmean if not pulse else np.mean
    for name in [*args.styles, "all pulse"]:
        members = pulse if name == "all pulse" else \
            [r for r in rows if r["info"]["genre"] == name]
        if not members:
            continue
        cells = [f"{mean([r['ours'][k] for r in members]):5.3f}/"
                 f"{mean([r['librosa'][k] for r in members]):5.3f}"
                 for k in ("acc1", "f_measure", "no_beat")]
        print(f"{'':6s}{name:9s} {len(members):2d}  " + "  ".join(cells))
    print(f"render cost: {render_s / audio_s:.3f} CPU s per audio s ({audio_s:.0f} s of audio)")
    print(f"analysis: {analyse_s:.2f} CPU s, {audio_s / analyse_s:.0f}x real time")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1, default=str)


if __name__ == "__main__":
    main()
