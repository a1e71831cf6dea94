"""Marker detection accuracy: the capture's 2D detections against the world's projections.

The world knows where every marker centre projects in every camera (``truth/markers2d.npz``:
``uv`` (C, T, M, 2) pixels from MuJoCo's marker sites through OpenCV's projection with
the rig's distortion, ``visible`` (C, T, M), the marker seen in the rendered depth and
not dropped). Capture writes what its colour detector found (``markers2d.npz`` of
:mod:`dancebench.capture.run`: ``uv`` (C, T, S, 2) raw, distorted pixels, NaN where
nothing was found, and ``colour`` (S,), the colour of each slot). Detection is scored
like an object detector with a distance criterion (the keypoint-matching convention of
pose benchmarks, e.g. PCK's distance threshold, Andriluka et al., CVPR 2014):

- **Matching.** Markers that share a colour (left and right sides) are told apart by
  the tracker, not the detector, so a detection's slot does not say which of them it
  is. For every camera, frame and colour, detections are matched one-to-one to the
  visible true markers of that colour, a pair only if they lie within ``tolerance_px``
  of each other, maximising the number of pairs and then minimising their total
  distance (``scipy.optimize.linear_sum_assignment``).
- **Ignored detections.** A detection left unmatched but within ``tolerance_px`` of a
  true marker of its colour that is *not* visible (partly occluded, so below the
  world's visibility test, yet a few pixels show) is neither a hit nor a false alarm,
  as detection benchmarks treat "ignore" regions (COCO's crowd boxes).
- **Recall** (:func:`recall`): matched over visible true markers.
- **Precision** (:func:`precision`): matched over detections, ignored ones excluded.
- **Pixel error** (:attr:`Matching.errors_px`): the distance of every matched pair;
  :func:`evaluate` reports its median and 95th percentile.

Degenerate input: no visible marker makes recall NaN, no detection makes precision NaN,
no matched pair makes the pixel errors empty (median NaN). Shape mismatches (another
camera count, frame count or marker count), a slot colour table of the wrong length
and non-finite true positions of visible markers raise
:class:`~dancebench.errors.InputError`.

This module offers :data:`TOLERANCE_PX`, :func:`validate`, :func:`match` (a
:class:`Matching`), :func:`recall`, :func:`precision` and :func:`evaluate`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from dancebench.errors import InputError

#: A detection counts as finding a marker within this distance of its true centre (px).
TOLERANCE_PX = 5.0


@dataclass(frozen=True)
class Matching:
    """The outcome of :func:`match`.

    Attributes
    ----------
    n_visible : int
        Visible true markers (the recall's denominator).
    n_detections : int
        Detections, ignored ones excluded (the precision's denominator).
    n_ignored : int
        Unmatched detections near an invisible marker of their colour.
    errors_px : np.ndarray [shape=(K,)]
        Distance of every matched pair.
    """

    n_visible: int
    n_detections: int
    n_ignored: int
    errors_px: np.ndarray


def validate(reference_uv, reference_visible, estimated_uv, colour):
    """Check that true projections and detections describe the same cameras and frames.

    Parameters
    ----------
    reference_uv : np.ndarray [shape=(C, T, M, 2)]
        True projections, pixels (NaN allowed where a marker is not visible).
    reference_visible : np.ndarray [shape=(C, T, M), dtype=bool]
    estimated_uv : np.ndarray [shape=(C, T, M, 2)]
        Detections per slot, pixels, NaN where nothing was found.
    colour : np.ndarray [shape=(M,), dtype=int]
        Colour index of each slot and marker; equal colours are interchangeable.

    Returns
    -------
    reference_uv, reference_visible, estimated_uv, colour : np.ndarray
    """
    ref = np.asarray(reference_uv, dtype=float)
    vis = np.asarray(reference_visible, dtype=bool)
    est = np.asarray(estimated_uv, dtype=float)
    colour = np.asarray(colour, dtype=int).reshape(-1)
    if ref.ndim != 4 or ref.shape[-1] != 2 or ref.shape[1] == 0:
        raise InputError(f"true projections of shape {ref.shape}, expected (C, T, M, 2) with "
                         "T >= 1")
    if vis.shape != ref.shape[:3]:
        raise InputError(f"visibility of shape {vis.shape} does not match the true "
                         f"projections {ref.shape}")
    if est.shape != ref.shape:
        raise InputError(f"detections of shape {est.shape} do not match the true projections "
                         f"{ref.shape} (cameras, frames, markers); a partial capture, or "
                         "detections of other cameras?")
    if colour.shape != (ref.shape[2],):
        raise InputError(f"{colour.size} slot colours for {ref.shape[2]} markers")
    bad = vis & ~np.all(np.isfinite(ref), axis=-1)
    if np.any(bad):
        c, t, m = np.argwhere(bad)[0]
        raise InputError(f"true projection of visible marker {m} is not finite (camera {c}, "
                         f"frame {t})")
    return ref, vis, est, colour


def match(reference_uv, reference_visible, estimated_uv, colour, *,
          tolerance_px=TOLERANCE_PX):
    """Match detections to visible true markers per camera, frame and colour.

    Parameters
    ----------
    reference_uv, reference_visible, estimated_uv, colour
        See :func:`validate`.
    tolerance_px : float
        Largest distance of a matched pair (pixels), > 0.

    Returns
    -------
    Matching
    """
    ref, vis, est, colour = validate(reference_uv, reference_visible, estimated_uv, colour)
    if not tolerance_px > 0:
        raise InputError(f"tolerance_px={tolerance_px} must be positive")
    found = np.all(np.isfinite(est), axis=-1)
    n_visible, n_found, n_ignored, errors = int(vis.sum()), int(found.sum()), 0, []
    # pairs beyond the tolerance cost more than any set of pairs within it, so the
    # assignment first maximises the number of pairs within tolerance
    far = tolerance_px * (len(colour) + 1)
    for k in np.unique(colour):
        slots = np.flatnonzero(colour == k)
        r, v, e, f = ref[:, :, slots], vis[:, :, slots], est[:, :, slots], found[:, :, slots]
        for c, t in np.argwhere(f.any(axis=-1)):
            dets = e[c, t][f[c, t]]
            seen, hidden = r[c, t][v[c, t]], r[c, t][~v[c, t]]
            matched = np.zeros(len(dets), dtype=bool)
            if len(seen):
                d = np.linalg.norm(dets[:, None] - seen[None], axis=-1)
                rows, cols = linear_sum_assignment(np.where(d <= tolerance_px, d, far))
                hit = d[rows, cols] <= tolerance_px
                matched[rows[hit]] = True
                errors.extend(d[rows[hit], cols[hit]])
            hidden = hidden[np.all(np.isfinite(hidden), axis=-1)]
            if len(hidden) and not matched.all():
                near = np.linalg.norm(dets[~matched][:, None] - hidden[None], axis=-1)
                n_ignored += int(np.sum(near.min(axis=1) <= tolerance_px))
    return Matching(n_visible=n_visible, n_detections=n_found - n_ignored,
                    n_ignored=n_ignored, errors_px=np.asarray(errors, dtype=float))


def recall(matching):
    """Share of visible true markers that a detection found; NaN without visible markers."""
    return len(matching.errors_px) / matching.n_visible if matching.n_visible else float("nan")


def precision(matching):
    """Share of (not ignored) detections that found a marker; NaN without detections."""
    if not matching.n_detections:
        return float("nan")
    return len(matching.errors_px) / matching.n_detections


def evaluate(reference_uv, reference_visible, estimated_uv, colour, *,
             tolerance_px=TOLERANCE_PX):
    """All detection scores of one take.

    Parameters
    ----------
    reference_uv, reference_visible, estimated_uv, colour
        See :func:`validate`.
    tolerance_px : float
        See :func:`match`.

    Returns
    -------
    scores : OrderedDict
        ``recall``, ``precision``, ``px_error_median``, ``px_error_p95`` (NaN without
        matched pairs), ``n_visible``, ``n_detections`` and ``n_ignored``.

    Examples
    --------
    One camera, one frame, two markers of one colour; the one detection lies 5 px from
    the second marker (which slot holds it does not matter):

    >>> import numpy as np
    >>> reference = np.array([[[[10.0, 10.0], [50.0, 50.0]]]])
    >>> visible = np.array([[[True, True]]])
    >>> detections = np.array([[[[53.0, 54.0], [np.nan, np.nan]]]])
    >>> scores = evaluate(reference, visible, detections, [0, 0])
    >>> scores["recall"], scores["precision"], scores["px_error_median"]
    (0.5, 1.0, 5.0)
    """
    m = match(reference_uv, reference_visible, estimated_uv, colour, tolerance_px=tolerance_px)
    e = m.errors_px
    out = OrderedDict()
    out["recall"] = recall(m)
    out["precision"] = precision(m)
    out["px_error_median"] = float(np.median(e)) if len(e) else float("nan")
    out["px_error_p95"] = float(np.percentile(e, 95)) if len(e) else float("nan")
    out["n_visible"] = m.n_visible
    out["n_detections"] = m.n_detections
    out["n_ignored"] = m.n_ignored
    return out
