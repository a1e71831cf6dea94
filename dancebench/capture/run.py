"""Capture a take: detect markers in every video, track the pose, write the results.

:func:`capture_take` streams the take frame by frame: it decodes frame ``t`` of every
camera, detects the markers (:mod:`dancebench.capture.markers`; each camera's least blob
area follows from ``marker_radius_m`` of ``body.json`` and the calibration), undistorts
them and hands them to the tracker (``"apf"``: :mod:`dancebench.capture.apf`;
``"triangulate"``: the baseline of :mod:`dancebench.capture.triangulate`). It writes into
``OUT``:

- ``angles.npy`` -- (T, 22) DoF values per frame in the DoF order of ``body.json``;
- ``markers2d.npz`` -- the detections (:class:`~dancebench.capture.markers.MarkerDetections`);
- ``capture.json`` -- ``status`` (``"complete"``), ``frames_tracked``, the tracker,
  cameras and full settings, ``min_blob_area_px`` (per camera),
  ``timing`` (CPU and wall seconds of detection and tracking, frames per second of each,
  particle evaluations per frame),
  and ``per_frame``: ``score`` (APF: log-likelihood of the estimate; baseline: RMS IK
  residual in metres), ``reprojection_px`` (mean distance of the estimate's markers to
  their nearest detection) and ``held`` (the frame kept the previous pose).

Bad input: a camera of ``cameras.toml`` without a video or videos of unequal length are
refused by :func:`dancebench.io.load_take` before any work. A frame in which no camera
sees any marker holds the last pose and is flagged ``held`` (documented fallback). ``OUT``
follows the output-folder contract (:class:`dancebench.outdir.OutputDir`): it is checked
before any work, written aside and renamed into place only when every frame was tracked;
if a video stops decoding, anything else fails mid-take or the run is interrupted, the
error is raised and ``OUT`` keeps what it held before.

This module offers :func:`capture_take` and :func:`make_tracker`.
"""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
from tqdm import tqdm

from dancebench.capture.apf import AnnealedParticleFilter
from dancebench.capture.config import CaptureConfig, load_config
from dancebench.capture.likelihood import FrameLikelihood
from dancebench.capture.markers import MarkerDetections, MarkerDetector, marker_radius_px
from dancebench.capture.triangulate import TriangulationTracker
from dancebench.errors import InputError
from dancebench.outdir import OutputDir

CAPTURE_SCHEMA = 1


def make_tracker(body, cameras, colour, candidates, config):
    """The tracker named by ``config.tracker``.

    Parameters
    ----------
    body : dancebench.body.Body
    cameras : dancebench.capture.cameras.CameraGroup
    colour : np.ndarray [shape=(S,), dtype=int]
    candidates : np.ndarray [shape=(M, K), dtype=int]
    config : CaptureConfig

    Returns
    -------
    AnnealedParticleFilter or TriangulationTracker
    """
    if config.tracker == "apf":
        return AnnealedParticleFilter(body, cameras, candidates, config.apf, config.likelihood,
                                      init=config.triangulate, rng=config.seed)
    elif config.tracker == "triangulate":
        return TriangulationTracker(body, cameras, colour, config.triangulate)
    else:
        raise InputError(f"tracker {config.tracker!r} not one of ('apf', 'triangulate')")


def _json_ready(values):
    return [None if not np.isfinite(v) else float(v) for v in values]


