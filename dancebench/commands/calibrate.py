"""The calibration commands: ``calibrate`` a take's rig, ``score calibration`` against the truth.

Each function takes the parsed arguments of its subcommand (:mod:`dancebench.cli`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import tomli_w

from dancebench.capture.calibrate import calibrate
from dancebench.files import atomic_write
from dancebench.metrics.calibration import calibration_scores


def cmd_calibrate(args):
    """``dancebench calibrate``: the rig from the take's ``calib/`` videos into ``--out``."""
    cameras, report = calibrate(args.take)
    data = {f"cam_{i}": {**c.to_dict(), **report["cameras"][c.name]}
            for i, c in enumerate(cameras)}
    data["calibration"] = {k: v for k, v in report.items() if k != "cameras"}
    atomic_write(Path(args.out), tomli_w.dumps(data))
    per_camera = ", ".join(f"{n} {r['reprojection_px']:.2f}"
                           for n, r in report["cameras"].items())
    print(f"wrote {args.out}: {len(cameras)} cameras, reprojection "
          f"{report['reprojection_px']:.3f} px RMS ({per_camera}) over "
          f"{report['board_frames']} board poses")
    return 0


def cmd_score_calibration(args):
    """``dancebench score calibration``: an estimated rig against ``truth/cameras.toml``."""
    scores = calibration_scores(args.take, args.cameras)
    width = max(map(len, scores)) + len("calibration.")
    for k, v in scores.items():
        print(f"{'calibration.' + k:<{width}}  {v:.4g}")
    if args.out:
        atomic_write(Path(args.out), json.dumps({"calibration": scores}, indent=1,
                                                default=lambda v: None if np.isnan(v) else v)
                     + "\n")
        print(f"wrote {args.out}")
    return 0
