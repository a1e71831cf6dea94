#!/usr/bin/env python3
"""A tracker plugin in any language, here Python without dancebench: the rest pose.

Run by a bench config's command template:

    [capture.plugins.still]
    command = "python3 examples/plugins/still_tracker.py {take} {out}"

It reads the take's frame count and DoF, and writes OUT/angles.npy, (frames, DoF), every
frame the rest pose, standing where the body stands at rest: the floor any tracker must beat.
"""

import json
import sys
from pathlib import Path

import numpy as np

take, out = Path(sys.argv[1]), Path(sys.argv[2])
frames = json.loads((take / "take.json").read_text())["n_frames"]
body = json.loads((take / "body.json").read_text())
angles = np.zeros((frames, len(body["dofs"])))
angles[:, :3] = body["rest_root"]  # the root translation: standing in place
out.mkdir(parents=True, exist_ok=True)
np.save(out / "angles.npy", angles)
