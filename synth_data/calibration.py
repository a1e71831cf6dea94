"""The calibration session of a take: a ChArUco board waved through the capture volume.

A lab calibrates its cameras before the dancer comes in: somebody lays a ChArUco board
(chessboard squares with ArUco markers in the white ones, ``cv2.aruco.CharucoBoard``)
flat on the floor where the studio's origin is to be, then picks it up and waves it
through the capture volume, turning it to face every camera in turn. This module films
that session with the world's own rig and writes, beside the take's videos::

    calib/board.toml     the board as printed (squares, sizes, ArUco dictionary) and the
                         protocol (the first ``floor_frames`` frames lie on the floor)
    calib/camNN.{mp4,mkv}  one video per camera, the take's frame rate and size
    truth/calibration.npz  the board pose of every frame (board -> world)
    truth/cameras.toml     the world's rig, exactly

Board frame (OpenCV's ChArUco convention): the chessboard's first inner corner region
starts at the origin, x along the squares' rows, y down the printed image, z = x cross y
into the board, so the printed face looks along -z. On the floor the board's x is the
world's x and its z points down, so the world's origin is the board's origin corner.

The path after the floor frames is smooth and drawn from the take's seed: the centre
follows a sum of a few random sinusoids in a box inside the volume, the board turns
about the vertical (two full turns over the session, random start) so that every
camera sees its face, and it tilts by a random, slowly varying pitch and roll.

Drawing uses the camera model of the rig (:class:`synth_data.rig.Camera`, the same
``K`` and OpenCV distortion): every pixel of a 2x supersampled image is turned into a
ray by ``cv2.undistortPoints``, the ray is cut with the board plane and the board
image is sampled there (``cv2.remap``); the supersampled image is box-filtered down
(``cv2.INTER_AREA``). The face is the board image, the back plain grey, the rest the
studio's grey backdrop; Gaussian pixel noise follows the preset's ``noise_sigma``.

This module offers :func:`make_board`, :func:`board_path` and :func:`write_calibration`.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import tomli_w

from synth_data.errors import WorldError
from synth_data.videos import video_name

#: The printed board (a lab's large foam board, 1.08 x 0.72 m): 6 x 4 squares of 18 cm
#: with 13.5 cm markers from the 4x4 dictionary, large enough to be read at 320 x 240.
BOARD = {"kind": "charuco", "squares": [6, 4], "square_length_m": 0.18,
         "marker_length_m": 0.135, "dictionary": "DICT_4X4_50"}
#: Frames the board lies on the floor at the origin before it is picked up.
FLOOR_FRAMES = 5
_BOARD_PX_PER_M = 250.0
_MARGIN_M = 0.04
_BACKDROP = 118.0
_BACK_OF_BOARD = 90.0
_SUPERSAMPLE = 2


def make_board(spec=None):
    """The ``cv2.aruco.CharucoBoard`` of a board description (default :data:`BOARD`)."""
    spec = spec or BOARD
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec["dictionary"]))
    return cv2.aruco.CharucoBoard(tuple(spec["squares"]), spec["square_length_m"],
                                  spec["marker_length_m"], dictionary)


def _board_image(spec):
    """The printed board as a grey image with a white margin, and its pixels per metre."""
    margin_px = int(round(_MARGIN_M * _BOARD_PX_PER_M))
    square_px = spec["square_length_m"] * _BOARD_PX_PER_M
    size_px = tuple(int(round(n * square_px)) + 2 * margin_px for n in spec["squares"])
    image = make_board(spec).generateImage(size_px, marginSize=margin_px)
    return image.astype(np.float32), margin_px


def _rotation(yaw, pitch, roll):
    """Board -> world rotation: face up on the floor, then tilted up, turned and rolled."""
    floor = np.diag([1.0, -1.0, -1.0])  # board x = world x, board z = world -z
    stand = cv2.Rodrigues(np.array([np.pi / 2 - pitch, 0.0, 0.0]))[0]  # face along -y
    turn = cv2.Rodrigues(np.array([0.0, 0.0, yaw]))[0]
    spin = cv2.Rodrigues(np.array([0.0, roll, 0.0]))[0]
    return turn @ stand @ floor @ spin


def _smooth(rng, n, low, high, *, n_waves=3):
    """A smooth random curve in ``[low, high]``: a sum of sinusoids of random phase."""
    t = np.linspace(0.0, 1.0, n)
    curve = sum(rng.normal() * np.sin(2 * np.pi * (k + rng.random()) * t + 2 * np.pi * rng.random())
                for k in range(1, n_waves + 1))
    span = np.ptp(curve) or 1.0
    return low + (curve - curve.min()) / span * (high - low)


def board_path(rng, n_frames, *, floor_frames=FLOOR_FRAMES, spec=None):
    """Board poses of a calibration session (board -> world).

    Parameters
    ----------
    rng : np.random.Generator
    n_frames : int
        Frames of the session, the floor frames included.
    floor_frames : int
        Leading frames with the board flat on the floor, its origin at the world's.
    spec : dict, optional
        The board (default :data:`BOARD`).

    Returns
    -------
    rotations : np.ndarray [shape=(n_frames, 3, 3)]
    translations : np.ndarray [shape=(n_frames, 3)]
        World position of the board's origin (m).
    """
    spec = spec or BOARD
    centre_offset = np.array(spec["squares"] + [0]) * spec["square_length_m"] / 2
    n = n_frames - floor_frames
    yaw = rng.uniform(0, 2 * np.pi) + np.linspace(0.0, 2 * np.pi, max(n, 1))
    pitch, roll = _smooth(rng, n, -0.2, 0.6), _smooth(rng, n, -0.35, 0.35)
    centre = np.stack([_smooth(rng, n, -0.7, 0.7), _smooth(rng, n, -0.7, 0.7),
                       _smooth(rng, n, 0.7, 1.6)], axis=1)
    rotations = np.empty((n_frames, 3, 3))
    translations = np.zeros((n_frames, 3))
    rotations[:floor_frames] = _rotation(0.0, np.pi / 2, 0.0)
    for k in range(n):
        R = _rotation(yaw[k], pitch[k], roll[k])
        rotations[floor_frames + k] = R
        translations[floor_frames + k] = centre[k] - R @ centre_offset
    return rotations, translations


class _BoardCamera:
    """Draws the board into one camera's frames, its pixel rays computed once."""

    def __init__(self, camera, spec):
        self.camera = camera
        self.image, self.margin_px = _board_image(spec)
        self.extent_m = np.array(spec["squares"]) * spec["square_length_m"] + _MARGIN_M
        w, h = camera.size
        s = _SUPERSAMPLE
        u, v = np.meshgrid((np.arange(w * s) + 0.5) / s - 0.5, (np.arange(h * s) + 0.5) / s - 0.5)
        pixels = np.stack([u, v], axis=-1).reshape(-1, 1, 2)
        rays = cv2.undistortPoints(pixels, camera.matrix, camera.distortions).reshape(-1, 2)
        self.rays = np.column_stack([rays, np.ones(len(rays))]).reshape(h * s, w * s, 3)
        self.shape = (h * s, w * s)

    def _window(self, rotation, translation):
        """Supersampled pixel rows and columns the board (with its margin) may cover."""
        lo, (hi_x, hi_y) = -_MARGIN_M, self.extent_m
        outline = np.array([[lo, lo, 0], [hi_x, lo, 0], [hi_x, hi_y, 0], [lo, hi_y, 0]])
        uv = self.camera.project(outline @ rotation.T + translation)
        if not np.all(np.isfinite(uv)):
            return slice(None), slice(None)
        pad = 4 + 0.1 * np.ptp(uv, axis=0)  # distortion bows the edges
        (u0, v0), (u1, v1) = (uv.min(0) - pad) * _SUPERSAMPLE, (uv.max(0) + pad) * _SUPERSAMPLE
        rows = slice(int(np.clip(v0, 0, self.shape[0])), int(np.clip(v1, 0, self.shape[0])))
        cols = slice(int(np.clip(u0, 0, self.shape[1])), int(np.clip(u1, 0, self.shape[1])))
        return rows, cols

    def draw(self, rotation, translation):
        """The grey frame of one board pose (board -> world), float (h, w), 0-255."""
        frame = np.full(self.shape, _BACKDROP, dtype=np.float32)
        rows, cols = self._window(rotation, translation)
        rays = self.rays[rows, cols].reshape(-1, 3)
        w, h = self.camera.size
        if len(rays):
            R = self.camera.R @ rotation
            t = self.camera.R @ translation + self.camera.tvec
            with np.errstate(divide="ignore", invalid="ignore"):
                depth = (R[:, 2] @ t) / (rays @ R[:, 2])
            local = (rays * depth[:, None] - t) @ R  # R^T (s d - t)
            x, y = local[:, 0], local[:, 1]
            inside = (depth > 0) & (x > -_MARGIN_M) & (y > -_MARGIN_M) \
                & (x < self.extent_m[0]) & (y < self.extent_m[1])
            shape = frame[rows, cols].shape
            if (R.T @ t)[2] > 0:  # the camera, at -R^T t, on the printed side (z < 0)
                map_x = (x * _BOARD_PX_PER_M + self.margin_px).reshape(shape)
                map_y = (y * _BOARD_PX_PER_M + self.margin_px).reshape(shape)
                board = cv2.remap(self.image, map_x.astype(np.float32), map_y.astype(np.float32),
                                  cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            else:
                board = np.full(shape, _BACK_OF_BOARD, dtype=np.float32)
            window = frame[rows, cols]
            mask = inside.reshape(shape)
            window[mask] = board[mask]
        return cv2.resize(frame, (w, h), interpolation=cv2.INTER_AREA)


def write_calibration(folder, rig, rng, *, n_frames, fps, lossless=False, noise_sigma=0.0,
                      floor_frames=FLOOR_FRAMES):
    """Film a calibration session into ``folder/calib`` and its truth into ``folder/truth``.

    Parameters
    ----------
    folder : Path
        The take being written (its ``truth/`` folder may not exist yet).
    rig : synth_data.rig.Rig
    rng : np.random.Generator
        The session's stream: path and pixel noise.
    n_frames : int
        Frames of the session (more than ``floor_frames``).
    fps : float
    lossless : bool
        FFV1 ``.mkv`` instead of ``mp4v`` ``.mp4``, like the take's videos.
    noise_sigma : float
        Gaussian pixel noise (0-255 scale).
    floor_frames : int

    Returns
    -------
    rotations, translations : np.ndarray
        The board poses (:func:`board_path`).
    """
    if n_frames <= floor_frames:
        raise WorldError(f"calibration_frames = {n_frames}: expected more than the "
                         f"{floor_frames} floor frames")
    folder = Path(folder)
    rotations, translations = board_path(rng, n_frames, floor_frames=floor_frames)
    calib, truth = folder / "calib", folder / "truth"
    calib.mkdir()
    truth.mkdir(exist_ok=True)
    (calib / "board.toml").write_text(tomli_w.dumps(
        {"board": BOARD, "protocol": {"floor_frames": floor_frames,
                                      "origin": "board origin corner, board lying face up"}}))
    for camera in rig:
        _film(calib / video_name(camera.name, lossless=lossless), _BoardCamera(camera, BOARD),
              rotations, translations, fps=fps, lossless=lossless, noise_sigma=noise_sigma,
              rng=rng)
    np.savez(truth / "calibration.npz", rotations=rotations, translations=translations)
    rig.dump(truth / "cameras.toml")
    return rotations, translations


def _film(path, drawer, rotations, translations, *, fps, lossless, noise_sigma, rng):
    fourcc = cv2.VideoWriter_fourcc(*("FFV1" if lossless else "mp4v"))
    writer = cv2.VideoWriter(str(path), fourcc, float(fps), tuple(drawer.camera.size))
    if not writer.isOpened():
        raise WorldError(f"{path}: OpenCV cannot open a video writer")
    try:
        for R, t in zip(rotations, translations, strict=True):
            grey = drawer.draw(R, t)
            if noise_sigma > 0:
                grey = grey + rng.normal(0.0, noise_sigma, grey.shape)
            grey = np.clip(np.round(grey), 0, 255).astype(np.uint8)
            writer.write(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
    finally:
        writer.release()
