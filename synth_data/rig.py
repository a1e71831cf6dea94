"""The studio's calibrated rig: pinhole cameras around a capture volume, both conventions.

By default ``n_cameras`` cameras stand evenly spaced in azimuth on a circle of radius
``radius_m`` around the centre of a 3 x 3 m capture volume, at heights cycling through
``heights_m``, each aimed at ``target`` (m, world frame z-up). Intrinsics are ideal
pinhole (no distortion, square pixels, principal point at the image centre) with a
horizontal field of view ``fov_deg``. Explicit ``positions`` replace the circle.

Conventions: cameras are :class:`dancebench.capture.cameras.Camera` in the OpenCV
convention (x right, y down, looking along +z; ``x_cam = R X + t``). A renderer in the
OpenGL convention (x right, y up, looking along -z) needs the camera-to-world pose
``[R^T | C] @ diag(1, -1, -1, 1)`` (:func:`gl_pose`) and a principal point shifted by
half a pixel (:func:`gl_intrinsics`): OpenCV puts pixel centres on integer coordinates,
OpenGL at ``i + 0.5``.

This module offers :func:`make_rig`, :func:`look_at`, :func:`gl_pose` and
:func:`gl_intrinsics`.
"""

from __future__ import annotations

import cv2
import numpy as np

from dancebench.capture.cameras import Camera, CameraGroup
from synth_data.errors import InputError

DEFAULT_TARGET = (0.0, 0.0, 1.05)
DEFAULT_HEIGHTS_M = (1.3, 2.4, 1.8)
_FLIP_YZ = np.diag([1.0, -1.0, -1.0, 1.0])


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


def make_rig(*, n_cameras=6, width=640, height=480, radius_m=3.5, heights_m=DEFAULT_HEIGHTS_M,
             fov_deg=65.0, target=DEFAULT_TARGET, positions=None, azimuth0_deg=20.0):
    """A calibrated rig of ideal pinhole cameras aimed at the dancer.

    Parameters
    ----------
    n_cameras : int
    width, height : int
        Image size in pixels.
    radius_m : float
        Distance of the cameras from the vertical axis through the volume centre.
    heights_m : sequence of float
        Camera heights, cycled over the cameras.
    fov_deg : float
        Horizontal field of view.
    target : np.ndarray [shape=(3,)]
        Point every camera is aimed at (m).
    positions : np.ndarray [shape=(n_cameras, 3)], optional
        Explicit camera centres; replace the circle.
    azimuth0_deg : float
        Azimuth of the first camera on the circle.

    Returns
    -------
    CameraGroup
        Cameras named ``cam00``, ``cam01``, ...
    """
    if n_cameras < 1 or width < 1 or height < 1 or not 0 < fov_deg < 180:
        raise InputError(f"rig: need n_cameras, width, height >= 1 and 0 < fov_deg < 180; got "
                         f"{n_cameras}, {width}, {height}, {fov_deg}")
    if positions is None:
        az = np.deg2rad(azimuth0_deg) + 2 * np.pi * np.arange(n_cameras) / n_cameras
        z = np.resize(np.asarray(heights_m, float), n_cameras)
        positions = np.column_stack([radius_m * np.cos(az), radius_m * np.sin(az), z])
    positions = np.asarray(positions, dtype=float)
    if positions.shape != (n_cameras, 3):
        raise InputError(f"rig: positions of shape {positions.shape}, expected ({n_cameras}, 3)")
    f = (width / 2) / np.tan(np.deg2rad(fov_deg) / 2)
    K = np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
    cameras = []
    for i, c in enumerate(positions):
        R = look_at(c, target)
        rvec = cv2.Rodrigues(R)[0].ravel()
        cameras.append(Camera(name=f"cam{i:02d}", size=(width, height), matrix=K,
                              rotation=rvec, translation=-R @ c, distortions=np.zeros(5)))
    return CameraGroup(cameras)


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
