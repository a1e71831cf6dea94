"""Capture a take: detect markers in every video, track the pose, write the results.

:func:`capture_take` streams the take in chunks of frames (``chunk_frames`` of the
``[triangulate]`` settings): it decodes the chunk's frames of every camera, detects the
markers (:mod:`dancebench.capture.markers`; each camera's least blob area follows from
``marker_radius_m`` of ``body.json`` and the calibration), undistorts them and hands them
to the tracker (``"apf"``: :mod:`dancebench.capture.apf`, frame by frame;
``"triangulate"``: the baseline of :mod:`dancebench.capture.triangulate`, which
triangulates a chunk at once). Decoding and detection are the same for every tracker
given the same detector settings, so a capture may instead start from the
``markers2d.npz`` of an earlier capture of the same take (``detections``): it is checked
against the take (camera names, frame count, marker names and colours) and against the
detector settings (their :func:`~dancebench.capture.markers.detector_hash`), and the
videos are not read. It writes into ``OUT``:

- ``angles.npy`` -- (T, 22) DoF values per frame in the DoF order of ``body.json``;
- ``markers2d.npz`` -- the detections (:class:`~dancebench.capture.markers.MarkerDetections`,
  with the detector hash);
- ``capture.json`` -- ``status`` (``"complete"``), ``take_id`` (the sha256 of the take's
  ``take.json``, :func:`dancebench.io.meta.take_id`) and ``markers`` (the marker names of
  its body), which ``train`` checks against the take it is given,
  ``quality`` (lost frames and a ``warning`` when the track is lost,
  :mod:`dancebench.capture.quality`), ``frames_tracked``, the tracker,
  cameras and full settings, ``min_blob_area_px`` (per camera), ``detections``
  (``source``: ``"videos"`` or the reused file, ``detector_hash``),
  ``timing`` (CPU and wall seconds of detection and tracking, frames per second of each,
  particle evaluations per frame; with reused detections ``detections_reused`` is true,
  the detection seconds cover only undistorting them and ``detect_fps_cpu`` is null:
  nothing was detected in this run),
  and ``per_frame``: ``score`` (APF: log-likelihood of the estimate; baseline: RMS IK
  residual in metres), ``reprojection_px`` (mean distance of the estimate's markers to
  their nearest detection of their colour) and ``held`` (the frame kept the previous pose).

Bad input: a camera of ``cameras.toml`` without a video, videos of unequal length and a
file whose sha256 differs from ``take.json`` (a video replaced by another camera's, an
edited ``body.json``) are refused by :func:`dancebench.io.load_take` before any work;
detections of another take or other detector settings are refused before any work. A
frame in which no camera sees any marker holds the last pose and is flagged ``held``
(documented fallback). ``OUT``
follows the output-folder contract (:class:`dancebench.outdir.OutputDir`): it is checked
before any work, written aside and renamed into place only when every frame was tracked;
if a video stops decoding, anything else fails mid-take or the run is interrupted, the
error is raised and ``OUT`` keeps what it held before.

This module offers :func:`capture_take`, :func:`make_tracker` and
:func:`reprojection_px`.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from dancebench.capture.apf import AnnealedParticleFilter
from dancebench.capture.cameras import CameraGroup
from dancebench.capture.config import CaptureConfig, load_config
from dancebench.capture.likelihood import FrameLikelihood
from dancebench.capture.markers import (
    MarkerDetections,
    MarkerDetector,
    detector_hash,
    marker_radius_px,
)
from dancebench.capture.quality import track_quality
from dancebench.capture.triangulate import TriangulationTracker, track_chunk
from dancebench.errors import InputError
from dancebench.outdir import OutputDir
from dancebench.progress import progress_bar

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


def reprojection_px(cameras, body, uv, candidates, angles):
    """Mean distance (px) of each pose's markers to the nearest detection of their colour.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
    body : dancebench.body.Body
    uv : np.ndarray [shape=(C, F, S, 2)]
        Undistorted detections.
    candidates : np.ndarray [shape=(M, K), dtype=int]
        Slots of each marker's colour (:meth:`MarkerDetections.candidates`).
    angles : np.ndarray [shape=(F, n_dof)]

    Returns
    -------
    error_px : np.ndarray [shape=(F,)]
        Averaged over the (camera, marker) pairs with a detection of the marker's colour
        and the marker in front of the camera; NaN where there is none.
    """
    proj = cameras.project_batch(body.marker_positions(angles))      # (F, C, M, 2)
    cand = np.moveaxis(uv, 1, 0)[:, :, candidates]                    # (F, C, M, K, 2)
    d2 = np.sum((proj[..., None, :] - cand) ** 2, axis=-1)
    d2 = np.where(np.isfinite(d2), d2, np.inf).min(axis=-1)           # (F, C, M)
    found = np.isfinite(d2)
    total = np.where(found, np.sqrt(np.where(found, d2, 0.0)), 0.0).sum(axis=(1, 2))
    n = found.sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, total / n, np.nan)


def _json_ready(values):
    return [None if not np.isfinite(v) else float(v) for v in values]


def _reused_detections(path, take, cameras, body, detector, config):
    """Load ``markers2d.npz`` of an earlier capture, checked against this take and settings."""
    path = Path(path)
    found = MarkerDetections.load(path)
    expected = detector_hash(config.detector)
    if found.detector != expected:
        raise InputError(f"{path}: detections made with detector settings {found.detector!r}, "
                         f"this capture's [detector] settings hash to {expected!r}; re-detect "
                         "(drop --detections) or use the same [detector] settings")
    markers = [m.name for m in body.markers]
    if found.markers != markers or not np.array_equal(found.colour, detector.colour):
        raise InputError(f"{path}: detections of markers {found.markers}, the take's body.json "
                         f"has {markers} (detections of another take?)")
    if found.n_frames != take.n_frames:
        raise InputError(f"{path}: {found.n_frames} frames of detections, the take has "
                         f"{take.n_frames} (a partial capture, or another take?)")
    return found.subset(cameras.names)


def _detect(streams, detectors, uv, conf, start, stop):
    """Decode and detect frames ``start:stop`` into ``uv``/``conf``; (frames done, error)."""
    for t in range(start, stop):
        try:
            for c, stream in enumerate(streams):
                uv[c, t], conf[c, t] = detectors[c].detect(next(stream))
        except BaseException as err:
            return t, err
    return stop, None


def _other_cameras(path, take):
    """A ``cameras.toml`` given in place of the take's, in the take's camera order."""
    group = CameraGroup.load(path)
    missing = [n for n in take.cameras.names if n not in group.names]
    if missing:
        raise InputError(f"{path}: lacks cameras {missing} of the take {take.path}")
    group = group.subset(take.cameras.names)
    wrong = [c.name for c, t in zip(group, take.cameras, strict=True)
             if tuple(c.size) != tuple(t.size)]
    if wrong:
        raise InputError(f"{path}: cameras {wrong} have another image size than the take's")
    return group


def capture_take(take, out, *, tracker=None, config=None, detections=None, progress=True,
                 force=False, cameras=None):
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
    detections : str or Path, optional
        ``markers2d.npz`` of an earlier capture of this take with the same detector
        settings, used instead of decoding and detecting (see the module docstring).
    progress : bool
        Show a progress bar.
    force : bool
        Replace an existing non-empty ``out`` (one dancebench made) whole.
    cameras : str or Path, optional
        A ``cameras.toml`` to capture on instead of the take's (the output of
        ``dancebench calibrate``); it must name every camera of the take.

    Returns
    -------
    summary : dict
        The content of ``capture.json``.
    """
    from dancebench.io import load_take
    from dancebench.io.meta import take_id

    if not isinstance(config, CaptureConfig):
        config = load_config(config)
    if tracker is not None:
        config = dataclasses.replace(config, tracker=tracker)
    if not hasattr(take, "frames"):
        take = load_take(take, verify=True)
    cameras = take.cameras if cameras is None else _other_cameras(cameras, take)
    cameras = cameras.subset(list(config.cameras)) if config.cameras else cameras
    body = take.body
    radius_px = marker_radius_px(cameras, body.spec.get("marker_radius_m"))
    detectors = [MarkerDetector(body, config.detector, marker_radius_px=r) for r in radius_px]
    reused = None if detections is None else _reused_detections(
        detections, take, cameras, body, detectors[0], config)
    target = OutputDir(out, force=force, what="capture", inputs=[take.path])
    run = _Run(take, cameras, body, detectors, config, reused)
    run.loop(progress)
    if run.error is not None:
        raise run.error
    summary = _summary(take, config, cameras, run)
    summary["take_id"] = take_id(take.path)
    summary["markers"] = [m.name for m in body.markers]
    summary["min_blob_area_px"] = [d.min_area for d in detectors]
    summary["quality"] = track_quality(
        run.held[:run.done], run.reproj[:run.done],
        outlier_px=config.likelihood.truncation_reprojection_px)
    summary["detections"] = {"source": "videos" if detections is None else str(detections),
                             "detector_hash": detector_hash(config.detector)}
    found = MarkerDetections(run.uv[:, :run.done], run.conf[:, :run.done], detectors[0].colour,
                             cameras.names, [m.name for m in body.markers],
                             detector=detector_hash(config.detector))
    with target as folder:
        found.save(folder / "markers2d.npz")
        np.save(folder / "angles.npy", run.angles[:run.done])
        (folder / "capture.json").write_text(json.dumps(summary, indent=1))
    return summary


