"""Extrinsic initialisation and bundle adjustment of a ChArUco calibration.

The geometry behind :func:`dancebench.capture.calibrate.calibrate` (see its module
docstring for the method and references). Poses are 4x4 rigid transforms; ``board[c][k]``
maps board points to camera ``c`` in frame ``k``, ``cameras[c]`` maps the first camera's
frame to camera ``c``.

This module offers :func:`relative_poses` and :func:`adjust`.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

#: Scale of the soft-L1 loss of the bundle adjustment (pixels).
LOSS_SCALE_PX = 1.0
#: Most residual evaluations of the bundle adjustment.
MAX_EVALUATIONS = 60
_N_INTR = 8  # fx, fy, cx, cy, k1, k2, p1, p2
_FLOOR = "floor"
_FLIP = np.diag([1.0, -1.0, -1.0])  # world -> board on the floor: z up is board -z


def _transform(rvec, tvec):
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=float))[0]
    T[:3, 3] = np.ravel(tvec)
    return T


def _rt(T):
    return cv2.Rodrigues(T[:3, :3])[0].ravel(), T[:3, 3].copy()


def _mean_pose(transforms):
    """Chordal mean of the rotations (SVD projection of their sum), median translation."""
    rotations = np.sum([T[:3, :3] for T in transforms], axis=0)
    u, _, vt = np.linalg.svd(rotations)
    mean = np.eye(4)
    mean[:3, :3] = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    mean[:3, 3] = np.median([T[:3, 3] for T in transforms], axis=0)
    return mean


def relative_poses(names, observations, intrinsics):
    """Initial camera poses (first camera's frame) and board poses per view.

    Parameters
    ----------
    names : list of str
    observations : dict
        Camera -> frame -> (object points (N, 3), image points (N, 2)).
    intrinsics : dict
        Camera -> (K, distortions).

    Returns
    -------
    dict
        ``cameras`` (camera -> 4x4, first camera frame -> camera) and ``board``
        (camera -> frame -> 4x4, board -> camera).
    """
    board = {}
    for n in names:
        K, dist = intrinsics[n]
        board[n] = {}
        for k, (obj, img) in observations[n].items():
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist)
            if ok:
                board[n][k] = _transform(rvec, tvec)
    cameras = {names[0]: np.eye(4)}
    while len(cameras) < len(names):
        shared, a, b = max((len(set(board[a]) & set(board[b])), a, b)
                           for a in cameras for b in names if b not in cameras)
        frames = set(board[a]) & set(board[b])
        a_to_b = _mean_pose([board[b][k] @ np.linalg.inv(board[a][k]) for k in frames])
        cameras[b] = a_to_b @ cameras[a]
    return {"cameras": cameras, "board": board}


def _board_key(k, floor_frames):
    return _FLOOR if k < floor_frames else k


def _initial_boards(names, poses, floor_frames):
    """Board pose (board -> first camera) per board key, averaged over the cameras."""
    estimates = {}
    for n in names:
        to_ref = np.linalg.inv(poses["cameras"][n])
        for k, T in poses["board"][n].items():
            estimates.setdefault(_board_key(k, floor_frames), []).append(to_ref @ T)
    return {key: _mean_pose(ts) for key, ts in estimates.items()}


class _Problem:
    """The parameter vector and residuals of the bundle adjustment."""

    def __init__(self, names, observations, boards, floor_frames):
        self.names = names
        self.keys = list(boards)
        self.views = [(ci, n, k, _board_key(k, floor_frames)) for ci, n in enumerate(names)
                      for k in observations[n] if _board_key(k, floor_frames) in boards]
        self.observations = observations
        self.n_cam = len(names)
        self.extr0 = self.n_cam * _N_INTR
        self.board0 = self.extr0 + 6 * (self.n_cam - 1)
        self.board_index = {key: i for i, key in enumerate(self.keys)}

    def pack(self, intrinsics, cameras, boards):
        x = [np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], dist[:4]]
             for K, dist in (intrinsics[n] for n in self.names)]
        x += [np.r_[_rt(cameras[n])] for n in self.names[1:]]
        x += [np.r_[_rt(boards[key])] for key in self.keys]
        return np.concatenate(x)

    def camera(self, x, ci):
        fx, fy, cx, cy, *dist = x[ci * _N_INTR:(ci + 1) * _N_INTR]
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        if ci == 0:
            return K, np.r_[dist, 0.0], np.zeros(3), np.zeros(3)
        e = x[self.extr0 + 6 * (ci - 1):self.extr0 + 6 * ci]
        return K, np.r_[dist, 0.0], e[:3], e[3:]

    def board(self, x, key):
        b = x[self.board0 + 6 * self.board_index[key]:][:6]
        return b[:3], b[3:]

    def residuals(self, x):
        out = []
        for ci, n, k, key in self.views:
            obj, img = self.observations[n][k]
            K, dist, rvec, tvec = self.camera(x, ci)
            brvec, btvec = self.board(x, key)
            points = obj @ cv2.Rodrigues(brvec)[0].T + btvec
            uv = cv2.projectPoints(points, rvec, tvec, K, dist)[0].reshape(-1, 2)
            out.append((uv - img).ravel())
        return np.concatenate(out)

    def sparsity(self, n_params):
        rows = sum(2 * len(self.observations[n][k][0]) for _, n, k, _ in self.views)
        pattern = lil_matrix((rows, n_params), dtype=int)
        r = 0
        for ci, n, k, key in self.views:
            m = 2 * len(self.observations[n][k][0])
            pattern[r:r + m, ci * _N_INTR:(ci + 1) * _N_INTR] = 1
            if ci > 0:
                pattern[r:r + m, self.extr0 + 6 * (ci - 1):self.extr0 + 6 * ci] = 1
            b = self.board0 + 6 * self.board_index[key]
            pattern[r:r + m, b:b + 6] = 1
            r += m
        return pattern


def adjust(names, observations, intrinsics, poses, *, floor_frames):
    """Bundle-adjust every camera and board pose, then move to the floor board's frame.

    Parameters
    ----------
    names, observations, intrinsics
        As for :func:`relative_poses`.
    poses : dict
        Its result.
    floor_frames : int
        Leading frames that share the one board pose on the floor.

    Returns
    -------
    dict
        ``K`` and ``dist`` (5 values, k3 = 0) per camera, ``world`` (camera -> (rvec,
        tvec) world -> camera), ``rms_px`` (RMS corner distance), ``rms_by_camera`` and
        ``n_frames`` (board poses adjusted, the floor counted once).
    """
    boards = _initial_boards(names, poses, floor_frames)
    problem = _Problem(names, observations, boards, floor_frames)
    x0 = problem.pack(intrinsics, poses["cameras"], boards)
    fit = least_squares(problem.residuals, x0, jac_sparsity=problem.sparsity(len(x0)),
                        loss="soft_l1", f_scale=LOSS_SCALE_PX, x_scale="jac", method="trf",
                        max_nfev=MAX_EVALUATIONS, ftol=1e-6)
    x = fit.x
    residual = problem.residuals(x).reshape(-1, 2)
    distance = np.hypot(residual[:, 0], residual[:, 1])
    owner = np.concatenate([[n] * len(observations[n][k][0]) for _, n, k, _ in problem.views])
    floor_r, floor_t = problem.board(x, _FLOOR)
    world_to_ref = np.eye(4)
    world_to_ref[:3, :3] = cv2.Rodrigues(floor_r)[0] @ _FLIP
    world_to_ref[:3, 3] = floor_t
    result = {"K": {}, "dist": {}, "world": {},
              "rms_px": float(np.sqrt(np.mean(distance ** 2))),
              "rms_by_camera": {n: float(np.sqrt(np.mean(distance[owner == n] ** 2)))
                                for n in names},
              "n_frames": len(problem.keys)}
    for ci, n in enumerate(names):
        K, dist, rvec, tvec = problem.camera(x, ci)
        result["K"][n], result["dist"][n] = K, dist
        result["world"][n] = _rt(_transform(rvec, tvec) @ world_to_ref)
    return result
