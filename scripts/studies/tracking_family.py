"""Study: how the trackers fare on the rig and dancer family, at development seeds only.

For every development seed (0-9999; report seeds are never used for tuning) this writes a
short family-card take (``--scenario``, ``--duration``, ``--size``; or the
``--takes SCENARIO:SEED`` list), captures it with each
tracker (``--trackers``, optional ``--config`` capture settings) and prints, per take, the
rig (camera count, nearest and farthest camera distance to the dancer, narrowest and
widest horizontal field of view), the dancer's height, marker detection recall and
precision, MPJPE against MuJoCo's markers (mean, 95th percentile, maximum), the share of
frames over 50 mm and the mean joint-angle error; then the mean of every column.

Takes are cached under ``--work`` (by scenario, seed, size and duration), captures are
redone each run (``--tag`` names the capture folder, so settings can be compared)::

    nice -n 10 python scripts/studies/tracking_family.py --seeds 0-3 --size 320x240
    nice -n 10 python scripts/studies/tracking_family.py --seeds 0-3 --config my.toml --tag my
    nice -n 10 python scripts/studies/tracking_family.py --takes salsa-test:9,belly-test:7 \
        --size 640x480 --duration 6

The numbers measured with it, and the seeds, are in
``docs/decisions/0005-tracking-on-the-rig-family.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from dancebench.bench.scoring import detection_scores
from dancebench.bench.seeds import REPORT_FIRST
from dancebench.body import Body
from dancebench.capture.cameras import CameraGroup
from dancebench.capture.run import capture_take
from dancebench.metrics import tracking
from dancebench.metrics.truth import load_truth

COLUMNS = ("cams", "d_min", "d_max", "fov_min", "fov_max", "height", "recall", "precision",
           "mpjpe", "p95", "max", "over50", "angle")


def _seeds(text):
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def rig_summary(take, truth):
    """Camera count, camera-to-dancer distance range (m) and horizontal fov range (deg)."""
    cams = CameraGroup.load(take / "cameras.toml")
    centre = truth["markers3d"].reshape(-1, 3).mean(axis=0)
    dist = [float(np.linalg.norm(c.center - centre)) for c in cams]
    fov = [float(np.degrees(2 * np.arctan(c.size[0] / (2 * c.matrix[0, 0])))) for c in cams]
    return len(cams), min(dist), max(dist), min(fov), max(fov)


def study_take(take, capture_dir, tracker, config):
    """One row of the study table (a dict over COLUMNS) for one take and tracker."""
    capture_take(take, capture_dir, tracker=tracker, config=config, progress=False, force=True)
    truth = load_truth(take)
    body = Body.load(take / "body.json")
    estimated = np.load(capture_dir / "angles.npy")
    d = tracking.marker_errors(truth["markers3d"], estimated, body)
    ang = tracking.group_angle_errors(truth["angles"], estimated, body)
    det = detection_scores(take, capture_dir)
    n, dmin, dmax, fmin, fmax = rig_summary(take, truth)
    height = json.loads((take / "body.json").read_text()).get("height_m", float("nan"))
    return {"cams": n, "d_min": dmin, "d_max": dmax, "fov_min": fmin, "fov_max": fmax,
            "height": height, "recall": det["recall"], "precision": det["precision"],
            "mpjpe": float(d.mean()), "p95": float(np.percentile(d, 95)),
            "max": float(d.max()), "over50": tracking.share_over(d), "angle": ang["all"]}


def main(argv=None):
    """Run the study and print its table."""
    from synth_data.scenarios import generate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-3", help="development seeds, e.g. 0-3,7")
    ap.add_argument("--scenario", default="salsa-test")
    ap.add_argument("--takes", default=None,
                    help="SCENARIO:SEED list instead of --scenario and --seeds, e.g. "
                         "salsa-test:9,belly-test:7")
    ap.add_argument("--duration", type=float, default=4.0, help="seconds per take")
    ap.add_argument("--size", default="320x240", help="WIDTHxHEIGHT of every camera")
    ap.add_argument("--trackers", default="apf,triangulate")
    ap.add_argument("--config", default=None, help="capture config TOML")
    ap.add_argument("--tag", default="default", help="name of this run's capture folders")
    ap.add_argument("--work", default=".cache/tracking_family", type=Path)
    args = ap.parse_args(argv)
    if args.takes:
        jobs = [(name, int(seed)) for name, _, seed in
                (item.partition(":") for item in args.takes.split(","))]
    else:
        jobs = [(args.scenario, seed) for seed in _seeds(args.seeds)]
    bad = [s for _, s in jobs if s >= REPORT_FIRST]
    if bad:
        sys.exit(f"seeds {bad} are report seeds; this study tunes, use development seeds")
    width, height = (int(v) for v in args.size.lower().split("x"))
    rows = {}
    for scenario, seed in jobs:
        take = args.work / f"{scenario}-{seed}-{width}x{height}-{args.duration:g}s"
        if not (take / "take.json").exists():
            generate(scenario, preset="default", seed=seed, out=take, workers=1,
                     progress=False, duration_s=args.duration, width=width, height=height,
                     card="family", force=True)
        for tracker in args.trackers.split(","):
            row = study_take(take, take.parent / f"{take.name}-{args.tag}-{tracker}", tracker,
                             args.config)
            rows.setdefault(tracker, []).append((f"{scenario[0]}{seed}", row))
            print(f"{tracker:12s} {scenario} {seed:5d} " + " ".join(
                f"{k}={row[k]:.3g}" for k in COLUMNS), flush=True)
    print(f"\n{args.duration:g} s, {width}x{height}, takes "
          f"{', '.join(f'{n}:{s}' for n, s in jobs)}, config {args.config or 'default'}")
    print(f"{'tracker':12s} {'seed':>5s} " + " ".join(f"{k:>8s}" for k in COLUMNS))
    for tracker, table in rows.items():
        for seed, row in table:
            print(f"{tracker:12s} {seed:>5s} " + " ".join(f"{row[k]:8.3g}" for k in COLUMNS))
        mean = {k: np.mean([r[k] for _, r in table]) for k in COLUMNS}
        print(f"{tracker:12s} {'mean':>5s} " + " ".join(f"{mean[k]:8.3g}" for k in COLUMNS))


if __name__ == "__main__":
    main()
