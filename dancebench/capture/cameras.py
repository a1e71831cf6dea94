"""Calibrated pinhole cameras: ``cameras.toml`` as data, projection and geometry.

Conventions follow OpenCV and aniposelib's ``CameraGroup.dump/load``: a camera maps a
world point ``X`` (metres, world frame z-up) to the camera frame by
``x_cam = R @ X + t`` with ``R = Rodrigues(rotation)`` and ``t = translation``; the
camera looks along +z, x to the right of the image, y down. Pixels are
``K @ x_cam / z`` followed by OpenCV's distortion model with ``distortions``
``(k1, k2, p1, p2, k3)``.

``cameras.toml`` holds one table per camera, ``[cam_0]``, ``[cam_1]``, ...::

    [cam_0]
    name = "cam00"
    size = [640, 480]                 # width, height in pixels
    matrix = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
    distortions = [k1, k2, p1, p2, k3]
    rotation = [rx, ry, rz]           # Rodrigues vector, world -> camera
    translation = [tx, ty, tz]        # metres

Geometry between views: the fundamental matrix ``F[a, b]`` of cameras ``a`` and ``b``
maps a pixel ``x_a`` (homogeneous) of camera ``a`` to its epipolar line ``l = F[a, b] @ x_a``
in camera ``b``, so that ``x_b @ F[a, b] @ x_a = 0`` (Hartley & Zisserman, eq. 9.1);
``F[b, a] = F[a, b].T``. Triangulation is the linear DLT (Hartley & Zisserman 12.2): each
view contributes the rows ``u P_3 - P_1`` and ``v P_3 - P_2`` of its 3x4 matrix, the point
is the right singular vector of the smallest singular value. Distortion, when a camera
has any, is removed first (``cv2.undistortPoints``).

This module offers :class:`Camera` and :class:`CameraGroup` (``load``/``dump``,
vectorised ``project``, ``project_batch`` over particles x points x cameras,
``fundamental_matrices``, ``epipolar_lines``, ``triangulate``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import tomli_w

from dancebench.errors import InputError
from dancebench.files import read_toml
from dancebench.rotations import expmap_to_matrix

_FIELDS = ("name", "size", "matrix", "distortions", "rotation", "translation")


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
    rotation : np.ndarray [shape=(3,)]
        Rodrigues vector of the world-to-camera rotation.
    translation : np.ndarray [shape=(3,)]
        World-to-camera translation in metres.
    distortions : np.ndarray [shape=(5,)]
        OpenCV ``(k1, k2, p1, p2, k3)``.
    """

    name: str
    size: tuple[int, int]
    matrix: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    distortions: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self):
        self.size = (int(self.size[0]), int(self.size[1]))
        self.matrix = np.asarray(self.matrix, dtype=float).reshape(3, 3)
        self.rotation = np.asarray(self.rotation, dtype=float).reshape(3)
        self.translation = np.asarray(self.translation, dtype=float).reshape(3)
        self.distortions = np.asarray(self.distortions, dtype=float).reshape(-1)

    @property
    def R(self):
        """World-to-camera rotation matrix, shape (3, 3)."""
        return expmap_to_matrix(self.rotation)

    @property
    def center(self):
        """Camera centre in world coordinates (m), shape (3,)."""
        return -self.R.T @ self.translation

    @property
    def projection_matrix(self):
        """The 3x4 matrix ``K [R | t]`` (ignores distortion)."""
        return self.matrix @ np.hstack([self.R, self.translation[:, None]])

    def to_camera(self, points):
        """World points (..., 3) to camera-frame points (..., 3)."""
        return np.asarray(points, dtype=float) @ self.R.T + self.translation

    def project(self, points):
        """Project world points to pixels.

        Parameters
        ----------
        points : np.ndarray [shape=(..., 3)]
            World points in metres.

        Returns
        -------
        uv : np.ndarray [shape=(..., 2)]
            Pixel coordinates; points behind the camera give NaN.
        """
        xc = self.to_camera(points)
        z = xc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = xc[..., 0] / z, xc[..., 1] / z
        d = np.zeros(5)
        d[:min(5, self.distortions.size)] = self.distortions[:5]
        if np.any(d):
            k1, k2, p1, p2, k3 = d
            r2 = x * x + y * y
            radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
            x, y = (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                    y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)
        K = self.matrix
        uv = np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)
        uv[z <= 0] = np.nan
        return uv

    def undistort(self, uv):
        """Remove lens distortion from pixels (..., 2); a no-op without distortion."""
        uv = np.asarray(uv, dtype=float)
        if not np.any(self.distortions) or uv.size == 0:
            return uv
        flat = uv.reshape(-1, 1, 2)
        out = cv2.undistortPoints(flat, self.matrix, self.distortions, P=self.matrix)
        return out.reshape(uv.shape)

    def to_dict(self):
        """The camera as a TOML-ready dict (anipose field names)."""
        return {"name": self.name, "size": list(self.size), "matrix": self.matrix.tolist(),
                "distortions": self.distortions.tolist(), "rotation": self.rotation.tolist(),
                "translation": self.translation.tolist()}


