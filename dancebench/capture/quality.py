"""Whether a capture lost the dancer: per-frame residuals summarised for ``capture.json``.

A tracker always returns a pose, even when it has lost the body: a frame in which no
camera sees a marker keeps the last pose (``held``), and a filter that drifted off the
dancer still reports its best particle. The capture's own residuals say which: the
reprojection residual of a frame (mean distance, in pixels, of the estimate's projected
markers to the nearest detection of their colour; :func:`dancebench.capture.run.
reprojection_px`) beyond the likelihood's truncation distance
(``[likelihood] truncation_reprojection_px``, where the likelihood stops telling a near
marker from a far one) means the estimate no longer explains the images. A frame is
*lost* when it is held or its residual is beyond that distance (or undefined); the track
is lost when more than :data:`LOST_SHARE` of its frames are. ``capture.json`` then holds
a ``warning`` saying so, the command prints it, and ``dancebench capture --strict``
exits 1.

Offers :func:`track_quality`.
"""

from __future__ import annotations

import numpy as np

#: Share of lost frames above which a whole track counts as lost (a documented setting:
#: a track that explains fewer than half its frames is not a capture of the dance).
LOST_SHARE = 0.5


def track_quality(held, reprojection_px, *, outlier_px, lost_share=LOST_SHARE):
    """Lost frames and a verdict on a track.

    Parameters
    ----------
    held : np.ndarray [shape=(T,), dtype=bool]
        Frames that kept the previous pose.
    reprojection_px : np.ndarray [shape=(T,)]
        Mean reprojection residual of each frame (NaN where undefined).
    outlier_px : float
        Residual beyond which a frame's estimate no longer explains its detections.
    lost_share : float
        Share of lost frames above which the track is lost.

    Returns
    -------
    quality : dict
        ``lost_frames`` (count), ``lost_share`` (of the frames), ``outlier_px``,
        ``lost`` (bool) and ``warning`` (a sentence, or None).
    """
    held = np.asarray(held, dtype=bool)
    residual = np.asarray(reprojection_px, dtype=float)
    with np.errstate(invalid="ignore"):
        lost = held | ~(residual <= outlier_px)
    n, count = len(lost), int(lost.sum())
    share = count / n if n else 0.0
    verdict = n > 0 and share > lost_share
    warning = None
    if verdict:
        warning = (f"the track is lost: {count} of {n} frames ({share:.0%}) are held (no "
                   f"marker seen) or their markers lie more than {outlier_px:g} px from "
                   "their detections; check the videos, the calibration and body.json's "
                   "markers before using these angles")
    return {"lost_frames": count, "lost_share": share, "outlier_px": float(outlier_px),
            "lost": bool(verdict), "warning": warning}
