"""Filming a performance: one video per camera, rendered in worker processes.

Frames stream to one video per camera (``mp4v`` ``.mp4``, or lossless FFV1 ``.mkv``);
no more than one frame per camera is held in memory. Each camera is drawn by a
:class:`synth_data.render.CameraRenderer`. Cameras are rendered in parallel worker
processes, one EGL context each (``spawn`` start method, ``LP_NUM_THREADS=0`` per
worker unless set), with a tqdm progress bar in the parent; workers ignore SIGINT and
are terminated when the parent fails or is interrupted. With one worker the cameras are
rendered in the calling process.

Degradations, drawn by the caller: ``dropped`` (C, T, M) marks marker drawings painted as
body instead; ``noise_sigma`` adds Gaussian pixel noise (0-255 scale) from a per-camera
seed; ``exposure``, sub-frame poses of motion blur, and ``effects``, sensor noise and
H.264 (:mod:`synth_data.realism`). A
marker is ``visible`` in a frame when
:func:`synth_data.render.marker_visibility` shows it and its drawing was not dropped.

This module offers :func:`video_name` and :func:`render_views`.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import queue
import signal

import cv2
import numpy as np
from tqdm import tqdm

from synth_data.errors import WorldError
from synth_data.lighting import brightness, dim, kelvin_rgb
from synth_data.realism import exposure_samples, sensor_noise
from synth_data.render import CameraRenderer, marker_visibility

_PROGRESS_EVERY = 10
#: libx264 options: a fast preset (a camera's hardware encoder is no slower), one thread
#: per render worker (which is one core), deterministic output.
X264_PARAMS = ("-preset", "veryfast", "-threads", "1")


def video_name(camera_name, *, lossless=False):
    """File name of a camera's video: ``camNN.mp4`` (mp4v) or ``camNN.mkv`` (FFV1)."""
    return f"{camera_name}.mkv" if lossless else f"{camera_name}.mp4"


_STATE = {}


def _init_worker(progress_queue):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("LP_NUM_THREADS", "0")  # llvmpipe rasterises in this thread
    _STATE["queue"] = progress_queue


def _render_camera(job):
    """Render one camera's video; returns its visibility (T, M)."""
    renderer = _STATE.get("renderer")
    if renderer is None or renderer.look != _look(job):
        if renderer is not None:
            renderer.close()
        effects = job["effects"]
        renderer = CameraRenderer(job["geoms"], width=job["camera"].size[0],
                                  height=job["camera"].size[1], marker_geoms=job["marker_geoms"],
                                  lit_markers=effects.get("lit_markers", 0.0) > 0,
                                  key_rgb=kelvin_rgb(effects.get("key_light_k", 0.0)))
        renderer.look = _look(job)
        _STATE["renderer"] = renderer
    camera, poses, dropped = job["camera"], job["poses"], job["dropped"]
    rng = np.random.default_rng(job["noise_seed"])
    writer = _VideoWriter(job["path"], camera.size, job["fps"], lossless=job["lossless"],
                          bitrate_mbps=job["effects"].get("bitrate_mbps", 0.0))
    renderer.set_camera(camera)
    visible = np.zeros(dropped.shape, dtype=bool)
    q = _STATE.get("queue")
    try:
        for t in range(len(poses)):
            rgb, depth = renderer.render(_exposed(job, t), dropped=dropped[t])
            visible[t] = marker_visibility(depth, camera, job["markers"][t], job["radius_m"])
            visible[t] &= ~dropped[t]
            rgb = dim(rgb, brightness(t, len(poses), job["effects"].get("light_drop", 0.0)))
            if job["effects"].get("full_well_e", 0.0) > 0:
                rgb = sensor_noise(rgb, rng, full_well_e=job["effects"]["full_well_e"],
                                   read_noise_e=job["effects"]["read_noise_e"])
            frame = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
            if job["noise_sigma"] > 0:
                noisy = frame + rng.normal(0.0, job["noise_sigma"], frame.shape)
                frame = np.clip(np.round(noisy), 0, 255).astype(np.uint8)
            writer.write(frame)
            if q is not None and (t + 1) % _PROGRESS_EVERY == 0:
                q.put(_PROGRESS_EVERY)
    finally:
        writer.release()
    if q is not None:
        q.put(len(poses) % _PROGRESS_EVERY)
    return visible


def _look(job):
    """What a worker's renderer is built for: the image size and the lighting."""
    effects = job["effects"]
    return (tuple(job["camera"].size), effects.get("lit_markers", 0.0),
            effects.get("key_light_k", 0.0), len(job["geoms"]))


