"""Speed of the studio (run with `make benchmarks`; issue 2 targets).

- ``render``: views/s of one renderer (one GL context, one core) at 640x480 and 320x240,
  the body pass cropped to the body's box (``crop``) and over the whole frame (``full``,
  the renderer before issue 16); target (issue 16) at least 100 views/s at 640x480 with
  the crop. Run with ``LP_NUM_THREADS=0`` so that llvmpipe rasterises in the calling
  thread. ``extra_info`` has ``views_per_cpu_s`` and ``cpu_ms_per_view`` (CPU time of
  the process, which stays meaningful on a shared, loaded machine) and ``load_1min``,
  the machine's load average when the case ran.
- ``render-realism``: the same renderer on two seconds of salsa, ``studio`` (instants)
  against ``lab`` (motion blur over a 1/60 s shutter, :mod:`synth_data.realism`); issue
  13's target: ``lab`` at most twice ``studio``'s CPU per view. ``lab-look`` adds the
  lit markers, the head and a lens's remap. Sensor noise and H.264 are per-frame costs
  outside the renderer, not counted here.
- ``render-workers``: six cameras x 90 frames at 640x480 through ``render_views`` with 1
  and 2 worker processes (spawn and scene set-up included), llvmpipe single-threaded
  (``LP_NUM_THREADS=0``) so that one worker is one core; target near-linear scaling.
- ``generate``: wall time and peak memory (RSS summed over the process tree, sampled every
  0.1 s) of ``dancebench generate random`` for smoke and default; ``paper-30s`` is the
  paper preset cut to 30 s of its 300 s, to be extrapolated (x10 time; memory grows only
  by the per-frame truth arrays). Target: a paper-scale take under 2 GB. ``cpu_s`` is the
  CPU time of all its processes: on a shared machine, wall time mostly measures the queue.
These heavy cases are skipped when benchmarks are disabled (normal test runs).
"""

import dataclasses
import os
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from synth_data import lens, lighting, realism, scenarios, take
from synth_data.bodies import default_body_spec
from synth_data.humanoid import Humanoid
from synth_data.render import CameraRenderer
from synth_data.rig import make_rig
from synth_data.skeleton import Skeleton
from synth_data.videos import render_views

N_FRAMES = 30
DANCEBENCH = Path(sys.executable).with_name("dancebench")


@pytest.fixture(scope="module")
def world():
    body = Skeleton(default_body_spec(), source="default")
    humanoid = Humanoid(body)
    angles = np.random.default_rng(0).uniform(body.lower, body.upper, size=(N_FRAMES, body.n_dof))
    angles[:, :3] = body.rest_pose()[:3]
    joints, markers, poses = humanoid.kinematics(angles)
    marker_geoms = [humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers]
    return humanoid, markers, poses, marker_geoms


def _skip_if_disabled(benchmark):
    if benchmark.disabled:
        pytest.skip("heavy benchmark: run with `make benchmarks`")


@pytest.mark.benchmark(group="render")
@pytest.mark.parametrize("crop", [True, False], ids=["crop", "full"])
@pytest.mark.parametrize("size", [(640, 480), (320, 240)], ids=["640x480", "320x240"])
def test_views_per_second_one_renderer(benchmark, world, size, crop):
    humanoid, _, poses, marker_geoms = world
    renderer = CameraRenderer(humanoid.geoms(), width=size[0], height=size[1],
                              marker_geoms=marker_geoms, crop=crop)
    renderer.set_camera(make_rig(width=size[0], height=size[1])[0])
    renderer.render(poses[0])  # shader compilation outside the clock
    frame = iter(range(10**9))

    def one_view():
        return renderer.render(poses[next(frame) % N_FRAMES])

    cpu = time.process_time()
    rgb, depth = benchmark(one_view)
    cpu = time.process_time() - cpu
    views = next(frame)
    benchmark.extra_info["views_per_cpu_s"] = round(views / cpu, 1)
    benchmark.extra_info["cpu_ms_per_view"] = round(1000 * cpu / views, 2)
    benchmark.extra_info["load_1min"] = round(os.getloadavg()[0], 1)
    renderer.close()
    assert rgb.shape == (size[1], size[0], 3) and depth.shape == (size[1], size[0])


@pytest.fixture(scope="module")
def dance():
    """Two seconds of salsa (dance-speed motion) and its lab exposure's sub-frames."""
    made, preset, _ = scenarios._made("salsa-train", "default", 3, {"duration_s": "2"})
    body = Skeleton(made.body_spec or default_body_spec(), source="salsa")
    humanoid = Humanoid(body)
    _, _, poses = humanoid.kinematics(made.angles)
    sub = realism.subframe_angles(made.angles, preset.fps, realism.LEVELS["lab"]["shutter_s"])
    _, sub_markers, sub_poses = humanoid.kinematics(sub.reshape(-1, body.n_dof))
    T, M = len(poses), len(body.markers)
    marker_geoms = [humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers]
    rig = make_rig(**take._rig_options(made.rig_options, preset))
    return (humanoid, poses, sub_markers.reshape(T, -1, M, 3),
            sub_poses.reshape(T, -1, *poses.shape[1:]), marker_geoms, rig[0])