class CameraGroup:
    """A calibrated rig: an ordered list of :class:`Camera`.

    Parameters
    ----------
    cameras : list of Camera
    """

    def __init__(self, cameras):
        self.cameras = list(cameras)
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise InputError(f"camera names are not unique: {names}")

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

    def subset(self, names):
        """A group with only the named cameras, in the given order."""
        by_name = {c.name: c for c in self.cameras}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise InputError(f"cameras {missing} not in the rig; known: {self.names}")
        return CameraGroup([by_name[n] for n in names])

    def project(self, points):
        """Project world points into every camera.

        Parameters
        ----------
        points : np.ndarray [shape=(..., 3)]

        Returns
        -------
        uv : np.ndarray [shape=(C, ..., 2)]
        """
        return np.stack([c.project(points) for c in self.cameras])

    @property
    def projection_matrices(self):
        """The 3x4 matrices ``K [R | t]`` of all cameras, shape (C, 3, 4)."""
        return np.stack([c.projection_matrix for c in self.cameras])

    @property
    def has_distortion(self):
        """Whether any camera has non-zero distortion coefficients."""
        return any(np.any(c.distortions) for c in self.cameras)

    def project_batch(self, points):
        """Project many point sets into every camera at once.

        Parameters
        ----------
        points : np.ndarray [shape=(..., M, 3)]
            World points in metres, e.g. particles x joints.

        Returns
        -------
        uv : np.ndarray [shape=(..., C, M, 2)]
            Pixels; points behind a camera give NaN. Equal to :meth:`project` with the
            camera axis moved next to the point axis.
        """
        points = np.asarray(points, dtype=float)
        if self.has_distortion:
            return np.moveaxis(self.project(points), 0, -3)
        P = self.projection_matrices
        xc = np.einsum("cij,...mj->...cmi", P[:, :, :3], points) + P[:, :, 3][:, None, :]
        z = xc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = xc[..., :2] / z[..., None]
        uv[z <= 0] = np.nan
        return uv

    def fundamental_matrices(self):
        """Fundamental matrices between every ordered pair of cameras.

        Returns
        -------
        F : np.ndarray [shape=(C, C, 3, 3)]
            ``F[a, b]`` maps a homogeneous pixel of camera ``a`` to its epipolar line in
            camera ``b``; ``x_b @ F[a, b] @ x_a = 0``. The diagonal is zero. Each matrix
            is scaled to unit Frobenius norm.
        """
        C = len(self.cameras)
        F = np.zeros((C, C, 3, 3))
        for a, ca in enumerate(self.cameras):
            for b, cb in enumerate(self.cameras):
                if a == b:
                    continue
                R = cb.R @ ca.R.T                     # camera a frame -> camera b frame
                t = cb.translation - R @ ca.translation
                tx = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
                E = tx @ R
                Fab = np.linalg.inv(cb.matrix).T @ E @ np.linalg.inv(ca.matrix)
                F[a, b] = Fab / np.linalg.norm(Fab)
        return F

    def epipolar_lines(self, uv):
        """Epipolar lines in every camera of pixels seen in every camera.

        Parameters
        ----------
        uv : np.ndarray [shape=(C, N, 2)]
            Undistorted pixels per camera (NaN where missing).

        Returns
        -------
        lines : np.ndarray [shape=(C, C, N, 3)]
            ``lines[a, b, n]`` is the line ``(l0, l1, l2)`` in camera ``b`` of pixel ``n``
            of camera ``a``, scaled so that ``l0**2 + l1**2 = 1``: the point-line
            distance of a pixel ``(u, v)`` is ``|l0 u + l1 v + l2|`` in pixels.
        """
        uv = np.asarray(uv, dtype=float)
        xh = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
        lines = np.einsum("abij,anj->abni", self.fundamental_matrices(), xh)
        norm = np.linalg.norm(lines[..., :2], axis=-1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            return lines / norm

    def triangulate(self, uv, *, weights=None):
        """Triangulate points by the linear DLT over the cameras that see them.

        Parameters
        ----------
        uv : np.ndarray [shape=(C, N, 2)]
            Pixels per camera; NaN where a camera does not see the point.
        weights : np.ndarray [shape=(C, N)], optional
            Per-view weights (0 excludes a view); default 1 for every finite pixel.

        Returns
        -------
        points : np.ndarray [shape=(N, 3)]
            World points in metres; NaN for points seen (with non-zero weight) by fewer
            than two cameras.
        """
        uv = np.asarray(uv, dtype=float)
        C = len(self.cameras)
        if uv.ndim != 3 or uv.shape[0] != C or uv.shape[2] != 2:
            raise InputError(f"triangulate expects pixels of shape ({C}, N, 2), got {uv.shape}")
        uv = np.stack([c.undistort(x) for c, x in zip(self.cameras, uv, strict=True)])
        seen = np.all(np.isfinite(uv), axis=-1)
        w = seen.astype(float) if weights is None else np.where(seen, weights, 0.0)
        P = self.projection_matrices
        u = np.where(seen, uv[..., 0], 0.0)[..., None]
        v = np.where(seen, uv[..., 1], 0.0)[..., None]
        rows_u = (u * P[:, None, 2] - P[:, None, 0]) * w[..., None]      # (C, N, 4)
        rows_v = (v * P[:, None, 2] - P[:, None, 1]) * w[..., None]
        A = np.concatenate([rows_u, rows_v], axis=0).transpose(1, 0, 2)  # (N, 2C, 4)
        n_views = np.count_nonzero(w > 0, axis=0)
        points = np.full((uv.shape[1], 3), np.nan)
        ok = n_views >= 2
        if np.any(ok):
            _, _, vt = np.linalg.svd(A[ok])
            X = vt[:, -1]
            with np.errstate(divide="ignore", invalid="ignore"):
                points[ok] = X[:, :3] / X[:, 3:]
        return points

    def dump(self, path):
        """Write ``cameras.toml``."""
        data = {f"cam_{i}": c.to_dict() for i, c in enumerate(self.cameras)}
        Path(path).write_text(tomli_w.dumps(data))

    @classmethod
    def load(cls, path):
        """Read and validate ``cameras.toml``.

        Every ``[cam_N]`` table must hold the fields of :data:`_FIELDS`: a non-empty string
        ``name``, a ``size`` of two positive integers, and finite numbers of the documented
        shapes, with a pinhole ``matrix`` (``fx, fy > 0``, last row ``0 0 1``) and 4, 5, 8,
        12 or 14 ``distortions`` (OpenCV's models).

        Raises
        ------
        InputError
            The file is missing, is not TOML, or a camera lacks a field or has one of
            the wrong type, shape or range.
        """
        path = Path(path)
        data = read_toml(path, "camera file")
        keys = [k for k in data if k.startswith("cam_")]
        bad = [k for k in keys if not k[4:].isdigit() or not isinstance(data[k], dict)]
        if bad:
            raise InputError(f"{path}: {bad} are not camera tables [cam_0], [cam_1], ...")
        if not keys:
            raise InputError(f"{path}: no [cam_N] tables found")
        cams = [_camera_from_table(path, key, data[key])
                for key in sorted(keys, key=lambda k: int(k[4:]))]
        return cls(cams)


def _camera_from_table(path, key, table):
    """One :class:`Camera` from a ``[cam_N]`` table, every field checked first."""
    missing = [f for f in _FIELDS if f not in table]
    if missing:
        raise InputError(f"{path}: [{key}] lacks {missing}; expected fields {_FIELDS}")
    name, size = table["name"], table["size"]
    if not isinstance(name, str) or not name:
        raise InputError(f"{path}: [{key}] name = {name!r}, expected a non-empty string")
    if not (isinstance(size, list) and len(size) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in size)):
        raise InputError(f"{path}: [{key}] size = {size!r}, expected [width, height], "
                         "integers >= 1")
    shapes = {"matrix": [(3, 3)], "rotation": [(3,)], "translation": [(3,)],
              "distortions": [(4,), (5,), (8,), (12,), (14,)]}
    values = {}
    for f, allowed in shapes.items():
        try:
            value = np.array(table[f], dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InputError(f"{path}: [{key}] {f} = {str(table[f])[:80]}, expected numbers "
                             f"of shape {allowed[0]}") from None
        if value.shape not in allowed:
            raise InputError(f"{path}: [{key}] {f} has shape {value.shape}, expected "
                             + " or ".join(map(str, allowed)))
        if not np.all(np.isfinite(value)):
            raise InputError(f"{path}: [{key}] {f} = {value.tolist()} is not finite")
        values[f] = value
    K = values["matrix"]
    if not (K[0, 0] > 0 and K[1, 1] > 0 and np.array_equal(K[2], [0.0, 0.0, 1.0])
            and K[1, 0] == 0):
        raise InputError(f"{path}: [{key}] matrix = {K.tolist()}, expected a pinhole matrix "
                         "[[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
    return Camera(name=name, size=size, **values)