class _VideoWriter:
    """One camera's video: FFV1 or mp4v by OpenCV, or H.264 by imageio-ffmpeg's ffmpeg."""

    def __init__(self, path, size, fps, *, lossless, bitrate_mbps):
        self._ffmpeg = None
        if bitrate_mbps > 0 and not lossless:
            import imageio_ffmpeg

            self._ffmpeg = imageio_ffmpeg.write_frames(
                str(path), tuple(size), fps=float(fps), codec="libx264",
                bitrate=f"{bitrate_mbps:g}M", pix_fmt_in="bgr24", macro_block_size=1,
                ffmpeg_log_level="error", output_params=list(X264_PARAMS))
            self._ffmpeg.send(None)
            return
        codec = "FFV1" if lossless else "mp4v"
        self._cv = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*codec), float(fps),
                                   tuple(size))
        if not self._cv.isOpened():
            raise WorldError(f"{path}: OpenCV cannot open a video writer ({codec})")

    def write(self, bgr):
        if self._ffmpeg is not None:
            self._ffmpeg.send(np.ascontiguousarray(bgr))
        else:
            self._cv.write(bgr)

    def release(self):
        if self._ffmpeg is not None:
            self._ffmpeg.close()
        else:
            self._cv.release()


def _exposed(job, t):
    """Frame ``t``'s poses: its own, or the sub-frames its exposure needs in this camera."""
    if job["exposure"] is None:
        return job["poses"][t]
    markers, poses = job["exposure"]
    return poses[t][exposure_samples(job["camera"], markers[t])]


def render_views(geoms, poses, markers, cameras, out_dir, *, fps, marker_geoms, radius_m,
                 lossless=False, noise_sigma=0.0, dropped=None, seed=0, workers=None,
                 progress=True, effects=None, exposure=None):
    """Render every camera's video of a performance.

    Parameters
    ----------
    geoms : list of dict
        From :meth:`synth_data.humanoid.Humanoid.geoms`.
    poses : np.ndarray [shape=(T, G, 4, 4)]
        Geom world poses per frame.
    markers : np.ndarray [shape=(T, M, 3)]
        Marker centres per frame (m), for visibility.
    cameras : synth_data.rig.Rig
    out_dir : Path
        Folder the videos are written to (:func:`video_name`).
    fps : float
    marker_geoms : list of int
        Geom index of each marker.
    radius_m : float
        Marker radius.
    lossless : bool
    noise_sigma : float
    dropped : np.ndarray [shape=(C, T, M), dtype=bool], optional
    seed : int or np.random.SeedSequence
        Root of the per-camera noise streams.
    workers : int, optional
        Worker processes; default ``min(2, os.cpu_count(), C)``. With 1 the cameras are
        rendered in this process.
    progress : bool
    effects : dict, optional
        Realism effects (:func:`synth_data.realism.settings`): sensor noise
        (``full_well_e``, ``read_noise_e``, drawn from the camera's noise stream),
        H.264 at ``bitrate_mbps`` instead of mp4v, lit markers, the key light's colour
        and the lights' drift (:mod:`synth_data.lighting`); None: none of them.
    exposure : tuple of np.ndarray, optional
        Motion blur: marker centres (T, S, M, 3) and geom poses (T, S, G, 4, 4) at the
        ``S`` instants of each frame's exposure (:func:`synth_data.realism.subframe_angles`);
        each camera renders those its image speed needs
        (:func:`synth_data.realism.exposure_samples`).

    Returns
    -------
    visible : np.ndarray [shape=(C, T, M), dtype=bool]
    """
    T, M = markers.shape[:2]
    C = len(cameras)
    if dropped is None:
        dropped = np.zeros((C, T, M), dtype=bool)
    seeds = np.random.SeedSequence(seed).spawn(C) if not isinstance(
        seed, np.random.SeedSequence) else seed.spawn(C)
    jobs = [{"geoms": geoms, "poses": poses, "markers": markers, "camera": cam,
             "path": out_dir / video_name(cam.name, lossless=lossless), "fps": fps,
             "marker_geoms": list(marker_geoms), "radius_m": radius_m, "lossless": lossless,
             "noise_sigma": float(noise_sigma), "dropped": dropped[c], "noise_seed": seeds[c],
             "exposure": exposure, "effects": dict(effects or {})}
            for c, cam in enumerate(cameras)]
    workers = min(C, workers or min(2, os.cpu_count() or 1))
    bar = tqdm(total=C * T, unit="view", desc="render", disable=not progress, leave=False)
    try:
        if workers <= 1:
            return _render_here(jobs, bar)
        return _render_pool(jobs, bar, workers)
    finally:
        bar.close()


def _render_here(jobs, bar):
    results = []
    try:
        for job in jobs:
            results.append(_render_camera(job))
            bar.update(len(job["poses"]))
    finally:
        if "renderer" in _STATE:
            _STATE.pop("renderer").close()
    return np.stack(results)


def _render_pool(jobs, bar, workers):
    ctx = mp.get_context("spawn")
    progress_queue = ctx.Queue()
    pool = cf.ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                  initargs=(progress_queue,))
    try:
        futures = [pool.submit(_render_camera, job) for job in jobs]
        pending = set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=0.2, return_when=cf.FIRST_EXCEPTION)
            _drain(progress_queue, bar)
            for f in done:
                f.result()  # re-raises a worker's error (or BrokenProcessPool if one died)
        return np.stack([f.result() for f in futures])
    except BaseException:
        # An error or Ctrl-C: stop the workers now rather than after their current camera.
        # The executor has no public way to do this before Python 3.14 (terminate_workers).
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _drain(progress_queue, bar):
    while True:
        try:
            bar.update(progress_queue.get_nowait())
        except queue.Empty:
            return
