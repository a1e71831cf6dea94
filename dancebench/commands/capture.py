"""The capture commands: ``capture`` a take, ``score capture`` against the truth.

Each function takes the parsed arguments of its subcommand (:mod:`dancebench.cli`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from dancebench.bench.scoring import detection_scores
from dancebench.body import Body
from dancebench.capture.run import capture_take
from dancebench.errors import InputError
from dancebench.files import atomic_write
from dancebench.io import load_take
from dancebench.metrics.tracking import evaluate
from dancebench.metrics.truth import load_truth


def cmd_capture(args):
    """``dancebench capture``: the pose of every frame of a take into ``--out``.

    A lost track (:mod:`dancebench.capture.quality`) is written and warned about; with
    ``--strict`` the command then exits 1.
    """
    take = load_take(args.take, verify=True, allow_outside=args.allow_outside)
    summary = capture_take(take, args.out, tracker=args.tracker, config=args.config,
                           detections=args.detections, progress=not args.quiet,
                           force=args.force, cameras=args.cameras)
    t = summary["timing"]
    detection = (f"detections reused from {args.detections}" if t["detections_reused"]
                 else f"detection {t['detect_fps_cpu']:.1f} frames/s")
    print(f"wrote {args.out}: {summary['frames_tracked']} frames, {summary['tracker']} "
          f"tracking {t['track_fps_cpu']:.1f} frames/s (CPU), {detection}, "
          f"{len(summary['held_frames'])} frames held")
    warning = summary["quality"]["warning"]
    if warning:
        print(f"dancebench capture: WARNING: {warning} (recorded in "
              f"{Path(args.out) / 'capture.json'})", file=sys.stderr)
        return 1 if args.strict else 0
    return 0


def cmd_score_capture(args):
    """``dancebench score capture``: tracking and marker detection against the truth."""
    take, out = Path(args.take), Path(args.capture)
    truth = load_truth(take)
    angles_path = out / "angles.npy"
    try:
        estimated = np.load(angles_path)
    except FileNotFoundError:
        raise InputError(f"{angles_path}: not found; run `dancebench capture {take} --out "
                         f"{out}` first") from None
    fps = float(json.loads((take / "take.json").read_text())["fps"])
    report = {"capture": evaluate(truth["angles"], estimated, Body.load(take / "body.json"),
                                  reference_markers=truth["markers3d"], fps=fps),
              "detection": detection_scores(take, out)}
    width = max(len(k) for scores in report.values() for k in scores) + len("detection.")
    for stage, scores in report.items():
        for k, v in scores.items():
            name = f"{stage}.{k}"
            print(f"{name:<{width}}  {v:.4g}" if isinstance(v, float) else f"{name:<{width}}  {v}")
    target = out / "metrics.json"
    atomic_write(target, json.dumps(report, indent=1) + "\n")
    print(f"wrote {target}")
    return 0
