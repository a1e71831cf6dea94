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

Run (a few minutes on one core)::

    nice -n 10 python scripts/studies/motion_family.py --seeds 0-59 [--rule holds]
        [--noise-deg 3] [--card paper] [--verbose]

The script is harness-side: it reads the world's truth, which system code never does.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

import numpy as np

from dancebench.body import GROUPS, Body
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


def captured_like(perf, body, rng, noise_deg, noise_mm):
    """True angles plus capture-sized Gaussian noise per frame."""
    scale = np.array([noise_mm / 1000 if d.role == "translation" else np.deg2rad(noise_deg)
                      for d in body.dofs])
    return perf.angles + scale * rng.standard_normal(perf.angles.shape)


def band(hold):
    """Name of the hold-share band of ``hold``."""
    for lo, hi, name in BANDS:
        if (hold == 0.0 and hi == 0.0) or lo < hold <= hi:
            return name
    return "other"


def study_world(seed, args):
    """Rows ``(genre, group, truth dict, chosen, holds)`` and the figure timings of one seed."""
    rng = np.random.default_rng([seed, 7])
    rows, timings = [], []
    for genre in ("salsa", "belly"):
        perf = scenarios.build(f"{genre}-train", preset="default", seed=seed,
                               duration_s=args.duration, card=args.card)
        body = Body(perf.body_spec or default_body_spec(), source="drawn body")
        truth = perf.keyposes[genre]
        angles = captured_like(perf, body, rng, args.noise_deg, args.noise_mm)
        beats = np.sort(perf.beats[:, 0] + rng.normal(0, args.jitter_ms / 1000,
                                                      len(perf.beats)))
        reps = merge_repetitions([(repetitions(angles, perf.segments), genre)])
        chosen, _ = selection.select_states(reps, body, rule=args.rule,
                                            curves=args.rule == "saturation",
                                            states=selection.STATE_RANGE)
        timing = figure_timing(beats, perf.segments, perf.fps)[genre]
        seqs = reps[genre][1]
        rest = [hold_share([group_features(s, body, g) for s in seqs])
                for g in GROUPS]
        for g in GROUPS:
            rows.append((seed, genre, g, truth, chosen[genre, g]))
        timings.append((seed, genre, truth, timing.beats, len(seqs), float(np.mean(rest))))
    return rows, timings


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
    p.add_argument("--verbose", action="store_true")
    args = p.parse_args(argv)
    began = time.perf_counter()
    rows, timings = [], []
    for seed in parse_seeds(args.seeds):
        r, t = study_world(seed, args)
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
    print(f"rule {args.rule}, {args.card} card, seeds {args.seeds}, {args.duration:g} s takes, "
          f"noise {args.noise_deg:g} deg / {args.noise_mm:g} mm, beats +-{args.jitter_ms:g} ms")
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