class _Run:
    """The state of one capture: detections, estimates, timing; :meth:`loop` fills them."""

    def __init__(self, take, cameras, body, detectors, config, reused):
        C, T, S = len(cameras), take.n_frames, detectors[0].n_slots
        self.take, self.cameras, self.body, self.config = take, cameras, body, config
        self.detectors, self.reused = detectors, reused is not None
        self.uv = np.full((C, T, S, 2), np.nan) if reused is None else reused.uv.copy()
        self.conf = np.zeros((C, T, S)) if reused is None else reused.confidence.copy()
        self.angles = np.zeros((T, body.n_dof))
        self.score, self.reproj = np.full(T, np.nan), np.full(T, np.nan)
        self.held = np.zeros(T, dtype=bool)
        self.done, self.error = 0, None
        self.timing = {"detect_cpu_s": 0.0, "track_cpu_s": 0.0, "detect_wall_s": 0.0,
                       "track_wall_s": 0.0}
        probe = MarkerDetections(self.uv[:, :1], self.conf[:, :1], detectors[0].colour,
                                 cameras.names, [m.name for m in body.markers])
        self.candidates = probe.candidates()
        self.engine = make_tracker(body, cameras, detectors[0].colour, self.candidates, config)
        if config.tracker == "apf":  # load the compiled kernel before the clock starts
            FrameLikelihood(cameras, self.uv[:, 0], self.candidates, config.likelihood
                            ).pose_costs(body, body.rest_pose()[None])

    def loop(self, progress):
        """Detect (unless reused) and track chunk by chunk; an error stops the loop."""
        T, chunk = self.take.n_frames, self.config.triangulate.chunk_frames
        streams = [] if self.reused else [self.take.frames(n) for n in self.cameras.names]
        bar = progress_bar(total=T, desc=f"capture ({self.config.tracker})", unit="frame",
                           disable=not progress, leave=False)
        try:
            while self.done < T and self.error is None:
                start, stop = self.done, min(T, self.done + chunk)
                c0, w0 = time.process_time(), time.perf_counter()
                if streams:
                    stop, self.error = _detect(streams, self.detectors, self.uv, self.conf,
                                               start, stop)
                uv = np.stack([cam.undistort(u) for cam, u in
                               zip(self.cameras, self.uv[:, start:stop], strict=True)])
                c1, w1 = time.process_time(), time.perf_counter()
                if stop == start:  # the chunk's first frame failed to decode
                    break
                part = slice(start, stop)
                self.angles[part], self.score[part], self.held[part] = track_chunk(self.engine,
                                                                                   uv)
                c2, w2 = time.process_time(), time.perf_counter()
                self.reproj[part] = reprojection_px(self.cameras, self.body, uv,
                                                    self.candidates, self.angles[part])
                for key, value in (("detect_cpu_s", c1 - c0), ("detect_wall_s", w1 - w0),
                                   ("track_cpu_s", c2 - c1), ("track_wall_s", w2 - w1)):
                    self.timing[key] += value
                self.done = stop
                bar.update(stop - start)
        except BaseException as err:
            self.error = err
        finally:
            bar.close()
            for stream in streams:
                stream.close()


def _summary(take, config, cameras, run):
    done, T = run.done, take.n_frames
    tracked = max(done, 1)
    timing = dict(run.timing)
    timing["detections_reused"] = run.reused
    timing["detect_fps_cpu"] = None if run.reused else tracked / max(timing["detect_cpu_s"],
                                                                    1e-9)
    timing["track_fps_cpu"] = tracked / max(timing["track_cpu_s"], 1e-9)
    timing["total_fps_wall"] = tracked / max(timing["detect_wall_s"] + timing["track_wall_s"],
                                             1e-9)
    if config.tracker == "apf":
        a = config.apf
        stages = 2 if a.partitioned else 1
        timing["particle_evaluations_per_frame"] = a.n_particles * a.n_layers * stages
        timing["detector_proposals"] = run.engine.proposals
    else:
        timing["ik_refits"] = run.engine.refits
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
        "held_frames": np.flatnonzero(run.held[:done]).tolist(),
        "per_frame": {"score": _json_ready(run.score[:done]),
                      "score_kind": ("log_likelihood" if config.tracker == "apf"
                                     else "ik_residual_m"),
                      "reprojection_px": _json_ready(run.reproj[:done]),
                      "held": run.held[:done].tolist()},
    }
