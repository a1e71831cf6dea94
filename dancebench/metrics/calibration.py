"""Scores of an estimated rig (``dancebench calibrate``) against the world's ``truth/cameras.toml``.

Two comparisons: in the lab's own world frame (the floor board, what capture then works
in) and after the similarity that best maps the estimated camera centres onto the true
ones (Umeyama, "Least-squares estimation of transformation parameters between two point
patterns", PAMI 1991), which removes the choice of frame and scale and leaves the shape
of the rig. Rotation error is the angle of ``R_est R_true^T`` (after alignment,
``R_est A^T R_true^T`` with ``A`` the similarity's rotation).

This module offers :func:`umeyama` and :func:`calibration_scores`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dancebench.capture.cameras import CameraGroup
from dancebench.errors import TakeError
from dancebench.files import read_toml


def umeyama(source, target):
    """Similarity ``target ~ s R source + t`` by least squares (Umeyama 1991).

    Returns
    -------
    s : float
    R : np.ndarray [shape=(3, 3)]
    t : np.ndarray [shape=(3,)]
    """
    source, target = np.asarray(source, float), np.asarray(target, float)
    mu_s, mu_t = source.mean(0), target.mean(0)
    a, b = source - mu_s, target - mu_t
    u, d, vt = np.linalg.svd(b.T @ a / len(a))
    sign = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt)) or 1.0])
    R = u @ sign @ vt
    s = float(np.trace(np.diag(d) @ sign) / np.mean(np.sum(a ** 2, axis=1)))
    return s, R, mu_t - s * R @ mu_s


def _angle_deg(R):
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def calibration_scores(take, cameras_path):
    """Reprojection, centre and rotation errors of a calibration.

    Parameters
    ----------
    take : str or Path
        A simulated take with ``truth/cameras.toml``.
    cameras_path : str or Path
        The estimated ``cameras.toml`` (its ``[calibration] reprojection_px`` is reported).

    Returns
    -------
    dict
        ``reprojection_px``; ``centre_mm_mean``/``_max`` and ``rotation_deg_mean``/``_max`` in
        the lab frame; the same with ``aligned_`` after the similarity, and its ``scale``;
        ``focal_pct_max`` (largest relative focal-length error).
    """
    truth_path = Path(take) / "truth" / "cameras.toml"
    if not truth_path.is_file():
        raise TakeError(f"{truth_path}: missing; only a take generated with calibration=true "
                        "has the world's rig as truth")
    truth, estimate = CameraGroup.load(truth_path), CameraGroup.load(cameras_path)
    missing = sorted(set(truth.names) - set(estimate.names))
    if missing:
        raise TakeError(f"{cameras_path}: lacks cameras {missing} of {truth_path}")
    estimate = estimate.subset(truth.names)
    true_c = np.array([c.center for c in truth])
    est_c = np.array([c.center for c in estimate])
    s, A, t = umeyama(est_c, true_c)
    raw_mm = 1000 * np.linalg.norm(est_c - true_c, axis=1)
    aligned_mm = 1000 * np.linalg.norm(est_c @ (s * A).T + t - true_c, axis=1)
    raw_deg = [_angle_deg(e.R @ g.R.T) for e, g in zip(estimate, truth, strict=True)]
    aligned_deg = [_angle_deg(e.R @ A.T @ g.R.T) for e, g in zip(estimate, truth, strict=True)]
    focal = [abs(e.matrix[0, 0] / g.matrix[0, 0] - 1) * 100
             for e, g in zip(estimate, truth, strict=True)]
    report = read_toml(cameras_path, "camera file").get("calibration", {})
    return {"reprojection_px": float(report.get("reprojection_px", np.nan)),
            "centre_mm_mean": float(raw_mm.mean()), "centre_mm_max": float(raw_mm.max()),
            "rotation_deg_mean": float(np.mean(raw_deg)), "rotation_deg_max": float(max(raw_deg)),
            "aligned_centre_mm_mean": float(aligned_mm.mean()),
            "aligned_centre_mm_max": float(aligned_mm.max()),
            "aligned_rotation_deg_mean": float(np.mean(aligned_deg)),
            "aligned_rotation_deg_max": float(max(aligned_deg)), "aligned_scale": s,
            "focal_pct_max": float(max(focal))}