@pytest.mark.benchmark(group="render-realism")
@pytest.mark.parametrize("level", ["studio", "lab", "lab-look"])
def test_views_per_second_lab_blur(benchmark, dance, level):
    """One renderer at 640x480 on dance motion: instants (studio) or lab's motion blur.

    ``lab-look`` adds lab's lit markers, head, key-light colour and a lens distorting
    the corner by 2 % (:mod:`synth_data.lighting`, :mod:`synth_data.lens`).
    """
    _skip_if_disabled(benchmark)
    humanoid, poses, sub_markers, sub_poses, marker_geoms, camera = dance
    geoms, look = humanoid.geoms(), {}
    if level == "lab-look":
        names = humanoid.geom_names
        head = {"head_marker": names.index("marker_head"),
                "neck_marker": names.index("marker_neck"), "marker_radius_m": 0.035}
        sub_poses = lighting.add_head(geoms, sub_poses, **head)[1]
        geoms, poses = lighting.add_head(geoms, poses, **head)
        camera = dataclasses.replace(camera, distortions=lens.draw_distortions(
            camera, 0.02, np.random.default_rng(0)))
        look = {"lit_markers": True, "key_rgb": lighting.kelvin_rgb(5500)}
    renderer = CameraRenderer(geoms, width=640, height=480, marker_geoms=marker_geoms, **look)
    renderer.set_camera(camera)
    renderer.render(poses[0])
    frame = iter(range(10**9))

    def one_view():
        t = next(frame) % len(poses)
        if level == "studio":
            return renderer.render(poses[t])
        return renderer.render(sub_poses[t][realism.exposure_samples(camera, sub_markers[t])])

    cpu = time.process_time()
    rgb, _ = benchmark(one_view)
    cpu = time.process_time() - cpu
    views = next(frame)
    benchmark.extra_info["views_per_cpu_s"] = round(views / cpu, 1)
    benchmark.extra_info["cpu_ms_per_view"] = round(1000 * cpu / views, 2)
    benchmark.extra_info["load_1min"] = round(os.getloadavg()[0], 1)
    renderer.close()
    assert rgb.shape == (480, 640, 3)


@pytest.mark.benchmark(group="render-workers")
@pytest.mark.parametrize("workers", [1, 2])
def test_render_views_scaling(benchmark, world, workers, tmp_path, monkeypatch):
    _skip_if_disabled(benchmark)
    monkeypatch.setenv("LP_NUM_THREADS", "0")
    humanoid, markers, poses, marker_geoms = world
    markers, poses = np.tile(markers, (3, 1, 1)), np.tile(poses, (3, 1, 1, 1))
    rig = make_rig(n_cameras=6, width=640, height=480)

    def run():
        return render_views(humanoid.geoms(), poses, markers, rig, tmp_path, fps=30.0,
                            marker_geoms=marker_geoms, radius_m=0.035, workers=workers,
                            progress=False)

    visible = benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info["views_per_s"] = round(6 * len(poses) / benchmark.stats.stats.mean, 1)
    assert visible.shape == (6, len(poses), 15)


def _tree_rss(proc):
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total


@pytest.mark.benchmark(group="generate")
@pytest.mark.parametrize("preset,extra", [("smoke", []), ("default", []),
                                          ("paper", ["--set", "duration_s=30"])],
                         ids=["smoke", "default", "paper-30s"])
def test_generate_wall_time_and_peak_memory(benchmark, preset, extra, tmp_path):
    _skip_if_disabled(benchmark)
    peak, cpu = [0], [0.0]

    def run():
        out = tmp_path / f"take-{time.monotonic_ns()}"
        proc = subprocess.Popen([str(DANCEBENCH), "generate", "random", "--preset", preset,
                                 "--seed", "0", "--out", str(out), *extra],
                                env={**os.environ, "PYOPENGL_PLATFORM": "egl"},
                                stderr=subprocess.DEVNULL)
        ps = psutil.Process(proc.pid)

        def sample():
            while proc.poll() is None:
                try:
                    peak[0] = max(peak[0], _tree_rss(ps))
                except psutil.NoSuchProcess:
                    return
                time.sleep(0.1)

        thread = threading.Thread(target=sample)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        thread.start()
        rc = proc.wait()
        thread.join()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu[0] = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
        return rc, out

    rc, out = benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info["peak_rss_mb"] = round(peak[0] / 2**20)
    benchmark.extra_info["cpu_s"] = round(cpu[0], 1)  # all processes: the idle-machine cost
    assert rc == 0 and (out / "take.json").is_file()
    assert np.load(out / "truth" / "angles.npy").shape[1] == 22