def capture_take(take, out, *, tracker=None, config=None, progress=True, force=False):
    """Capture the pose of every frame of a take from its videos alone.

    Parameters
    ----------
    take : str, Path or dancebench.io.Take
    out : str or Path
        Output directory (created; see :class:`dancebench.outdir.OutputDir`).
    tracker : {"apf", "triangulate"}, optional
        Overrides ``config.tracker``.
    config : CaptureConfig, str or Path, optional
        Settings, or a TOML file of them; default settings when None.
    progress : bool
        Show a progress bar.
    force : bool
        Replace an existing non-empty ``out`` (one dancebench made) whole.

    Returns
    -------
    summary : dict
        The content of ``capture.json``.
    """
    from dancebench.io import load_take

    if not isinstance(config, CaptureConfig):
        config = load_config(config)
    if tracker is not None:
        config = dataclasses.replace(config, tracker=tracker)
    if not hasattr(take, "frames"):
        take = load_take(take)
    cameras = take.cameras.subset(list(config.cameras)) if config.cameras else take.cameras
    body = take.body
    target = OutputDir(out, force=force, what="capture", inputs=[take.path])
    radius_px = marker_radius_px(cameras, body.spec.get("marker_radius_m"))
    detectors = [MarkerDetector(body, config.detector, marker_radius_px=r) for r in radius_px]
    detector = detectors[0]
    C, T, S = len(cameras), take.n_frames, detector.n_slots
    uv = np.full((C, T, S, 2), np.nan)
    conf = np.zeros((C, T, S))
    angles = np.zeros((T, body.n_dof))
    score = np.full(T, np.nan)
    reproj = np.full(T, np.nan)
    held = np.zeros(T, dtype=bool)
    probe = MarkerDetections(uv[:, :1], conf[:, :1], detector.colour, cameras.names,
                             [m.name for m in body.markers])
    candidates = probe.candidates()
    engine = make_tracker(body, cameras, detector.colour, candidates, config)
    if config.tracker == "apf":  # load the compiled kernel before the clock starts
        FrameLikelihood(cameras, uv[:, 0], candidates, config.likelihood).pose_costs(
            body, body.rest_pose()[None])
    fundamental = cameras.fundamental_matrices()
    timing = {"detect_cpu_s": 0.0, "track_cpu_s": 0.0, "detect_wall_s": 0.0,
              "track_wall_s": 0.0}
    done, error = 0, None
    streams = [take.frames(name) for name in cameras.names]
    bar = tqdm(total=T, desc=f"capture ({config.tracker})", unit="frame", disable=not progress,
               leave=False)
    try:
        for t in range(T):
            c0, w0 = time.process_time(), time.perf_counter()
            for c, stream in enumerate(streams):
                uv[c, t], conf[c, t] = detectors[c].detect(next(stream))
            frame_uv = np.stack([cam.undistort(u) for cam, u in zip(cameras, uv[:, t],
                                                                     strict=True)])
            c1, w1 = time.process_time(), time.perf_counter()
            angles[t], score[t], held[t] = engine.step(frame_uv)
            c2, w2 = time.process_time(), time.perf_counter()
            timing["detect_cpu_s"] += c1 - c0
            timing["detect_wall_s"] += w1 - w0
            timing["track_cpu_s"] += c2 - c1
            timing["track_wall_s"] += w2 - w1
            lik = FrameLikelihood(cameras, frame_uv, candidates, config.likelihood,
                                  fundamental=fundamental)
            reproj[t] = lik.reprojection_error(body, angles[t])
            done = t + 1
            bar.update(1)
    except BaseException as err:
        error = err
    finally:
        bar.close()
        for stream in streams:
            stream.close()
    if error is not None:
        raise error
    summary = _summary(take, config, cameras, done, T, timing, score, reproj, held)
    summary["min_blob_area_px"] = [d.min_area for d in detectors]
    detections = MarkerDetections(uv[:, :done], conf[:, :done], detector.colour,
                                  cameras.names, [m.name for m in body.markers])
    with target as folder:
        detections.save(folder / "markers2d.npz")
        np.save(folder / "angles.npy", angles[:done])
        (folder / "capture.json").write_text(json.dumps(summary, indent=1))
    return summary


def _summary(take, config, cameras, done, T, timing, score, reproj, held):
    tracked = max(done, 1)
    timing = dict(timing)
    timing["detect_fps_cpu"] = tracked / max(timing["detect_cpu_s"], 1e-9)
    timing["track_fps_cpu"] = tracked / max(timing["track_cpu_s"], 1e-9)
    timing["total_fps_wall"] = tracked / max(timing["detect_wall_s"] + timing["track_wall_s"],
                                             1e-9)
    if config.tracker == "apf":
        a = config.apf
        stages = 2 if a.partitioned else 1
        timing["particle_evaluations_per_frame"] = a.n_particles * a.n_layers * stages
    return {
        "schema": CAPTURE_SCHEMA,
        "status": "complete",
        "take": str(take.path),
        "tracker": config.tracker,
        "cameras": cameras.names,
        "n_frames": T,
        "frames_tracked": done,
        "fps": take.fps,
        "config": config.to_dict(),
        "timing": timing,
        "held_frames": np.flatnonzero(held[:done]).tolist(),
        "per_frame": {"score": _json_ready(score[:done]),
                      "score_kind": ("log_likelihood" if config.tracker == "apf"
                                     else "ik_residual_m"),
                      "reprojection_px": _json_ready(reproj[:done]),
                      "held": held[:done].tolist()},
    }
