"""The triangulation baseline: robust multi-view DLT per marker, then per-frame IK.

What a practitioner would do with aniposelib or Pose2Sim, and the initialiser of the
particle filter:

1. **Triangulation with outlier rejection** (per frame, per marker colour). Every pair
   of cameras and every pair of their blobs of one colour gives a two-view DLT
   hypothesis; it is reprojected into all cameras and supported by each camera holding
   a blob of that colour within ``inlier_px``. The best-supported hypothesis (most
   cameras, then smallest summed error) is re-triangulated by DLT over its inlier blobs,
   those blobs are removed, and the search repeats for the next marker sharing the
   colour (left/right). A point needs at least two supporting cameras; otherwise NaN.
   The resulting points are unlabelled within a colour. The inlier distance of each camera
   is ``inlier_share`` times the marker's expected image radius there
   (:func:`dancebench.capture.markers.marker_radius_px`: a supporting blob's centre lies
   within the imaged ball), so it means the same distance in metres in every camera;
   ``inlier_px`` when the marker size or the rig centre is unknown
   (:func:`inlier_thresholds`). A fixed pixel count would accept the ghost crossing of two
   same-coloured markers' rays in a far, wide camera where a pixel spans centimetres.
2. **Inverse kinematics** by bounded least squares (``scipy.optimize.least_squares``,
   trust-region reflective, joint limits as bounds) of the model markers against the
   triangulated points, warm-started from the previous frame. Points of a shared colour
   are assigned to the model markers by the cheaper of the two orders (distance to the
   warm start plus ``BONE_WEIGHT`` times the bone-length mismatch to the parent marker,
   both squared); a pair fitted worse than ``flip_m`` is re-fitted swapped. A small
   Tikhonov term ``prior_weight * (x - x_start)`` keeps DoF the markers leave
   unobserved (upper-arm twist with a straight elbow) at their previous value. With no
   previous frame the fit starts from the rest pose at the triangulated pelvis, turned
   to ``n_yaw_starts`` headings, and keeps the best.

A frame with fewer than ``min_points`` triangulated markers keeps the previous pose and
is flagged. Conventions: metres, radians, DoF order of ``body.json``; detections as in
:mod:`dancebench.capture.markers`.

This module offers :class:`TriangulateSettings`, :func:`inlier_thresholds`,
:func:`triangulate_frame`,
:class:`PoseFitter` (IK), :class:`TriangulationTracker` (the baseline) and
:func:`track_frames` (any tracker over stored detections).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from dancebench.capture.markers import marker_radius_px
from dancebench.errors import InputError

#: Weight of a squared bone-length mismatch against a squared distance to the warm start
#: when ordering the points of a shared colour: a wrong order shows as centimetres of
#: bone mismatch but may sit closer to a drifted warm start.
BONE_WEIGHT = 100.0


@dataclass(frozen=True)
class TriangulateSettings:
    """Settings of the triangulation baseline (see the module docstring)."""

    inlier_px: float = 6.0
    min_points: int = 4
    prior_weight: float = 0.01
    inlier_share: float = 1.0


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


def triangulate_frame(cameras, uv, colour, *, inlier_px=6.0):
    """Robustly triangulate the markers of one frame, unlabelled within a colour.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
    uv : np.ndarray [shape=(C, S, 2)]
        Detections per camera and slot (NaN where none).
    colour : np.ndarray [shape=(S,), dtype=int]
        Colour of each slot.
    inlier_px : float or np.ndarray [shape=(C,)]
        Reprojection distance under which a blob supports a hypothesis, per camera when
        an array (:func:`inlier_thresholds`).

    Returns
    -------
    points : np.ndarray [shape=(S, 3)]
        One point per slot of each colour (unordered within the colour), NaN where
        fewer than two cameras agree.
    n_views : np.ndarray [shape=(S,), dtype=int]
        Number of cameras each point was triangulated from.
    """
    uv = np.asarray(uv, dtype=float)
    C, S = uv.shape[0], uv.shape[1]
    points = np.full((S, 3), np.nan)
    n_views = np.zeros(S, dtype=int)
    for k in np.unique(colour):
        slots = np.flatnonzero(colour == k)
        blobs = uv[:, slots]                                     # (C, n, 2)
        free = np.isfinite(blobs[..., 0])
        for slot in slots:
            hyp = _hypotheses(blobs, free)
            if hyp.shape[1] == 0:
                break
            X = cameras.triangulate(hyp)                         # (H, 3)
            err = _blob_errors(cameras, X, blobs, free)          # (H, C, n)
            best = err.min(axis=-1)                              # (H, C)
            inl = best < inlier_px
            support = inl.sum(axis=1)
            score = support * 1e3 - np.where(inl, best, 0).sum(axis=1)
            score[~np.isfinite(score)] = -np.inf
            h = int(np.argmax(score))
            if support[h] < 2:
                break
            pick = np.argmin(err[h], axis=-1)                    # (C,)
            cams = np.flatnonzero(inl[h])
            sel = np.full((C, 1, 2), np.nan)
            sel[cams, 0] = blobs[cams, pick[cams]]
            points[slot] = cameras.triangulate(sel)[0]
            n_views[slot] = len(cams)
            free[cams, pick[cams]] = False
    return points, n_views


def _hypotheses(blobs, free):
    """Two-view pixel sets of every camera pair and blob pair, shape (C, H, 2)."""
    C, n = free.shape
    rows = []
    for a in range(C):
        for b in range(a + 1, C):
            for i in np.flatnonzero(free[a]):
                for j in np.flatnonzero(free[b]):
                    rows.append((a, i, b, j))
    hyp = np.full((C, len(rows), 2), np.nan)
    for h, (a, i, b, j) in enumerate(rows):
        hyp[a, h], hyp[b, h] = blobs[a, i], blobs[b, j]
    return hyp


def _blob_errors(cameras, X, blobs, free):
    """Distance (px) of each hypothesis's projection to each free blob, shape (H, C, n)."""
    proj = cameras.project_batch(X[None])[0]                    # (C, H, 2)
    d = np.linalg.norm(proj[:, :, None, :] - blobs[:, None, :, :], axis=-1)  # (C, H, n)
    d = np.where(free[:, None, :] & np.isfinite(d), d, np.inf)
    return d.transpose(1, 0, 2)


