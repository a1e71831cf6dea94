"""The triangulation baseline: robust multi-view DLT per marker, then per-frame IK.

What a practitioner would do with aniposelib or Pose2Sim, and the initialiser of the
particle filter:

1. **Triangulation with outlier rejection** (per frame, per marker colour). Every pair
   of cameras and every pair of their blobs of one colour gives a two-view DLT
   hypothesis; it is reprojected into all cameras and supported by each camera holding
   a blob of that colour within ``inlier_px``. The best-supported hypothesis (most
   cameras, then smallest summed error; the first in camera-pair order on a tie) is
   re-triangulated by DLT over its inlier blobs, those blobs are removed, and the search
   repeats for the next marker sharing the colour (left/right). A point needs at least
   two supporting cameras; otherwise NaN. The resulting points are unlabelled within a
   colour. The inlier distance of each camera is ``inlier_share`` times the marker's
   expected image radius there (:func:`dancebench.capture.markers.marker_radius_px`: a
   supporting blob's centre lies within the imaged ball), so it means the same distance
   in metres in every camera; ``inlier_px`` when the marker size or the rig centre is
   unknown (:func:`inlier_thresholds`). A fixed pixel count would accept the ghost
   crossing of two same-coloured markers' rays in a far, wide camera where a pixel spans
   centimetres.

   The DLT (Hartley & Zisserman 2004, section 12.2) stacks the rows ``u P_3 - P_1`` and
   ``v P_3 - P_2`` of every view. The two-view hypotheses, only scored, take the
   inhomogeneous solution (``X = (x, y, z, 1)``, 3 x 3 normal equations); the final point
   the homogeneous one (the right singular vector of the smallest singular value). Every
   hypothesis of every colour and every frame of a chunk is solved in one batched call,
   and the second marker of a shared colour reuses the hypotheses of the first with the
   taken blobs masked out, so a chunk costs a few array operations instead of a Python
   loop per hypothesis.
2. **Inverse kinematics** (:class:`dancebench.capture.ik.PoseFitter`): a bounded
   Levenberg-Marquardt fit with the chain's Jacobian in closed form, warm-started from
   the previous frame. A warm fit whose RMS residual exceeds ``refit_m`` (a swap or a
   fast turn the single start did not follow) is re-fitted from ``n_yaw_starts``
   headings, and the better fit kept; so is the first frame.

A frame with fewer than ``min_points`` triangulated markers keeps the previous pose and
is flagged. Conventions: metres, radians, DoF order of ``body.json``; detections as in
:mod:`dancebench.capture.markers`, undistorted (pinhole pixels).

This module offers :class:`TriangulateSettings`, :func:`inlier_thresholds`,
:func:`triangulate_frames` (a chunk of frames), :func:`triangulate_frame` (one frame),
:class:`TriangulationTracker` (the baseline), :func:`track_chunk` (any tracker over a
chunk of frames) and :func:`track_frames` (over stored detections).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from dancebench.capture.ik import PoseFitter
from dancebench.capture.markers import marker_radius_px


@dataclass(frozen=True)
class TriangulateSettings:
    """Settings of the triangulation baseline (see the module docstring).

    ``refit_m`` is the warm fit's RMS residual (m) above which the multi-start fit is
    tried; ``chunk_frames`` the number of frames triangulated in one batch.
    """

    inlier_px: float = 6.0
    min_points: int = 4
    prior_weight: float = 0.01
    inlier_share: float = 1.0
    refit_m: float = 0.03
    chunk_frames: int = 32


def inlier_thresholds(cameras, body, settings):
    """Inlier distance of every camera (pixels), see the module docstring.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
    body : dancebench.body.Body
        Its ``marker_radius_m`` (``body.json``), when given, sets the scale.
    settings : TriangulateSettings

    Returns
    -------
    inlier_px : np.ndarray [shape=(C,)]
    """
    radius = marker_radius_px(cameras, body.spec.get("marker_radius_m"))
    return np.array([settings.inlier_px if r is None else settings.inlier_share * r
                     for r in radius])


def triangulate_frames(cameras, uv, colour, *, inlier_px=6.0):
    """Robustly triangulate the markers of a chunk of frames, unlabelled within a colour.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
    uv : np.ndarray [shape=(C, F, S, 2)]
        Undistorted detections per camera, frame and slot (NaN where none).
    colour : np.ndarray [shape=(S,), dtype=int]
        Colour of each slot.
    inlier_px : float or np.ndarray [shape=(C,)]
        Reprojection distance under which a blob supports a hypothesis, per camera when
        an array (:func:`inlier_thresholds`).

    Returns
    -------
    points : np.ndarray [shape=(F, S, 3)]
        One point per slot of each colour (unordered within the colour), NaN where
        fewer than two cameras agree.
    n_views : np.ndarray [shape=(F, S), dtype=int]
        Number of cameras each point was triangulated from.
    """
    uv = np.asarray(uv, dtype=float)
    colour = np.asarray(colour, dtype=int)
    C, F, S = uv.shape[:3]
    P = cameras.projection_matrices
    threshold = np.broadcast_to(np.asarray(inlier_px, dtype=float), (C,))
    points = np.full((F, S, 3), np.nan)
    n_views = np.zeros((F, S), dtype=int)
    groups = {}  # colours by number of slots, so each size is one batch
    for k in np.unique(colour):
        slots = np.flatnonzero(colour == k)
        groups.setdefault(len(slots), []).append(slots)
    for members in groups.values():
        slots = np.array(members)                                       # (G, n)
        blobs = np.moveaxis(uv[:, :, slots], 0, 2)                      # (F, G, C, n, 2)
        points[:, slots], n_views[:, slots] = _triangulate_colours(P, blobs, threshold)
    return points, n_views


def triangulate_frame(cameras, uv, colour, *, inlier_px=6.0):
    """:func:`triangulate_frames` of one frame ``uv`` (C, S, 2): points (S, 3), n_views (S,)."""
    points, n_views = triangulate_frames(cameras, np.asarray(uv, dtype=float)[:, None],
                                         colour, inlier_px=inlier_px)
    return points[0], n_views[0]


@lru_cache(maxsize=32)
def _hypothesis_views(C, n):
    """Camera and blob of both views of every hypothesis, in (a, b, i, j) order, (4, H)."""
    rows = [(a, i, b, j) for a in range(C) for b in range(a + 1, C)
            for i in range(n) for j in range(n)]
    return np.array(rows, dtype=int).reshape(-1, 4).T


def _triangulate_colours(P, blobs, threshold):
    """The module's robust triangulation of G colours of n slots each.

    ``blobs`` (F, G, C, n, 2) -> points (F, G, n, 3) and view counts (F, G, n).
    """
    F, G, C, n = blobs.shape[:4]
    a, i, b, j = _hypothesis_views(C, n)
    free = np.isfinite(blobs[..., 0])                                   # (F, G, C, n)
    pairs = np.stack([blobs[:, :, a, i], blobs[:, :, b, j]], axis=-2)   # (F, G, H, 2, 2)
    X = _dlt(P[np.stack([a, b], axis=-1)], pairs)                       # (F, G, H, 3)
    xc = np.einsum("cij,fghj->fghci", P[:, :, :3], X) + P[:, :, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = np.where(xc[..., 2:] > 0, xc[..., :2] / xc[..., 2:], np.nan)  # (F, G, H, C, 2)
    dx = proj[..., 0, None] - blobs[:, :, None, :, :, 0]                  # (F, G, H, C, n)
    dy = proj[..., 1, None] - blobs[:, :, None, :, :, 1]
    dist2 = dx * dx + dy * dy
    dist2[~np.isfinite(dist2)] = np.inf
    points = np.full((F, G, n, 3), np.nan)
    n_views = np.zeros((F, G, n), dtype=int)
    f, g = np.indices((F, G))
    threshold2 = threshold**2
    for r in range(n):  # the r-th marker of each colour, from the blobs still free
        pick = dist2.argmin(axis=-1)                                    # (F, G, H, C)
        best2 = np.take_along_axis(dist2, pick[..., None], axis=-1)[..., 0]
        inlier = best2 < threshold2
        support = inlier.sum(axis=-1)
        score = support * 1e3 - np.sqrt(np.where(inlier, best2, 0.0)).sum(axis=-1)
        valid = free[:, :, a, i] & free[:, :, b, j]
        h = np.argmax(np.where(valid, score, -np.inf), axis=-1)        # (F, G)
        ok = valid[f, g, h] & (support[f, g, h] >= 2)
        cams = inlier[f, g, h] & ok[..., None]                          # (F, G, C)
        chosen = pick[f, g, h]
        c = np.arange(C)
        points[:, :, r] = _dlt(P, blobs[f[..., None], g[..., None], c, chosen], weights=cams,
                               homogeneous=True)
        n_views[:, :, r] = cams.sum(axis=-1)
        taken = np.zeros_like(free)
        taken[f[..., None], g[..., None], c, chosen] = cams
        free &= ~taken
        if r + 1 < n:
            dist2[np.broadcast_to(taken[:, :, None], dist2.shape)] = np.inf
    return points, n_views


def _dlt(P, uv, *, weights=None, homogeneous=False):
    """The linear triangulation of the module docstring, batched.

    ``P`` (..., V, 3, 4) and ``uv`` (..., V, 2) broadcast; ``weights`` (..., V) (0 drops
    a view; default 1 for every finite pixel). ``homogeneous`` solves by SVD, else by the
    inhomogeneous normal equations. Returns (..., 3), NaN with fewer than two views.
    """
    seen = np.all(np.isfinite(uv), axis=-1)
    w = np.where(seen, 1.0 if weights is None else weights, 0.0)
    u = np.where(seen, uv[..., 0], 0.0)[..., None]
    v = np.where(seen, uv[..., 1], 0.0)[..., None]
    rows = np.stack([u * P[..., 2, :] - P[..., 0, :], v * P[..., 2, :] - P[..., 1, :]],
                    axis=-2) * w[..., None, None]                       # (..., V, 2, 4)
    A = rows.reshape(rows.shape[:-3] + (-1, 4))
    ok = np.count_nonzero(w > 0, axis=-1) >= 2
    X = np.full(ok.shape + (3,), np.nan)
    if not np.any(ok):
        return X
    A = A[ok]
    if homogeneous:
        h = np.linalg.svd(A)[2][..., -1, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            X[ok] = h[..., :3] / h[..., 3:]
        return X
    M, rhs = A[..., :3], -A[..., 3]
    normal = np.swapaxes(M, -1, -2) @ M
    moment = np.einsum("...ki,...k->...i", M, rhs)[..., None]
    try:
        X[ok] = np.linalg.solve(normal, moment)[..., 0]
    except np.linalg.LinAlgError:  # parallel rays: the least-norm solution
        X[ok] = (np.linalg.pinv(normal) @ moment)[..., 0]
    return X


class TriangulationTracker:
    """The baseline tracker: robust triangulation plus warm-started IK, frame by frame.

    Parameters
    ----------
    body : dancebench.body.Body
    cameras : dancebench.capture.cameras.CameraGroup
        In the order of the detections' cameras.
    colour : np.ndarray [shape=(S,), dtype=int]
        Colour of each detection slot (:attr:`MarkerDetections.colour`).
    settings : TriangulateSettings, optional
        Frames with fewer than ``min_points`` triangulated markers hold the previous
        pose (the rest pose before the first fit) and are flagged.
    """

    def __init__(self, body, cameras, colour, settings=None):
        self.body = body
        self.cameras = cameras
        self.colour = np.asarray(colour, dtype=int)
        self.settings = settings or TriangulateSettings()
        self.fitter = PoseFitter(body, self.colour, prior_weight=self.settings.prior_weight)
        self.inlier_px = inlier_thresholds(cameras, body, self.settings)
        self.pose = None
        #: number of warm fits re-done from every heading (``refit_m``)
        self.refits = 0

    def step(self, uv):
        """Fit one frame.

        Parameters
        ----------
        uv : np.ndarray [shape=(C, S, 2)]
            This frame's undistorted detections.

        Returns
        -------
        pose : np.ndarray [shape=(n_dof,)]
        residual_m : float
            RMS marker residual of the fit (NaN when held).
        held : bool
        """
        angles, residual, held = self.step_frames(np.asarray(uv, dtype=float)[:, None])
        return angles[0], float(residual[0]), bool(held[0])

    def step_frames(self, uv):
        """Fit a chunk of frames in order (triangulated in one batch).

        Parameters
        ----------
        uv : np.ndarray [shape=(C, F, S, 2)]
            Undistorted detections.

        Returns
        -------
        angles : np.ndarray [shape=(F, n_dof)]
        residual_m : np.ndarray [shape=(F,)]
        held : np.ndarray [shape=(F,), dtype=bool]
        """
        points, _ = triangulate_frames(self.cameras, uv, self.colour,
                                       inlier_px=self.inlier_px)
        F = points.shape[0]
        angles, residual = np.empty((F, self.body.n_dof)), np.full(F, np.nan)
        held = np.zeros(F, dtype=bool)
        for t in range(F):
            angles[t], residual[t], held[t] = self._fit(points[t])
        return angles, residual, held

    def _fit(self, points):
        if np.count_nonzero(np.isfinite(points[:, 0])) < self.settings.min_points:
            pose = self.body.rest_pose() if self.pose is None else self.pose
            return pose.copy(), float("nan"), True
        pose, rms = self.fitter.fit(points, self.pose)
        if self.pose is not None and not rms <= self.settings.refit_m:
            self.refits += 1
            cold = self.fitter.fit(points)
            if cold[1] < rms:
                pose, rms = cold
        self.pose = pose
        return pose.copy(), rms, False

    def track(self, detections, *, progress=None):
        """Fit every frame of ``detections``.

        Returns
        -------
        angles : np.ndarray [shape=(T, n_dof)]
        residual_m : np.ndarray [shape=(T,)]
        held : np.ndarray [shape=(T,), dtype=bool]
        """
        return track_frames(self, self.cameras, detections, progress,
                            chunk_frames=self.settings.chunk_frames)


def track_chunk(tracker, uv):
    """Advance a tracker over a chunk of frames: its ``step_frames``, else ``step`` per frame.

    Parameters
    ----------
    tracker : TriangulationTracker or dancebench.capture.apf.AnnealedParticleFilter
    uv : np.ndarray [shape=(C, F, S, 2)]
        Undistorted detections.

    Returns
    -------
    angles : np.ndarray [shape=(F, n_dof)]
    score : np.ndarray [shape=(F,)]
        The tracker's per-frame score (residual or log-likelihood).
    held : np.ndarray [shape=(F,), dtype=bool]
    """
    if hasattr(tracker, "step_frames"):
        return tracker.step_frames(uv)
    F = uv.shape[1]
    angles, score = np.empty((F, tracker.body.n_dof)), np.full(F, np.nan)
    held = np.zeros(F, dtype=bool)
    for t in range(F):
        angles[t], score[t], held[t] = tracker.step(uv[:, t])
    return angles, score, held


def track_frames(tracker, cameras, detections, progress=None, *, chunk_frames=32):
    """Run a tracker over every frame of ``detections`` (undistorted first), in chunks.

    Parameters
    ----------
    tracker : TriangulationTracker or dancebench.capture.apf.AnnealedParticleFilter
    cameras : dancebench.capture.cameras.CameraGroup
    detections : dancebench.capture.markers.MarkerDetections
    progress : callable, optional
        Called with the number of frames done.
    chunk_frames : int
        Frames handed to :func:`track_chunk` at once.

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
    score : np.ndarray [shape=(T,)]
        The tracker's per-frame score (residual or log-likelihood).
    held : np.ndarray [shape=(T,), dtype=bool]
    """
    T = detections.n_frames
    uv = np.stack([c.undistort(u) for c, u in zip(cameras, detections.uv, strict=True)])
    angles = np.empty((T, tracker.body.n_dof))
    score = np.full(T, np.nan)
    held = np.zeros(T, dtype=bool)
    for t0 in range(0, T, chunk_frames):
        t1 = min(T, t0 + chunk_frames)
        angles[t0:t1], score[t0:t1], held[t0:t1] = track_chunk(tracker, uv[:, t0:t1])
        if progress is not None:
            progress(t1)
    return angles, score, held
