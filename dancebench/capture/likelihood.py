r"""The observation likelihood of a body pose given one frame of marker detections.

After Canton-Ferrer et al. (as used by Ofli et al. 2008): the pose's markers (forward
kinematics of :mod:`dancebench.body`) are projected into every camera and scored
against the detected markers by a reprojection distance and by a symmetric epipolar
distance over camera pairs, each with a truncated (robust) quadratic penalty so that a
missing, occluded or wrong marker costs at most a constant.

Notation: camera ``c``, marker ``m``, ``y_cm(x)`` the pixel of marker ``m`` of pose ``x``
in camera ``c``; ``D_cm`` the detections of ``m``'s colour in camera ``c`` (up to ``K``
blobs, the side of a shared colour unknown); ``l_{a->b,k}`` the epipolar line in camera
``b`` of detection ``k`` of camera ``a`` (unit normal, so ``|l . (y, 1)|`` is a distance in
pixels). With the truncated square ``rho_tau(d) = min(d^2, tau^2)``:

.. math::

    r_{cm}(x) &= \min_{k \in D_{cm}} \lVert y_{cm}(x) - d_k \rVert
    \qquad (\text{reprojection; } r = \infty \text{ if } D_{cm} = \emptyset)

    e_{abm}(x) &= \min_{k \in D_{am}} \lvert l_{a \to b, k} \cdot (y_{bm}(x), 1) \rvert
    \qquad (a \ne b)

    \mathrm{cost}_m(x) &= \frac{1}{\sigma_r^2} \sum_c \rho_{\tau_r}(r_{cm}(x))
      + \frac{\lambda}{\sigma_e^2} \sum_{a \ne b} \rho_{\tau_e}(e_{abm}(x))

    \log p(z \mid x) &= -\tfrac{1}{2} \sum_m \mathrm{cost}_m(x) + \text{const}

Summing ``e_abm`` over *ordered* pairs makes the epipolar term symmetric: for the pair
``{a, b}`` it holds the distance of the model in ``b`` to the lines of ``a``'s blobs and of
the model in ``a`` to the lines of ``b``'s blobs. The epipolar term checks the model
against the *other* cameras' rays, so one camera's wrong blob is out-voted. ``variant``
``"reprojection"`` sets ``lambda = 0``; ``"epipolar"`` drops the reprojection sum;
``"combined"`` (default) keeps both. Costs are returned per marker so that a
partitioned tracker can score a body part by its own markers.

Conventions: pixels as in :mod:`dancebench.capture.markers` (undistorted when the
cameras have distortion); poses are DoF vectors in the order of ``body.json``.

Speed: :meth:`FrameLikelihood.pose_costs` runs forward kinematics, projection and the
costs of a batch of poses in one compiled loop (:mod:`dancebench.capture.likelihood_kernel`;
numba, ``cache=True``; set
``NUMBA_CACHE_DIR`` to a writable folder) for pinhole cameras without distortion, and
falls back to the NumPy path (:meth:`Body.marker_positions`,
:meth:`CameraGroup.project_batch`, :meth:`FrameLikelihood.marker_costs`) otherwise; both
give the same numbers.

This module offers :class:`LikelihoodSettings` and :class:`FrameLikelihood`
(per-frame precomputation; ``marker_costs`` of projected markers; ``pose_costs`` and
``log_likelihood`` of poses).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import numpy as np

from dancebench.capture.likelihood_kernel import _FAR, _kinematics, _needed_joints, _pose_costs
from dancebench.errors import InputError

VARIANTS = ("combined", "reprojection", "epipolar")


@dataclass(frozen=True)
class LikelihoodSettings:
    """Parameters of the likelihood (pixels); see the module docstring."""

    variant: str = "combined"
    sigma_reprojection_px: float = 2.0
    truncation_reprojection_px: float = 12.0
    sigma_epipolar_px: float = 2.0
    truncation_epipolar_px: float = 12.0
    epipolar_weight: float = 0.2
    gate_px: float = 40.0

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise InputError(f"likelihood variant {self.variant!r} not one of {VARIANTS}")


def associate(cand, candidates, reference, *, gate_px):
    """Assign the blobs of each shared colour to its markers by a predicted projection.

    In every camera, the blobs of a colour shared by ``n`` markers are matched to them
    by the permutation minimising ``sum min(d^2, gate_px^2)`` between predicted marker
    pixels and blobs (a missing blob costs ``gate_px^2``); each marker keeps its one
    matched blob (NaN if none). This is data association by prediction: it stops one
    side's limb from claiming the other side's marker when its own is not seen.

    Parameters
    ----------
    cand : np.ndarray [shape=(C, M, K, 2)]
        Candidate blobs of every marker (``uv[:, candidates]``).
    candidates : np.ndarray [shape=(M, K), dtype=int]
    reference : np.ndarray [shape=(C, M, 2)]
        Predicted pixels (NaN where unknown).
    gate_px : float

    Returns
    -------
    labelled : np.ndarray [shape=(C, M, 1, 2)]
    """
    out = cand[:, :, :1].copy()
    g2 = gate_px**2
    for group, perms in _shared_groups(candidates):
        blobs = cand[:, group[0], :len(group)]                  # (C, n, 2): slot order
        ref = reference[:, group]                                # (C, n, 2)
        d2 = np.sum((ref[:, :, None, :] - blobs[:, None, :, :]) ** 2, axis=-1)
        d2 = np.minimum(np.where(np.isfinite(d2), d2, g2), g2)   # (C, n markers, n blobs)
        cost = d2[:, np.arange(len(group)), perms].sum(-1)       # (C, P)
        best = perms[np.argmin(cost, axis=1)]                     # (C, n)
        out[:, group, 0] = np.take_along_axis(blobs, best[..., None], axis=1)
    return out


_GROUPS = {}


def _shared_groups(candidates):
    """The markers sharing a colour, with every assignment of their blobs (cached).

    Returns a list of ``(group, perms)``: the group's marker indices (n,) and the
    permutations of ``range(n)`` (P, n), for every colour shared by two or more markers.
    """
    candidates = np.asarray(candidates, dtype=int)
    key = (candidates.shape, candidates.tobytes())
    groups = _GROUPS.get(key)
    if groups is None:
        groups, done = [], np.zeros(candidates.shape[0], dtype=bool)
        for m in range(candidates.shape[0]):
            group = np.unique(candidates[m])
            if done[m] or len(group) < 2:
                continue
            done[group] = True
            groups.append((group, np.array(list(permutations(range(len(group)))))))
        _GROUPS[key] = groups
    return groups


class FrameLikelihood:
    """The likelihood of poses given one frame of detections.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
    uv : np.ndarray [shape=(C, S, 2)]
        Detections of this frame per camera and slot (NaN where none), undistorted.
    candidates : np.ndarray [shape=(M, K), dtype=int]
        Slots each marker may match (:meth:`MarkerDetections.candidates`).
    settings : LikelihoodSettings
    fundamental : np.ndarray [shape=(C, C, 3, 3)], optional
        Precomputed :meth:`CameraGroup.fundamental_matrices`.
    reference : np.ndarray [shape=(C, M, 2)], optional
        Predicted pixels of every marker; when given, the blobs of a shared colour are
        assigned to its markers by :func:`associate` and each marker keeps only its own.
    projection : np.ndarray [shape=(C, 3, 4)], optional
        Precomputed :attr:`CameraGroup.projection_matrices`.
    """

    def __init__(self, cameras, uv, candidates, settings, *, fundamental=None,
                 reference=None, projection=None):
        self.cameras = cameras
        self.settings = settings
        uv = np.asarray(uv, dtype=float)
        C = len(cameras)
        if uv.ndim != 3 or uv.shape[0] != C or uv.shape[2] != 2:
            raise InputError(f"frame detections of shape {uv.shape}, expected ({C}, S, 2)")
        cand = uv[:, candidates]                                  # (C, M, K, 2)
        if reference is not None:
            cand = associate(cand, candidates, reference, gate_px=settings.gate_px)
        self.projection = cameras.projection_matrices if projection is None else projection
        self._distorted = cameras.has_distortion
        self.n_seen = int(np.count_nonzero(np.isfinite(uv[..., 0])))
        self.candidates_uv = np.where(np.isfinite(cand), cand, _FAR)
        s = settings
        self._wr = 0.0 if s.variant == "epipolar" else 1.0 / s.sigma_reprojection_px**2
        self._we = 0.0 if s.variant == "reprojection" else (
            (1.0 if s.variant == "epipolar" else s.epipolar_weight) / s.sigma_epipolar_px**2)
        self._tr2 = s.truncation_reprojection_px**2
        self._te2 = s.truncation_epipolar_px**2
        M, K = cand.shape[1], cand.shape[2]
        self.lines = np.zeros((C, M, C, K, 3))
        # (Cb, M, Ca): camera a has a line of marker m to score in camera b; a pair
        # without one costs the truncation exactly, so the kernel skips it
        self.has_line = np.zeros((C, M, C), dtype=np.bool_)
        if self._we > 0:
            if fundamental is None:
                fundamental = cameras.fundamental_matrices()
            xh = np.concatenate([cand, np.ones(cand.shape[:-1] + (1,))], axis=-1)
            lines = np.einsum("abij,amkj->abmki", fundamental, xh)  # (Ca, Cb, M, K, 3)
            with np.errstate(divide="ignore", invalid="ignore"):
                lines = lines / np.linalg.norm(lines[..., :2], axis=-1, keepdims=True)
            # a missing blob, or a camera paired with itself, gives a line far away
            bad = ~np.all(np.isfinite(lines), axis=-1)
            bad |= np.eye(C, dtype=bool)[:, :, None, None]
            lines = np.where(bad[..., None], np.array([0.0, 0.0, _FAR]), lines)
            self.lines = np.ascontiguousarray(lines.transpose(1, 2, 0, 3, 4))  # (Cb, M, Ca, K, 3)
            # a far line's distance (_FAR) is always truncated unless the truncation is wider
            has = ~bad.all(axis=-1) | (self._te2 > _FAR**2)                   # (Ca, Cb, M)
            self.has_line = np.ascontiguousarray(has.transpose(1, 2, 0))

    def marker_costs(self, uv, markers=None):
        """Robust cost of every marker of projected poses.

        Parameters
        ----------
        uv : np.ndarray [shape=(N, C, M', 2)]
            Projected model markers (NaN behind a camera).
        markers : np.ndarray [shape=(M',), dtype=int], optional
            Which markers the columns of ``uv`` are; default all M.

        Returns
        -------
        cost : np.ndarray [shape=(N, M')]
            ``cost_m`` of the module docstring.
        """
        uv = np.where(np.isfinite(uv), uv, _FAR)
        cand = self.candidates_uv if markers is None else self.candidates_uv[:, markers]
        cost = 0.0
        if self._wr > 0:
            d2 = np.sum((uv[..., None, :] - cand) ** 2, axis=-1).min(axis=-1)  # (N, C, M')
            cost = self._wr * np.minimum(d2, self._tr2).sum(axis=1)
        if self._we > 0:
            lines = self.lines if markers is None else self.lines[:, markers]
            e = (np.einsum("ncmi,cmaki->ncmak", uv, lines[..., :2]) + lines[..., 2])
            e2 = np.minimum(np.min(e * e, axis=-1), self._te2)  # (N, Cb, M', Ca)
            cost = cost + self._we * e2.sum(axis=(1, 3))
        return cost

    def pose_costs(self, body, poses, markers=None):
        """Robust cost of every marker of a batch of poses (FK, projection and costs).

        Parameters
        ----------
        body : dancebench.body.Body
        poses : np.ndarray [shape=(N, n_dof)]
        markers : np.ndarray [shape=(M',), dtype=int], optional
            Markers to score; default all.

        Returns
        -------
        cost : np.ndarray [shape=(N, M')]
            As :meth:`marker_costs` of the projected markers of ``poses``.
        """
        poses = np.ascontiguousarray(poses, dtype=float)
        if markers is None:
            markers = np.arange(self.candidates_uv.shape[1])
        markers = np.asarray(markers, dtype=np.int64)
        if self._distorted:
            uv = self.cameras.project_batch(body.marker_positions(poses)[:, markers])
            return self.marker_costs(uv, markers)
        kin = _kinematics(body)
        out = np.empty((poses.shape[0], len(markers)))
        _pose_costs(poses, *kin, _needed_joints(body, markers), markers, self.projection,
                    self.candidates_uv, self.lines, self.has_line, self._wr, self._we,
                    self._tr2, self._te2, out)
        return out

    def log_likelihood(self, body, poses):
        """Log-likelihood (up to a constant) of poses.

        Parameters
        ----------
        body : dancebench.body.Body
        poses : np.ndarray [shape=(N, n_dof)]

        Returns
        -------
        log_l : np.ndarray [shape=(N,)]
        """
        return -0.5 * self.pose_costs(body, np.atleast_2d(poses)).sum(axis=-1)

    def reprojection_error(self, body, pose):
        """Mean distance (px) of a pose's markers to their nearest detection, where found.

        Returns NaN when no marker of the pose has a detection of its colour.
        """
        uv = self.cameras.project_batch(body.marker_positions(pose))
        d = np.sqrt(np.sum((uv[..., None, :] - self.candidates_uv) ** 2, axis=-1).min(-1))
        d = d[d < _FAR / 2]
        return float(d.mean()) if d.size else float("nan")