class PoseFitter:
    """Inverse kinematics of the body markers to 3D points (see the module docstring).

    Parameters
    ----------
    body : dancebench.body.Body
    colour : np.ndarray [shape=(M,), dtype=int]
        Colour of each marker; markers sharing a colour are assigned by the fit.
    prior_weight : float
        Weight (m per rad or m per m) of the pull towards the starting pose.
    n_yaw_starts : int
        Headings tried when there is no previous pose.
    max_nfev : int
        Iteration cap of each least-squares fit.
    flip_m : float
        A shared-colour pair whose fitted residual exceeds this (m) is re-fitted with its
        two points swapped, and the better fit kept.
    """

    def __init__(self, body, colour, *, prior_weight=0.01, n_yaw_starts=8, max_nfev=30,
                 flip_m=0.03):
        self.body = body
        self.colour = np.asarray(colour, dtype=int)
        self.prior_weight = float(prior_weight)
        self.n_yaw_starts = int(n_yaw_starts)
        self.max_nfev = int(max_nfev)
        self.flip_m = float(flip_m)
        self.pairs = [np.flatnonzero(self.colour == k) for k in np.unique(self.colour)
                      if np.count_nonzero(self.colour == k) == 2]
        if any(np.count_nonzero(self.colour == k) > 2 for k in np.unique(self.colour)):
            raise InputError("the IK assigns at most two markers per colour; body.json "
                             "gives more markers one colour")
        self._yaw = next((i for i, d in enumerate(body.dofs) if d.name.endswith("rz")
                          and d.joint == body.joint_names[0]), None)
        # parent marker of each marker (on the nearest ancestor joint with one) and the
        # rest-pose distance to it: a bone length when both sit on joint centres
        joint_marker = {j: m for m, j in enumerate(body.marker_joints)}
        self.parent_marker = np.full(len(self.colour), -1)
        for m, j in enumerate(body.marker_joints):
            p = body.parents[j]
            while p >= 0 and p not in joint_marker:
                p = body.parents[p]
            self.parent_marker[m] = joint_marker.get(p, -1)
        rest = body.marker_positions(body.rest_pose())
        self.bone = np.where(self.parent_marker >= 0, np.linalg.norm(
            rest - rest[self.parent_marker], axis=-1), 0.0)
        self.pairs.sort(key=lambda pair: body.marker_joints[pair[0]])

    def assign(self, pose, points):
        """Reorder the points of each shared colour to the markers of ``pose``.

        The order of a pair ``(i, j)`` minimises the squared distances to the model
        markers of ``pose`` plus the squared bone-length mismatches to the (already
        assigned) parent markers, so a knee point stays with its own hip.
        """
        model = self.body.marker_positions(pose)
        out = points.copy()
        for i, j in self.pairs:
            a, b = points[i], points[j]
            if self._order_cost(model, out, (i, j), (b, a)) < \
                    self._order_cost(model, out, (i, j), (a, b)):
                out[i], out[j] = b, a
        return out

    def _order_cost(self, model, assigned, markers, points):
        """Cost of giving ``points`` to ``markers``: warm-start distance + bone mismatch."""
        c = 0.0
        for m, q in zip(markers, points, strict=True):
            c += np.nansum((model[m] - q) ** 2)
            if self.parent_marker[m] >= 0:
                d = np.linalg.norm(q - assigned[self.parent_marker[m]]) - self.bone[m]
                c += BONE_WEIGHT * d * d if np.isfinite(d) else 0.0
        return c

    def fit(self, points, start=None):
        """Fit a pose to unlabelled 3D marker points.

        Parameters
        ----------
        points : np.ndarray [shape=(M, 3)]
            Triangulated markers (NaN where missing), unordered within a colour.
        start : np.ndarray [shape=(n_dof,)], optional
            Warm start (the previous frame); None tries ``n_yaw_starts`` headings.

        Returns
        -------
        pose : np.ndarray [shape=(n_dof,)]
        rms_m : float
            Root-mean-square marker residual in metres over the points present.
        """
        if start is None:  # a few iterations from every heading, then refine the best
            coarse = [self._solve(self.assign(s, points), s, max_nfev=6)
                      for s in self._starts(points)]
            start = min(coarse, key=lambda r: r[1])[0]
        return self._fit_assigned(points, np.asarray(start, dtype=float))

    def _starts(self, points):
        body = self.body
        pose = body.rest_pose()
        root = body.joint_names[0]
        pelvis = [i for i, m in enumerate(body.markers) if m.joint == root]
        centre = np.nanmean(points[pelvis] if pelvis and np.all(np.isfinite(points[pelvis]))
                            else points, axis=0)
        pose[:3] = centre - body.offsets[0]
        for yaw in np.linspace(-np.pi, np.pi, self.n_yaw_starts, endpoint=False):
            p = pose.copy()
            if self._yaw is not None:
                p[self._yaw] = yaw
            yield body.clip(p)

    def _fit_assigned(self, points, start):
        target = self.assign(start, points)
        pose, rms = self._solve(target, start)
        model = self.body.marker_positions(pose)
        for i, j in self.pairs:  # a pair fitted badly may have been assigned the wrong way
            bad = np.linalg.norm(model[[i, j]] - target[[i, j]], axis=-1)
            if not np.all(np.isfinite(bad)) or bad.max() < self.flip_m:
                continue
            flipped = target.copy()
            flipped[[i, j]] = target[[j, i]]
            other = self._solve(flipped, start)
            if other[1] < rms:
                (pose, rms), target = other, flipped
        return pose, rms

    def _solve(self, target, start, *, max_nfev=None):
        body = self.body
        seen = np.all(np.isfinite(target), axis=-1)
        tgt = target[seen]
        w = self.prior_weight
        x0 = np.clip(start, body.lower + 1e-9, body.upper - 1e-9)

        def residuals(x):
            return np.concatenate([(body.marker_positions(x)[seen] - tgt).ravel(),
                                   w * (x - x0)])

        def jacobian(x):
            h = 1e-6
            xs = x + np.vstack([np.zeros(body.n_dof), h * np.eye(body.n_dof)])
            m = body.marker_positions(xs)[:, seen].reshape(body.n_dof + 1, -1)
            J = ((m[1:] - m[0]) / h).T
            return np.vstack([J, w * np.eye(body.n_dof)])

        res = least_squares(residuals, x0, jac=jacobian, bounds=(body.lower, body.upper),
                            method="trf", max_nfev=max_nfev or self.max_nfev, x_scale=1.0)
        r = body.marker_positions(res.x)[seen] - tgt
        rms = float(np.sqrt(np.mean(np.sum(r**2, axis=-1)))) if len(tgt) else float("inf")
        return res.x, rms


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
        points, _ = triangulate_frame(self.cameras, uv, self.colour, inlier_px=self.inlier_px)
        if np.count_nonzero(np.isfinite(points[:, 0])) < self.settings.min_points:
            if self.pose is None:
                return self.body.rest_pose(), float("nan"), True
            return self.pose.copy(), float("nan"), True
        self.pose, residual = self.fitter.fit(points, self.pose)
        return self.pose.copy(), residual, False

    def track(self, detections, *, progress=None):
        """Fit every frame of ``detections``.

        Returns
        -------
        angles : np.ndarray [shape=(T, n_dof)]
        residual_m : np.ndarray [shape=(T,)]
        held : np.ndarray [shape=(T,), dtype=bool]
        """
        return track_frames(self, self.cameras, detections, progress)


def track_frames(tracker, cameras, detections, progress=None):
    """Run a tracker's ``step`` over every frame of ``detections`` (undistorted first).

    Parameters
    ----------
    tracker : TriangulationTracker or dancebench.capture.apf.AnnealedParticleFilter
    cameras : dancebench.capture.cameras.CameraGroup
    detections : dancebench.capture.markers.MarkerDetections
    progress : callable, optional
        Called with the number of frames done.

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
    for t in range(T):
        angles[t], score[t], held[t] = tracker.step(uv[:, t])
        if progress is not None:
            progress(t + 1)
    return angles, score, held
