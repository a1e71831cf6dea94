"""A tiny synthetic world for the capture tests: a camera ring, smooth motion, detections.

Shared by ``tests/test_capture_*.py`` and the likelihood benchmark; it needs neither
the renderer nor the take writer, so the tracker is tested on known detections.
"""

import numpy as np

from dancebench.body import Body
from dancebench.capture.cameras import Camera, CameraGroup
from dancebench.capture.markers import MarkerDetections, marker_colour_groups
from dancebench.rotations import expmap_to_matrix, matrix_to_expmap
from synth_data.bodies import default_body_spec


def default_body():
    return Body(default_body_spec(), source="default")


def ring_rig(n=6, *, radius_m=3.0, height_m=1.4, size=(640, 480), focal_px=520.0,
             target=(0.0, 0.0, 0.9)):
    """``n`` cameras on a ring around the origin, each looking at ``target``."""
    cams = []
    target = np.asarray(target, dtype=float)
    for i in range(n):
        a = 2 * np.pi * i / n + 0.3
        centre = np.array([radius_m * np.cos(a), radius_m * np.sin(a), height_m])
        z = (target - centre) / np.linalg.norm(target - centre)
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        K = [[focal_px, 0, size[0] / 2 - 0.5], [0, focal_px, size[1] / 2 - 0.5], [0, 0, 1]]
        cams.append(Camera(f"cam{i:02d}", size, K, matrix_to_expmap(R), -R @ centre))
    return CameraGroup(cams)


def smooth_motion(body, n_frames, *, fps=30.0, rng=0, speed=1.0):
    """A smooth dance-like motion within the joint limits, shape (T, n_dof)."""
    rng = np.random.default_rng(rng)
    t = np.arange(n_frames) / fps
    rest = body.rest_pose()
    span = body.upper - body.lower
    angles = np.empty((n_frames, body.n_dof))
    for j, d in enumerate(body.dofs):
        f = rng.uniform(0.3, 1.2, 3) * speed
        ph = rng.uniform(0, 2 * np.pi, 3)
        wave = np.sum(np.sin(2 * np.pi * f[:, None] * t + ph[:, None]), axis=0) / 3
        if d.role == "translation":
            amp = 0.04 if d.name.endswith("tz") else 0.4
            angles[:, j] = rest[j] + amp * wave
        elif d.role == "hinge":
            angles[:, j] = d.limits[0] + 0.2 + 0.5 * span[j] * (0.5 + 0.5 * wave)
        elif d.name.startswith("root") and d.name.endswith("rz"):
            angles[:, j] = 1.5 * wave
        else:
            angles[:, j] = 0.25 * span[j] * wave
    return body.clip(angles)


def turning_motion(body, n_frames, *, start_yaw=np.pi - 0.2, turns=1.0, rng=0):
    """:func:`smooth_motion` turned about the vertical from ``start_yaw`` by ``turns``."""
    angles = smooth_motion(body, n_frames, rng=rng)
    yaw = start_yaw + 2 * np.pi * turns * np.arange(n_frames) / max(n_frames - 1, 1)
    rot = body.root_rotation
    Rz = expmap_to_matrix(np.stack([0 * yaw, 0 * yaw, yaw], axis=-1))
    angles[:, rot] = matrix_to_expmap(Rz @ expmap_to_matrix(angles[:, rot]))
    return body.clip(angles)


def synthetic_detections(body, cameras, angles, *, noise_px=0.3, dropout=0.0, rng=0):
    """Detections of the true markers: noise, dropout and side swaps within a colour."""
    rng = np.random.default_rng(rng)
    uv = cameras.project(body.marker_positions(angles))          # (C, T, M, 2)
    uv = uv + rng.normal(0, noise_px, uv.shape)
    w, h = cameras[0].size
    outside = (uv[..., 0] < 0) | (uv[..., 0] > w - 1) | (uv[..., 1] < 0) | (uv[..., 1] > h - 1)
    drop = outside | (rng.random(uv.shape[:3]) < dropout)
    uv[drop] = np.nan
    colour, _ = marker_colour_groups(body)
    for k in np.unique(colour):
        slots = np.flatnonzero(colour == k)
        if len(slots) == 2:
            swap = rng.random(uv.shape[:2]) < 0.5
            a, b = uv[:, :, slots[0]].copy(), uv[:, :, slots[1]].copy()
            uv[:, :, slots[0]] = np.where(swap[..., None], b, a)
            uv[:, :, slots[1]] = np.where(swap[..., None], a, b)
    conf = np.where(np.isfinite(uv[..., 0]), 1.0, 0.0)
    return MarkerDetections(uv, conf, colour, cameras.names, [m.name for m in body.markers])
