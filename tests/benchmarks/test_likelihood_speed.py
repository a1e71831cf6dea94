"""Speed of the capture likelihood and of one APF frame (run with `make benchmarks`).

The rate that matters is particle evaluations per second on one core: the default APF
(300 particles x 8 layers x 2 partition stages = 4,800 evaluations per frame) needs
144,000 evaluations/s for 30 frames/s. Report particles/s as
``n_particles / mean time`` from the benchmark table.

``apf-frame``'s ``extra_info`` has ``frames_per_cpu_s`` (CPU time of the process, which
stays meaningful on a shared, loaded machine; issue 16's target is at least 60) and
``load_1min``, the machine's load average.
"""

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/capture_world.py
from capture_world import default_body, ring_rig, smooth_motion, synthetic_detections  # noqa: E402

from dancebench.capture.apf import AnnealedParticleFilter, APFSettings  # noqa: E402
from dancebench.capture.likelihood import FrameLikelihood, LikelihoodSettings  # noqa: E402

N_PARTICLES = 1000


@pytest.fixture(scope="module")
def setup():
    body, rig = default_body(), ring_rig(6)
    angles = smooth_motion(body, 20, rng=0)
    det = synthetic_detections(body, rig, angles, noise_px=0.5, dropout=0.1, rng=1)
    poses = angles[0] + np.random.default_rng(2).normal(0, 0.05, (N_PARTICLES, body.n_dof))
    return body, rig, angles, det, poses


@pytest.mark.benchmark(group="likelihood")
@pytest.mark.parametrize("variant", ["combined", "reprojection"])
def test_likelihood_particles_per_second(benchmark, setup, variant):
    body, rig, _, det, poses = setup
    lik = FrameLikelihood(rig, det.uv[:, 0], det.candidates(), LikelihoodSettings(variant))
    lik.pose_costs(body, poses[:2])                       # compile / load outside the clock
    cost = benchmark(lik.pose_costs, body, poses)
    assert cost.shape == (N_PARTICLES, 15)
    benchmark.extra_info["particles"] = N_PARTICLES


@pytest.mark.benchmark(group="likelihood")
def test_likelihood_numpy_path_particles_per_second(benchmark, setup):
    body, rig, _, det, poses = setup
    lik = FrameLikelihood(rig, det.uv[:, 0], det.candidates(), LikelihoodSettings())
    cost = benchmark(lambda: lik.marker_costs(rig.project_batch(body.marker_positions(poses))))
    assert cost.shape == (N_PARTICLES, 15)
    benchmark.extra_info["particles"] = N_PARTICLES


@pytest.mark.benchmark(group="apf-frame")
def test_apf_frame(benchmark, setup):
    """The default APF over 19 frames (one chunk of :meth:`step_frames`), warm-started."""
    body, rig, angles, det, _ = setup
    apf = AnnealedParticleFilter(body, rig, det.candidates(), APFSettings(), rng=0)
    uv = det.uv[:, 1:]
    frames, clock = uv.shape[1], {"cpu_s": 0.0, "frames": 0}

    def warm():
        apf.reset(angles[0])

    def chunk():
        c0 = time.process_time()
        out = apf.step_frames(uv)
        clock["cpu_s"] += time.process_time() - c0
        clock["frames"] += frames
        return out

    warm()
    apf.step_frames(uv[:, :2])                            # compile / load outside the clock
    poses, _, held = benchmark.pedantic(chunk, setup=warm, rounds=5)
    assert poses.shape == (frames, body.n_dof) and not held.any()
    benchmark.extra_info["frames_per_cpu_s"] = round(clock["frames"] / clock["cpu_s"], 1)
    benchmark.extra_info["load_1min"] = round(os.getloadavg()[0], 1)
