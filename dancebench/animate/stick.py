"""A 3D stick-figure video of a motion, with its music: ``animation.mp4``.

Each frame draws (OpenCV, anti-aliased) the body's bones as lines between joint
centres from :meth:`~dancebench.body.Body.fk` (left limbs blue, right limbs red, the
rest white), the joints as dots and a floor grid, seen by a pinhole camera that looks
at the pelvis's mean position from ``azimuth_deg`` (0 = in front of the dancer, who
faces +x), ``elevation_deg`` above the horizon and ``distance_m`` away. The text shows
the frame counter, the time and the timeline's figure and genre at that time.

Frames are piped to the ffmpeg binary that ships with ``imageio-ffmpeg`` and encoded
as H.264 (yuv420p), the music muxed in as AAC; the file is written aside and renamed.

This module offers :func:`render_frames` (an iterator of RGB frames) and
:func:`write_animation`.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from dancebench.errors import InputError
from dancebench.files import atomic_write

WHITE, BLUE, RED, GREY = (235, 235, 235), (80, 150, 255), (255, 90, 80), (90, 90, 90)


def _look_at(target, azimuth_deg, elevation_deg, distance_m):
    """World-to-camera rotation and camera centre (OpenCV: x right, y down, z forward)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    centre = target + distance_m * np.array([np.cos(el) * np.cos(az),
                                             np.cos(el) * np.sin(az), np.sin(el)])
    forward = (target - centre) / np.linalg.norm(target - centre)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack([right, down, forward]), centre


def render_frames(body, motion, fps, *, timeline=(), size=(480, 360), azimuth_deg=20.0,
                  elevation_deg=12.0, distance_m=3.2):
    """RGB frames of the stick figure.

    Parameters
    ----------
    body : dancebench.body.Body
    motion : np.ndarray [shape=(T, n_dof)]
    fps : float
    timeline : sequence of Entry
        Rows with ``start_s``, ``end_s``, ``figure`` and ``genre`` for the label.
    size : tuple of int
        Width and height in pixels.
    azimuth_deg, elevation_deg, distance_m : float
        Viewpoint (module docstring).

    Yields
    ------
    frame : np.ndarray [shape=(H, W, 3), dtype=uint8]
    """
    joints = body.fk(motion)  # (T, J, 3)
    w, h = size
    R, centre = _look_at(joints[:, 0].mean(axis=0) * [1, 1, 0] + [0, 0, 0.9], azimuth_deg,
                         elevation_deg, distance_m)
    f = 0.9 * w

    def project(points):
        cam = (points - centre) @ R.T
        return np.column_stack([f * cam[:, 0] / cam[:, 2] + w / 2,
                                f * cam[:, 1] / cam[:, 2] + h / 2]).round().astype(int)

    grid = np.arange(-2.0, 2.01, 0.5)
    floor = [project(np.array(seg, dtype=float)) for x in grid
             for seg in ([[x, grid[0], 0], [x, grid[-1], 0]], [[grid[0], x, 0], [grid[-1], x, 0]])]
    colours = [BLUE if n.startswith("l_") else RED if n.startswith("r_") else WHITE
               for n in body.joint_names]
    starts = np.array([e.start_s for e in timeline])
    for k in range(len(motion)):
        img = np.full((h, w, 3), 25, dtype=np.uint8)
        for a, b in floor:
            cv2.line(img, tuple(a), tuple(b), GREY, 1, cv2.LINE_AA)
        uv = project(joints[k])
        for j, p in enumerate(body.parents):
            if p >= 0:
                cv2.line(img, tuple(uv[p]), tuple(uv[j]), colours[j], 3, cv2.LINE_AA)
        for j in range(body.n_joints):
            cv2.circle(img, tuple(uv[j]), 4, colours[j], -1, cv2.LINE_AA)
        t = k / fps
        cv2.putText(img, f"frame {k + 1}/{len(motion)}  {t:6.2f} s", (10, 22),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.55, WHITE, 1, cv2.LINE_AA)
        i = int(np.searchsorted(starts, t, side="right")) - 1
        if 0 <= i < len(timeline) and t < timeline[i].end_s:
            label = f"{timeline[i].genre}: {timeline[i].figure}"
            cv2.putText(img, label, (10, h - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.7, WHITE, 2,
                        cv2.LINE_AA)
        yield img


def write_animation(path, body, motion, fps, *, audio_path=None, timeline=(), **view):
    """Encode :func:`render_frames` as H.264 MP4 with the music muxed in.

    Parameters
    ----------
    path : path
        Output ``.mp4``.
    body : dancebench.body.Body
    motion : np.ndarray [shape=(T, n_dof)]
    fps : float
    audio_path : path, optional
        Music to mux (any format ffmpeg reads); the video keeps its own length.
    timeline : sequence of Entry
    **view
        ``size``, ``azimuth_deg``, ``elevation_deg``, ``distance_m``.
    """
    import imageio_ffmpeg  # heavy import (start-up time), loaded only when a video is muxed

    if audio_path is not None and not Path(audio_path).is_file():
        raise InputError(f"{audio_path}: audio to mux not found")
    size = view.get("size", (480, 360))
    if size[0] % 16 or size[1] % 8:
        raise InputError(f"video size {size}: width must be a multiple of 16 and height "
                         "of 8 for H.264")

    def encode(tmp):
        writer = imageio_ffmpeg.write_frames(
            tmp, size, fps=fps, codec="libx264", macro_block_size=8,
            ffmpeg_log_level="error",
            output_params=["-preset", "ultrafast", "-crf", "26", "-shortest"],
            audio_path=None if audio_path is None else str(audio_path),
            audio_codec=None if audio_path is None else "aac")
        writer.send(None)
        for frame in render_frames(body, motion, fps, timeline=timeline, **view):
            writer.send(np.ascontiguousarray(frame))
        writer.close()

    atomic_write(path, encode)
