"""The studio's calibrated rig: the world's own pinhole cameras, OpenCV and OpenGL conventions.

The world shares no code with the system's camera model (:mod:`dancebench.capture.cameras`):
its cameras are small records (:class:`Camera`: name, size, intrinsic matrix ``K``,
distortions, Rodrigues ``rvec`` and ``tvec``), projected by ``cv2.projectPoints``, and
:meth:`Rig.dump` writes ``cameras.toml`` itself in the anipose/OpenCV layout of docs/take-format.md
(``[cam_N]`` tables with ``name``, ``size``, ``matrix``, ``distortions``, ``rotation``,
``translation``), so a mistake in the system's reading of the file shows in the scores.

By default (:func:`make_rig`) ``n_cameras`` cameras stand evenly spaced in azimuth on a
circle of radius ``radius_m`` around the centre of a 3 x 3 m capture volume, at heights
cycling through ``heights_m``, each aimed at ``target`` (m, world frame z-up). Radius,
field of view and azimuth may instead be given per camera, and explicit ``positions``
replace the circle. Intrinsics are ideal pinhole (no distortion, square pixels,
principal point at the image centre) with a horizontal field of view ``fov_deg``.

Conventions: OpenCV camera frame (x right, y down, looking along +z;
``x_cam = R X + t`` with ``R = Rodrigues(rvec)``, ``t = tvec``). A renderer in the
OpenGL convention (x right, y up, looking along -z) needs the camera-to-world pose
``[R^T | C] @ diag(1, -1, -1, 1)`` (:func:`gl_pose`) and a principal point shifted by
half a pixel (:func:`gl_intrinsics`): OpenCV puts pixel centres on integer coordinates,
OpenGL at ``i + 0.5``.

This module offers :class:`Camera`, :class:`Rig`, :func:`make_rig`, :func:`look_at`,
:func:`gl_pose` and :func:`gl_intrinsics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import tomli_w

from synth_data.errors import InputError

DEFAULT_TARGET = (0.0, 0.0, 1.05)
DEFAULT_HEIGHTS_M = (1.3, 2.4, 1.8)
#: Camera count when nothing else fixes it.
DEFAULT_N_CAMERAS = 6
_FLIP_YZ = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass
class Camera:
    """One calibrated pinhole camera (OpenCV convention).

    Parameters
    ----------
    name : str
    size : tuple of int
        Image width and height in pixels.
    matrix : np.ndarray [shape=(3, 3)]
        Intrinsic matrix K.
    rvec : np.ndarray [shape=(3,)]
        Rodrigues vector of the world-to-camera rotation.
    tvec : np.ndarray [shape=(3,)]
        World-to-camera translation (m).
    distortions : np.ndarray [shape=(5,)]
        OpenCV ``(k1, k2, p1, p2, k3)``.
    """

    name: str
    size: tuple[int, int]
    matrix: np.ndarray
    rvec: np.ndarray
    tvec: np.ndarray
    distortions: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self):
        self.size = (int(self.size[0]), int(self.size[1]))
        self.matrix = np.asarray(self.matrix, dtype=float).reshape(3, 3)
        self.rvec = np.asarray(self.rvec, dtype=float).reshape(3)
        self.tvec = np.asarray(self.tvec, dtype=float).reshape(3)
        self.distortions = np.asarray(self.distortions, dtype=float).reshape(5)

    @property
    def R(self):
        """World-to-camera rotation matrix ``Rodrigues(rvec)``, shape (3, 3)."""
        return cv2.Rodrigues(self.rvec)[0]

    @property
    def center(self):
        """Camera centre in world coordinates (m), shape (3,)."""
        return -self.R.T @ self.tvec

    def project(self, points):
        """Pixels of world points by ``cv2.projectPoints``.

        Parameters
        ----------
        points : np.ndarray [shape=(..., 3)]
            World points (m).

        Returns
        -------
        uv : np.ndarray [shape=(..., 2)]
            Pixel coordinates; NaN for points on or behind the camera plane.
        """
        points = np.asarray(points, dtype=float)
        flat = points.reshape(-1, 3)
        uv = np.full((len(flat), 2), np.nan)
        front = flat @ self.R[2] + self.tvec[2] > 0
        if np.any(front):
            uv[front] = cv2.projectPoints(flat[front], self.rvec, self.tvec, self.matrix,
                                          self.distortions)[0].reshape(-1, 2)
        return uv.reshape(points.shape[:-1] + (2,))

    def to_dict(self):
        """The camera's ``cameras.toml`` table (anipose field names)."""
        return {"name": self.name, "size": list(self.size), "matrix": self.matrix.tolist(),
                "distortions": self.distortions.tolist(), "rotation": self.rvec.tolist(),
                "translation": self.tvec.tolist()}


class Rig:
    """The studio's cameras in order.

    Parameters
    ----------
    cameras : list of Camera
        Uniquely named.
    """

    def __init__(self, cameras):
        self.cameras = list(cameras)
        if len(set(self.names)) != len(self.cameras):
            raise InputError(f"rig: camera names are not unique: {self.names}")

    def __len__(self):
        return len(self.cameras)

    def __iter__(self):
        return iter(self.cameras)

    def __getitem__(self, i):
        return self.cameras[i]

    @property
    def names(self):
        """Camera names in rig order."""
        return [c.name for c in self.cameras]

    def project(self, points):
        """Pixels of world points in every camera.

        Parameters
        ----------
        points : np.ndarray [shape=(..., 3)]

        Returns
        -------
        uv : np.ndarray [shape=(C, ..., 2)]
            NaN where a point is behind a camera.
        """
        return np.stack([c.project(points) for c in self.cameras])

    def dump(self, path):
        """Write ``cameras.toml``: one ``[cam_N]`` table per camera, in rig order."""
        data = {f"cam_{i}": c.to_dict() for i, c in enumerate(self.cameras)}
        Path(path).write_text(tomli_w.dumps(data))


