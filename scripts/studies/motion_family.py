"""Study: the motion side (state counts, beats per figure, hold share) on the world family.

At development seeds only (0-9999; report seeds >= 10000 never tune anything), builds the
family's ``salsa-train`` and ``belly-train`` performances in memory
(:func:`synth_data.scenarios.build`, nothing rendered) and hands the system stand-ins of
what it would read from a capture: the true angles plus Gaussian noise of the size the
tracker leaves (``--noise-deg`` on rotations and hinges, ``--noise-mm`` on the root
translation), the labelled segments, and the true beats jittered by ``--jitter-ms`` as
the detected beats. The figure models are prepared as
:func:`dancebench.motion.pipeline.train_model` does (repetitions, state rule, figure
timing) and compared with the world's
truth (``Performance.keyposes``): per (genre, group) the selected state count against the
key-pose count (a hit is within 2; ``--rule`` picks the state rule, ``saturation``
sweeps and is slow), per figure the beats found against the true beats,
and the hold share estimated from the motion against the world's, broken down by hold
share band and by beats per figure.

Two further stand-ins make the study predict the bench. ``--cache DIR`` reads, instead
of building worlds, the bench's cached training takes of the given development seeds
and their APF captures (``DIR/generate``, ``DIR/capture``; run ``dancebench bench
--dev --cache DIR`` first): the real capture, with the true beats jittered as above.
``--measure-noise FILE`` writes, from those cached captures, the power spectrum of the
capture's error (captured minus true angles, Welch's method) per DoF, and
``--noise-model FILE`` then replaces the white noise by Gaussian noise with that
spectrum and each DoF's measured error spread (the capture's errors are temporally
correlated, which white noise of the same size is not), so that many more worlds than
are cached can be studied.

Run (a few minutes on one core)::

    nice -n 10 python scripts/studies/motion_family.py --seeds 0-59 [--rule holds]
        [--noise-deg 3] [--card paper] [--verbose]
    nice -n 10 python scripts/studies/motion_family.py --seeds 100-107 --cache DIR
    nice -n 10 python scripts/studies/motion_family.py --seeds 100-107 --cache DIR \
        --measure-noise noise.npz
    nice -n 10 python scripts/studies/motion_family.py --seeds 0-59 --noise-model noise.npz

The script is harness-side: it reads the world's truth, which system code never does.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.signal import welch

from dancebench.body import GROUPS, Body
from dancebench.io import load_take
from dancebench.metrics.truth import load_truth, load_world
from dancebench.motion import selection
from dancebench.motion.features import group_features
from dancebench.motion.repetitions import hold_share, merge_repetitions, repetitions
from dancebench.motion.timing import figure_timing
from synth_data import scenarios
from synth_data.bodies import default_body_spec

DEV_SEEDS = (0, 9999)
BANDS = ((0.0, 0.0, "0"), (0.0, 0.3, "(0, 0.3]"), (0.3, 0.6, "(0.3, 0.6]"))


def parse_seeds(text):
    """``"0-39"`` or ``"0,3,5"`` -> list of development seeds."""
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds.extend(range(int(lo), int(hi or lo) + 1))
    bad = [s for s in seeds if not DEV_SEEDS[0] <= s <= DEV_SEEDS[1]]
    if bad:
        sys.exit(f"seeds {bad[:5]} are not development seeds {DEV_SEEDS}; report seeds are "
                 "never used for tuning")
    return seeds


def captured_like(perf, body, rng, args):
    """True angles plus capture-sized noise per frame: white, or of the measured spectrum."""
    if args.noise_model:
        return perf.angles + shaped_noise(np.load(args.noise_model), len(perf.angles),
                                          perf.fps, rng)
    scale = np.array([args.noise_mm / 1000 if d.role == "translation"
                      else np.deg2rad(args.noise_deg) for d in body.dofs])
    return perf.angles + scale * rng.standard_normal(perf.angles.shape)


def shaped_noise(model, n_frames, fps, rng):
    """Gaussian noise ``(n_frames, D)`` with the power spectrum and spread of ``model``.

    White noise is coloured in the Fourier domain by the square root of the measured
    power spectral density of each DoF (interpolated to the frame's frequencies), then
    scaled to the DoF's measured error spread.
    """
    white = np.fft.rfft(rng.standard_normal((n_frames, len(model["std"]))), axis=0)
    freqs = np.fft.rfftfreq(n_frames, 1.0 / fps)
    shape = np.stack([np.sqrt(np.interp(freqs, model["freqs"], p)) for p in model["psd"]],
                     axis=1)
    noise = np.fft.irfft(white * shape, n=n_frames, axis=0)
    return noise * model["std"] / np.maximum(noise.std(axis=0), 1e-12)


def cached_takes(cache, seeds, card):
    """``(seed, scenario, take, APF capture)`` of the bench cache's training takes at ``seeds``.

    The newest complete APF capture of each take is used.
    """
    cache, found = Path(cache), {}
    records = sorted((cache / "capture").glob("*/capture.json"), key=lambda p: p.stat().st_mtime)
    for record in records:
        meta = json.loads(record.read_text())
        if meta.get("tracker") != "apf" or meta.get("status") != "complete":
            continue
        take = cache / "generate" / Path(meta["take"]).parent.name / "data"
        world = load_world(take)
        if (world["seed"] in seeds and world["scenario"].endswith("-train")
                and world["card"] == card):
            found[world["seed"], world["scenario"]] = (take, record.parent)
    return [(seed, scenario, *dirs) for (seed, scenario), dirs in sorted(found.items())]


def capture_error(take, capture):
    """Captured minus true angles ``(T, n_dof)`` of one cached take, rotations wrapped."""
    body = load_take(take).body
    err = np.load(Path(capture) / "angles.npy") - load_truth(take)["angles"]
    rotation = np.array([d.role != "translation" for d in body.dofs])
    err[:, rotation] = np.angle(np.exp(1j * err[:, rotation]))
    return err[np.isfinite(err).all(axis=1)]


def measure_noise(takes, path):
    """Write the capture error's spectrum (Welch) and spread per DoF over ``takes``."""
    errors = [capture_error(take, capture) for _, _, take, capture in takes]
    fps = load_take(takes[0][2]).fps
    freqs, psd = welch(np.concatenate(errors), fs=fps, nperseg=128, axis=0)
    std = np.sqrt(np.mean(np.concatenate(errors) ** 2, axis=0))
    np.savez(path, freqs=freqs, psd=psd.T, std=std, fps=fps)
    print(f"capture error over {len(errors)} takes written to {path}; RMS per DoF (deg or mm):")
    body = load_take(takes[0][2]).body
    print("  " + ", ".join(f"{d.name} {v * (1000 if d.role == 'translation' else 57.3):.1f}"
                           for d, v in zip(body.dofs, std, strict=True)))


def band(hold):
    """Name of the hold-share band of ``hold``."""
    for lo, hi, name in BANDS:
        if (hold == 0.0 and hi == 0.0) or lo < hold <= hi:
            return name
    return "other"


def study_angles(seed, angles, segments, body, beats, fps, keyposes, args):
    """Rows ``(seed, figure, group, truth, chosen)`` and figure timings of one take."""
    finite = [seg for seg in segments if np.isfinite(angles[seg[2]:seg[3]]).all()]
    reps = merge_repetitions([(repetitions(angles, finite), "study")])
    chosen, _ = selection.select_states(reps, body, rule=args.rule,
                                        curves=args.rule == "saturation",
                                        states=selection.STATE_RANGE)
    timing = figure_timing(beats, segments, fps)
    rows, timings = [], []
    for figure, (_, seqs) in reps.items():
        truth = keyposes[figure]
        rest = [hold_share([group_features(s, body, g) for s in seqs]) for g in GROUPS]
        rows += [(seed, figure, g, truth, chosen[figure, g]) for g in GROUPS]
        timings.append((seed, figure, truth, timing[figure].beats, len(seqs),
                        float(np.mean(rest))))
    return rows, timings


def study_world(seed, args):
    """Rows and figure timings of one seed's training performances, built in memory."""
    rng = np.random.default_rng([seed, 7])
    rows, timings = [], []
    for genre in ("salsa", "belly"):
        perf = scenarios.build(f"{genre}-train", preset="default", seed=seed,
                               duration_s=args.duration, card=args.card)
        body = Body(perf.body_spec or default_body_spec(), source="drawn body")
        angles = captured_like(perf, body, rng, args)
        beats = np.sort(perf.beats[:, 0] + rng.normal(0, args.jitter_ms / 1000,
                                                      len(perf.beats)))
        r, t = study_angles(seed, angles, perf.segments, body, beats, perf.fps,
                            perf.keyposes, args)
        rows += r
        timings += t
    return rows, timings


def study_cached(seed, take_dir, capture_dir, args):
    """Rows and figure timings of one cached training take and its APF capture."""
    rng = np.random.default_rng([seed, 7])
    take, truth = load_take(take_dir), load_truth(take_dir)
    angles = np.load(Path(capture_dir) / "angles.npy")
    beats = np.sort(truth["beats"][:, 0] + rng.normal(0, args.jitter_ms / 1000,
                                                      len(truth["beats"])))
    return study_angles(seed, angles, take.segments, take.body, beats, take.fps,
                        truth["keyposes"], args)


def table(title, groups):
    """Print hits within 2 and exact per key of ``groups``: key -> list of (hit, exact)."""
    print(f"\n{title}")
    for key in sorted(groups, key=str):
        hits = groups[key]
        print(f"  {key!s:<14} {sum(h for h, _ in hits):3d}/{len(hits):<3d} within 2, "
              f"{sum(e for _, e in hits):3d} exact")


def main(argv=None):
    """Run the study and print its tables."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0-39")
    p.add_argument("--duration", type=float, default=20.0, help="training take length (s)")
    p.add_argument("--noise-deg", type=float, default=2.0)
    p.add_argument("--noise-mm", type=float, default=5.0)
    p.add_argument("--jitter-ms", type=float, default=10.0)
    p.add_argument("--rule", default=selection.RULES[0], choices=selection.RULES)
    p.add_argument("--card", default="family", choices=("family", "paper"))
    p.add_argument("--cache", help="study the bench cache's dev takes and APF captures")
    p.add_argument("--measure-noise", metavar="FILE",
                   help="with --cache: write the capture error's spectrum to FILE")
    p.add_argument("--noise-model", metavar="FILE",
                   help="noise of the spectrum in FILE (--measure-noise), not white")
    p.add_argument("--verbose", action="store_true")
    args = p.parse_args(argv)
    began = time.perf_counter()
    rows, timings = [], []
    seeds = parse_seeds(args.seeds)
    if args.cache:
        takes = cached_takes(args.cache, set(seeds), args.card)
        if not takes:
            sys.exit(f"{args.cache}: no cached APF captures of training takes at seeds "
                     f"{args.seeds} ({args.card} card); run `dancebench bench --dev` first")
        if args.measure_noise:
            measure_noise(takes, args.measure_noise)
            return
        studies = [study_cached(seed, take, capture, args) for seed, _, take, capture in takes]
    else:
        studies = [study_world(seed, args) for seed in seeds]
    for r, t in studies:
        rows += r
        timings += t
    by_band, by_group, by_beats = (collections.defaultdict(list) for _ in range(3))
    misses = []
    for seed, genre, group, truth, chosen in rows:
        true = truth[group]
        hit = (abs(chosen - true) <= 2, chosen == true)
        by_band[band(truth["hold_share"])].append(hit)
        by_group[group].append(hit)
        by_beats[truth["beats"]].append(hit)
        if not hit[0]:
            misses.append(f"seed {seed} {genre}/{group}: {chosen} for {true} "
                          f"(hold {truth['hold_share']:.2f}, {truth['beats']} beats)")
    noise = (f"APF captures from {args.cache}" if args.cache else
             f"noise of {args.noise_model}" if args.noise_model else
             f"noise {args.noise_deg:g} deg / {args.noise_mm:g} mm")
    print(f"rule {args.rule}, {args.card} card, seeds {args.seeds}, {args.duration:g} s takes, "
          f"{noise}, beats +-{args.jitter_ms:g} ms")
    total = [h for v in by_group.values() for h in v]
    print(f"state counts within 2 of the key poses: {sum(h for h, _ in total)}/{len(total)} "
          f"({100 * np.mean([h for h, _ in total]):.1f} %), exact {sum(e for _, e in total)}")
    table("per hold share band", by_band)
    table("per group", by_group)
    table("per beats per figure", by_beats)
    beats_ok = collections.defaultdict(list)
    hold_err = collections.defaultdict(list)
    for seed, genre, truth, found, _, rest in timings:
        beats_ok[truth["beats"]].append(found == truth["beats"])
        hold_err[band(truth["hold_share"])].append(rest - truth["hold_share"])
        if found != truth["beats"]:
            misses.append(f"seed {seed} {genre}: {found} beats for {truth['beats']}")
    n_ok = sum(sum(v) for v in beats_ok.values())
    print(f"\nbeats per figure exact: {n_ok}/{len(timings)}")
    for b in sorted(beats_ok):
        print(f"  {b:2d} beats: {sum(beats_ok[b])}/{len(beats_ok[b])}")
    if any(np.isfinite(v).all() for v in hold_err.values()):
        print("\nhold share estimated - true (mean, max abs) per band")
        for name in sorted(hold_err):
            e = np.asarray(hold_err[name])
            print(f"  {name:<12} {e.mean():+.3f} {np.abs(e).max():.3f} ({len(e)} figures)")
    if args.verbose:
        print("\n" + "\n".join(misses))
    print(f"\n{time.perf_counter() - began:.0f} s")


if __name__ == "__main__":
    main()
