"""Speed of marker detection and of the triangulation baseline (run with `make benchmarks`).

- ``detection``: one 8-camera frame (eight 640x480 images with the 15 body markers drawn
  as 5-pixel discs over a studio-grey backdrop and a floor, with pixel noise) through
  :meth:`MarkerDetector.detect`.
- ``triangulation``: 32 frames of an 8-camera ring's synthetic detections (noise, dropout,
  unknown sides) through :meth:`TriangulationTracker.step_frames`, warm-started; the
  target (issue 16) is at least 200 frames/s of CPU.

``extra_info`` has ``frames_per_cpu_s`` (CPU time of the process, which stays meaningful
on a shared, loaded machine) and ``load_1min``, the machine's load average. Skipped when
benchmarks are disabled (normal test runs).
"""

import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/capture_world.py
from capture_world import default_body, ring_rig, smooth_motion, synthetic_detections  # noqa: E402

from dancebench.capture.markers import MarkerDetector, marker_colour_groups  # noqa: E402
from dancebench.capture.triangulate import TriangulationTracker  # noqa: E402

N_CAMERAS = 8
CHUNK = 32


def _skip_if_disabled(benchmark):
    if benchmark.disabled:
        pytest.skip("benchmark: run with `make benchmarks`")


class _CpuClock:
    """Wrap a function to add up the CPU time and frames of its calls."""

    def __init__(self, fn, frames):
        self.fn, self.frames = fn, frames
        self.cpu_s, self.done = 0.0, 0

    def __call__(self, *args):
        c0 = time.process_time()
        out = self.fn(*args)
        self.cpu_s += time.process_time() - c0
        self.done += self.frames
        return out

    def report(self, benchmark):
        benchmark.extra_info["frames_per_cpu_s"] = round(self.done / self.cpu_s, 1)
        benchmark.extra_info["load_1min"] = round(os.getloadavg()[0], 1)


def _studio_images(body, n, rng):
    _, rgbs = marker_colour_groups(body)
    colour, _ = marker_colour_groups(body)
    images = []
    for _ in range(n):
        img = np.full((480, 640, 3), 150, np.uint8)
        img[240:] = (90, 95, 100)
        for k in colour:
            centre = (int(rng.uniform(20, 620) * 16), int(rng.uniform(20, 460) * 16))
            cv2.circle(img, centre, 5 * 16, tuple(int(c) for c in rgbs[k][::-1]), -1,
                       cv2.LINE_AA, 4)
        images.append(np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8))
    return images


@pytest.mark.benchmark(group="detection")
def test_detection_frames_per_second(benchmark):
    _skip_if_disabled(benchmark)
    body = default_body()
    detector = MarkerDetector(body, marker_radius_px=5.0)
    images = _studio_images(body, N_CAMERAS, np.random.default_rng(0))
    clock = _CpuClock(lambda: [detector.detect(im) for im in images], frames=1)
    found = benchmark(clock)
    assert np.isfinite(found[0][0]).all(axis=-1).sum() >= 12     # most markers are found
    clock.report(benchmark)


@pytest.mark.benchmark(group="triangulation")
def test_triangulation_frames_per_second(benchmark):
    _skip_if_disabled(benchmark)
    body, rig = default_body(), ring_rig(N_CAMERAS)
    angles = smooth_motion(body, CHUNK + 1, rng=0)
    det = synthetic_detections(body, rig, angles, noise_px=0.5, dropout=0.1, rng=1)
    tracker = TriangulationTracker(body, rig, det.colour)
    uv = det.uv[:, 1:]

    def warm():
        tracker.pose = angles[0].copy()

    clock = _CpuClock(tracker.step_frames, frames=CHUNK)
    out, _, held = benchmark.pedantic(clock, args=(uv,), setup=warm, rounds=10)
    assert out.shape == (CHUNK, body.n_dof) and not held.any()
    clock.report(benchmark)