def look_at(position, target, *, up=(0.0, 0.0, 1.0)):
    """World-to-camera rotation (OpenCV convention) of a camera aimed at ``target``.

    Parameters
    ----------
    position, target : np.ndarray [shape=(3,)]
        Camera centre and aim point (m).
    up : np.ndarray [shape=(3,)]
        World up; the image's y axis points away from it.

    Returns
    -------
    R : np.ndarray [shape=(3, 3)]
        Rows are the camera's x (right), y (down) and z (forward) axes in world frame.
    """
    forward = np.asarray(target, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        raise InputError(f"camera at {position} looks straight along up {up}; move it aside")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack([right, down, forward])


def _per_camera(value, n, name):
    """A scalar repeated, or a sequence of exactly ``n`` values, as floats."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        return np.full(n, float(v))
    if v.shape != (n,):
        raise InputError(f"rig: {name} has {v.size} values for {n} cameras; give one value "
                         "or one per camera")
    return v


def _camera_count(n_cameras, **sequences):
    """``n_cameras``, or the length of the per-camera sequences when it is not given."""
    if n_cameras is not None:
        return int(n_cameras)
    lengths = {k: len(v) for k, v in sequences.items() if v is not None and np.ndim(v) >= 1}
    if len(set(lengths.values())) > 1:
        raise InputError(f"rig: per-camera sequences of different lengths {lengths}; give "
                         "one value per camera in each, or n_cameras and scalars")
    return next(iter(lengths.values()), DEFAULT_N_CAMERAS)


def make_rig(*, n_cameras=None, width=640, height=480, radius_m=3.5,
             heights_m=DEFAULT_HEIGHTS_M, fov_deg=65.0, target=DEFAULT_TARGET, positions=None,
             azimuth0_deg=20.0, azimuths_deg=None):
    """A calibrated rig of ideal pinhole cameras aimed at the dancer.

    Parameters
    ----------
    n_cameras : int, optional
        Default: the length of the per-camera sequences (``azimuths_deg``, ``radius_m``,
        ``fov_deg``, ``positions``), else :data:`DEFAULT_N_CAMERAS`.
    width, height : int
        Image size in pixels (every camera).
    radius_m : float or sequence of float
        Distance of each camera from the vertical axis through the volume centre.
    heights_m : sequence of float
        Camera heights, cycled over the cameras.
    fov_deg : float or sequence of float
        Horizontal field of view of each camera.
    target : np.ndarray [shape=(3,)]
        Point every camera is aimed at (m).
    positions : np.ndarray [shape=(n_cameras, 3)], optional
        Explicit camera centres; replace the circle.
    azimuth0_deg : float
        Azimuth of the first camera when they are evenly spaced.
    azimuths_deg : sequence of float, optional
        Azimuth of each camera; replaces the even spacing.

    Returns
    -------
    Rig
        Cameras named ``cam00``, ``cam01``, ...
    """
    n_cameras = _camera_count(n_cameras, radius_m=radius_m, fov_deg=fov_deg,
                              azimuths_deg=azimuths_deg, positions=positions)
    fov = _per_camera(fov_deg, max(n_cameras, 1), "fov_deg")
    if n_cameras < 1 or width < 1 or height < 1 or not np.all((fov > 0) & (fov < 180)):
        raise InputError(f"rig: need n_cameras, width, height >= 1 and 0 < fov_deg < 180; got "
                         f"{n_cameras}, {width}, {height}, {np.asarray(fov_deg).tolist()}")
    if positions is None:
        if azimuths_deg is None:
            az = np.deg2rad(azimuth0_deg) + 2 * np.pi * np.arange(n_cameras) / n_cameras
        else:
            az = np.deg2rad(_per_camera(azimuths_deg, n_cameras, "azimuths_deg"))
        radius = _per_camera(radius_m, n_cameras, "radius_m")
        z = np.resize(np.asarray(heights_m, float), n_cameras)
        positions = np.column_stack([radius * np.cos(az), radius * np.sin(az), z])
    positions = np.asarray(positions, dtype=float)
    if positions.shape != (n_cameras, 3):
        raise InputError(f"rig: positions of shape {positions.shape}, expected ({n_cameras}, 3)")
    cameras = []
    for i, (c, fov_i) in enumerate(zip(positions, fov, strict=True)):
        f = (width / 2) / np.tan(np.deg2rad(fov_i) / 2)
        K = np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
        R = look_at(c, target)
        rvec = cv2.Rodrigues(R)[0].ravel()
        cameras.append(Camera(name=f"cam{i:02d}", size=(width, height), matrix=K, rvec=rvec,
                              tvec=-R @ c))
    return Rig(cameras)


def gl_pose(camera):
    """Camera-to-world pose of an OpenCV camera in the OpenGL camera convention.

    Parameters
    ----------
    camera : Camera

    Returns
    -------
    pose : np.ndarray [shape=(4, 4)]
    """
    pose = np.eye(4)
    pose[:3, :3] = camera.R.T
    pose[:3, 3] = camera.center
    return pose @ _FLIP_YZ


def gl_intrinsics(camera):
    """Focal lengths and principal point ``(fx, fy, cx, cy)`` for an OpenGL renderer.

    Parameters
    ----------
    camera : Camera

    Returns
    -------
    tuple of float
        ``cx, cy`` shifted by +0.5 pixel (pixel centres at ``i + 0.5`` in OpenGL).
    """
    K = camera.matrix
    return float(K[0, 0]), float(K[1, 1]), float(K[0, 2]) + 0.5, float(K[1, 2]) + 0.5
