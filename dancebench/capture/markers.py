"""Colour-marker detection in CbCr space, and the detections container.

Method (Ofli et al. 2008, section 2; Canton-Ferrer et al.): every frame of every camera
is converted to YCrCb (ITU-R BT.601, OpenCV's ``COLOR_BGR2YCrCb``). Luma is discarded so
that shading changes little; a pixel's chroma ``(Cb - 128, Cr - 128)`` is a vector whose
*angle* is the hue and whose *length* the saturation. Shading scales the length but
keeps the angle, so a pixel is assigned to the marker colour whose chroma angle is
nearest, provided the angular distance is below ``max_angle_deg`` and the chroma length
above ``min_chroma`` (grey skin, floor and background have little chroma). A 256 x 256
lookup table on ``(Cr, Cb)`` classifies, read only where the chroma's L1 norm can reach
``min_chroma``. The colours come from ``body.json`` only.

Pixels of each colour are grouped into 8-connected components
(``cv2.connectedComponentsWithStats``), kept when their area lies in
``[min_area, max_area_px]``, their bounding box is at most ``max_aspect`` times longer
than wide and they fill at least ``min_fill`` of it (a disc fills pi/4).

The least area adapts to the marker's size in the image. A marker ball of radius ``r``
(``marker_radius_m`` of ``body.json``) at depth ``z`` in a camera of focal length ``f``
(pixels) images as a disc of radius ``rho = f r / z`` (pinhole model). Over a rig whose
cameras stand 2.5-5 m away with fields of view of 45-80 degrees, ``rho`` spans a factor of
four or more, so one pixel count either drops the far cameras' markers or admits noise in
the near ones. :func:`marker_radius_px` estimates ``rho`` per camera from the calibration
alone, at the depth of the point the rig looks at (:func:`rig_centre`, the point nearest
to every optical axis in the least-squares sense), and the detector keeps blobs of at
least ``min_area_share * pi rho^2`` pixels (one pixel at the least). Without a marker
radius or a usable rig centre, ``min_area_px`` is the least area. The centroid is
sub-pixel: the mean of pixel centres weighted by the soft membership
``w = clip(1 - angle_distance / max_angle_deg, 0, 1) * clip(chroma / (2 min_chroma), 0, 1)``,
which down-weights the blurred, desaturated rim left by chroma subsampling. Confidence is
the mean membership times ``min(1, area / (4 min_area))``.

Several markers may share a colour (left and right sides): a colour shared by ``n``
markers keeps its ``n`` most confident blobs, in no particular side order; the tracker
decides which is which. Nothing found is NaN, never a guess.

Conventions: detections are stored per *slot*. Slots are the markers of ``body.json``
grouped by colour; the slots of a colour shared by markers ``i < j`` are ``i`` and ``j``
but their contents are unordered. ``uv`` has shape (C, T, S, 2) in pixels (x right,
y down, origin at the top-left pixel's centre), ``confidence`` (C, T, S) in [0, 1], NaN
and 0 where empty. On disk this is ``markers2d.npz`` with arrays ``uv``, ``confidence``,
``colour`` (S,), the JSON-coded ``cameras`` and ``markers`` name lists and ``detector``
(the :func:`detector_hash` of the settings, or null).

This module offers :class:`DetectorSettings`, :func:`detector_hash`, :class:`MarkerDetector`
(:meth:`MarkerDetector.detect` one image), :class:`MarkerDetections` (``save``/``load``,
``candidates``), :func:`marker_colour_groups`, :func:`rig_centre` and
:func:`marker_radius_px`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from dancebench.errors import InputError
from dancebench.files import atomic_write


def marker_colour_groups(body):
    """Colour index of every marker, colours in order of first appearance.

    Parameters
    ----------
    body : dancebench.body.Body

    Returns
    -------
    colour : np.ndarray [shape=(M,), dtype=int]
        Colour index per marker.
    rgb : np.ndarray [shape=(K, 3)]
        The K distinct marker colours (RGB 0-255).
    """
    colours, index = [], []
    for m in body.markers:
        if m.rgb not in colours:
            colours.append(m.rgb)
        index.append(colours.index(m.rgb))
    return np.array(index, dtype=int), np.array(colours, dtype=float).reshape(-1, 3)


def rig_centre(cameras):
    """The point nearest to every camera's optical axis (least squares), metres.

    Solves ``sum_c (I - a_c a_c^T) (X - o_c) = 0`` for the camera centres ``o_c`` and unit
    viewing directions ``a_c`` (the third row of ``R``).

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup

    Returns
    -------
    centre : np.ndarray [shape=(3,)] or None
        None when the axes do not pin a point down (fewer than two cameras, parallel
        axes) or the point lies behind a camera.
    """
    A, b = np.zeros((3, 3)), np.zeros(3)
    for cam in cameras:
        a = cam.R[2]
        proj = np.eye(3) - np.outer(a, a)
        A += proj
        b += proj @ cam.center
    if len(cameras) < 2 or np.linalg.cond(A) > 1e6:
        return None
    centre = np.linalg.solve(A, b)
    if any(cam.to_camera(centre)[2] <= 0 for cam in cameras):
        return None
    return centre


def marker_radius_px(cameras, radius_m, *, centre=None):
    """Expected image radius of a marker ball in every camera, at the rig's centre.

    ``rho_c = f_c r / z_c`` with ``f_c`` the mean focal length (pixels) and ``z_c`` the
    depth of ``centre`` in camera ``c``.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
    radius_m : float or None
        Marker radius (``marker_radius_m`` of ``body.json``); None when unknown.
    centre : np.ndarray [shape=(3,)], optional
        Where the subject is; default :func:`rig_centre`.

    Returns
    -------
    radius_px : list of float or None
        Per camera; None everywhere when the radius or the centre is unknown.

    Raises
    ------
    InputError
        A radius that is not a positive finite number.
    """
    if radius_m is not None and (isinstance(radius_m, bool)
                                 or not isinstance(radius_m, int | float)
                                 or not np.isfinite(radius_m) or radius_m <= 0):
        raise InputError(f"body.json marker_radius_m = {radius_m!r}: expected a positive "
                         "number of metres (the radius of the marker balls)")
    centre = rig_centre(cameras) if centre is None else np.asarray(centre, dtype=float)
    if radius_m is None or centre is None:
        return [None] * len(cameras)
    return [float(0.5 * (cam.matrix[0, 0] + cam.matrix[1, 1]) * radius_m
                  / cam.to_camera(centre)[2]) for cam in cameras]


@dataclass(frozen=True)
class DetectorSettings:
    """Thresholds of the CbCr marker detector (see the module docstring)."""

    max_angle_deg: float = 16.0
    min_chroma: float = 40.0
    min_area_px: int = 6
    min_area_share: float = 0.25
    max_area_px: int = 4000
    max_aspect: float = 3.0
    min_fill: float = 0.3


_CHROMA_SUM = np.array([[0.0, 1.0, 1.0]], dtype=np.float32)  #: |Cr-128| + |Cb-128|, saturating


def detector_hash(settings):
    """16 hex digits of the SHA-256 of ``settings`` (:class:`DetectorSettings`) as sorted JSON."""
    text = json.dumps(asdict(settings), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _chroma_angle(rgb):
    bgr = np.asarray(rgb, dtype=np.uint8)[..., ::-1].reshape(-1, 1, 3)
    ycc = cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb).reshape(-1, 3).astype(float)
    return np.arctan2(ycc[:, 1] - 128.0, ycc[:, 2] - 128.0), np.hypot(ycc[:, 1] - 128,
                                                                     ycc[:, 2] - 128)


class MarkerDetector:
    """Detect the coloured markers of a body in BGR images.

    Parameters
    ----------
    body : dancebench.body.Body
        Supplies the marker colours (``body.json``), never their positions.
    settings : DetectorSettings, optional
    marker_radius_px : float, optional
        Expected image radius of a marker in this camera (:func:`marker_radius_px`);
        the least blob area is then ``min_area_share * pi * marker_radius_px**2``
        (at least 1), else ``settings.min_area_px``.
    """

    def __init__(self, body, settings=None, *, marker_radius_px=None):
        self.settings = settings or DetectorSettings()
        if marker_radius_px is None:
            #: least blob area (pixels)
            self.min_area = float(self.settings.min_area_px)
        elif marker_radius_px > 0:
            self.min_area = max(1.0, self.settings.min_area_share * np.pi
                                * marker_radius_px**2)
        else:
            raise InputError(f"marker_radius_px {marker_radius_px!r}: expected a positive "
                             "number of pixels or None")
        self.colour, self.rgb = marker_colour_groups(body)
        self.slots = [np.flatnonzero(self.colour == k) for k in range(len(self.rgb))]
        angle, chroma = _chroma_angle(self.rgb)
        s = self.settings
        weak = chroma < 2 * s.min_chroma
        if np.any(weak):
            raise InputError(f"marker colours {self.rgb[weak].astype(int).tolist()} have "
                             f"chroma {chroma[weak].round(1).tolist()} < {2 * s.min_chroma}: "
                             f"too grey for CbCr detection (is body.json's rgb in 0-255?)")
        cr, cb = np.meshgrid(np.arange(256) - 128.0, np.arange(256) - 128.0, indexing="ij")
        pix_angle, pix_chroma = np.arctan2(cr, cb), np.hypot(cr, cb)
        diff = np.abs(np.angle(np.exp(1j * (pix_angle[..., None] - angle))))  # (256, 256, K)
        nearest = np.argmin(diff, axis=-1)
        dist = np.take_along_axis(diff, nearest[..., None], -1)[..., 0]
        max_angle = np.radians(s.max_angle_deg)
        ok = (dist < max_angle) & (pix_chroma >= s.min_chroma)
        #: class lookup on (Cr, Cb): 0 = background, k + 1 = colour k
        self.lut_class = np.where(ok, nearest + 1, 0).astype(np.uint8)
        #: soft membership lookup on (Cr, Cb), in [0, 1]
        self.lut_weight = np.where(ok, np.clip(1 - dist / max_angle, 0, 1)
                                   * np.clip(pix_chroma / (2 * s.min_chroma), 0, 1),
                                   0.0).astype(np.float32)

    @property
    def n_slots(self):
        """Number of slots S (= number of markers)."""
        return len(self.colour)

    def detect(self, image):
        """Detect markers in one BGR image.

        Parameters
        ----------
        image : np.ndarray [shape=(H, W, 3), dtype=uint8]

        Returns
        -------
        uv : np.ndarray [shape=(S, 2)]
            Sub-pixel centroids per slot, NaN where nothing was found.
        confidence : np.ndarray [shape=(S,)]
            In [0, 1], 0 where nothing was found.
        """
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise InputError(f"expected a BGR uint8 image of shape (H, W, 3), got "
                             f"{image.dtype} {image.shape}")
        s = self.settings
        ycc = cv2.cvtColor(image, cv2.COLOR_BGR2YCrCb)
        cls, ys, xs, labels_k = self._classify(ycc)
        uv = np.full((self.n_slots, 2), np.nan)
        conf = np.zeros(self.n_slots)
        if ys.size == 0:
            return uv, conf
        for k, slots in enumerate(self.slots):
            sel = labels_k == k + 1
            if np.count_nonzero(sel) < self.min_area:
                continue
            y0, y1 = ys[sel].min(), ys[sel].max() + 1
            x0, x1 = xs[sel].min(), xs[sel].max() + 1
            mask = (cls[y0:y1, x0:x1] == k + 1).astype(np.uint8)
            n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            found = []
            for lab in range(1, n):
                x, y, w, h, area = stats[lab]
                if not self.min_area <= area <= s.max_area_px:
                    continue
                if max(w, h) > s.max_aspect * min(w, h) or area < s.min_fill * w * h:
                    continue
                patch = ycc[y0 + y:y0 + y + h, x0 + x:x0 + x + w]
                inside = labels[y:y + h, x:x + w] == lab
                wgt = (self.lut_weight[patch[..., 1], patch[..., 2]] * inside).astype(float)
                total = float(wgt.sum())
                if total <= 0:
                    continue
                cu = x0 + x + float(wgt.sum(axis=0) @ np.arange(w)) / total
                cv = y0 + y + float(wgt.sum(axis=1) @ np.arange(h)) / total
                c = total / area * min(1.0, area / (4.0 * self.min_area))
                found.append((c, cu, cv))
            found.sort(reverse=True)
            for slot, (c, cu, cv) in zip(slots, found, strict=False):
                uv[slot] = (cu, cv)
                conf[slot] = c
        return uv, conf


    def _classify(self, ycc):
        """Class image of a YCrCb frame, and the rows, columns and classes of its marker pixels.

        The table is read where ``|Cr - 128| + |Cb - 128| >= floor(min_chroma)`` (L1 >= L2).
        """
        l1 = cv2.transform(cv2.absdiff(ycc, (128.0, 128.0, 128.0, 0.0)), _CHROMA_SUM)
        idx = np.flatnonzero(l1 >= np.floor(self.settings.min_chroma))
        pixels = ycc.reshape(-1, 3)[idx]
        classes = self.lut_class[pixels[:, 1], pixels[:, 2]]
        keep = classes > 0
        idx, classes = idx[keep], classes[keep]
        cls = np.zeros(ycc.shape[0] * ycc.shape[1], dtype=np.uint8)
        cls[idx] = classes
        ys, xs = np.divmod(idx, ycc.shape[1])
        return cls.reshape(ycc.shape[:2]), ys, xs, classes


@dataclass
class MarkerDetections:
    """Marker detections of a take: per camera, frame and slot.

    Parameters
    ----------
    uv : np.ndarray [shape=(C, T, S, 2)]
        Pixels, NaN where nothing was found.
    confidence : np.ndarray [shape=(C, T, S)]
    colour : np.ndarray [shape=(S,), dtype=int]
        Colour index of each slot (from :func:`marker_colour_groups`).
    cameras : list of str
        Camera names, in the order of the first axis.
    markers : list of str
        Marker names of the slots.
    detector : str, optional
        :func:`detector_hash` of the settings that made them; None when unknown.
    """

    uv: np.ndarray
    confidence: np.ndarray
    colour: np.ndarray
    cameras: list
    markers: list
    detector: str | None = None

    def __post_init__(self):
        self.uv = np.asarray(self.uv, dtype=float)
        self.confidence = np.asarray(self.confidence, dtype=float)
        self.colour = np.asarray(self.colour, dtype=int)
        C, S = len(self.cameras), len(self.markers)
        if self.uv.ndim != 4 or self.uv.shape[0] != C or self.uv.shape[2:] != (S, 2):
            raise InputError(f"detections uv of shape {self.uv.shape}, expected "
                             f"({C}, T, {S}, 2) for {C} cameras and {S} markers")
        if self.confidence.shape != self.uv.shape[:3] or self.colour.shape != (S,):
            raise InputError(f"detections confidence {self.confidence.shape} / colour "
                             f"{self.colour.shape} do not match uv {self.uv.shape}")

    @property
    def n_frames(self):
        """Number of frames T."""
        return self.uv.shape[1]

    def candidates(self):
        """Slots each marker may be matched to: those of its colour.

        Returns
        -------
        slots : np.ndarray [shape=(S, K), dtype=int]
            For marker ``m``, the slots sharing its colour, padded by repeating the
            first; K is the largest number of markers sharing a colour.
        """
        groups = [np.flatnonzero(self.colour == c) for c in self.colour]
        K = max(len(g) for g in groups)
        return np.array([np.concatenate([g, np.full(K - len(g), g[0])]) for g in groups])

    def subset(self, cameras):
        """Detections of the named cameras only, in the given order."""
        missing = [c for c in cameras if c not in self.cameras]
        if missing:
            raise InputError(f"cameras {missing} have no detections; known: {self.cameras}")
        idx = [self.cameras.index(c) for c in cameras]
        return MarkerDetections(self.uv[idx], self.confidence[idx], self.colour,
                                list(cameras), self.markers, self.detector)

    def frames(self, stop):
        """Detections of the first ``stop`` frames."""
        return MarkerDetections(self.uv[:, :stop], self.confidence[:, :stop], self.colour,
                                self.cameras, self.markers, self.detector)

    def save(self, path):
        """Write ``markers2d.npz`` atomically."""
        atomic_write(path, lambda f: np.savez_compressed(
            f, uv=self.uv, confidence=self.confidence, colour=self.colour,
            cameras=json.dumps(self.cameras), markers=json.dumps(self.markers),
            detector=json.dumps(self.detector)))

    @classmethod
    def load(cls, path):
        """Read ``markers2d.npz`` written by :meth:`save` (``detector`` None if absent)."""
        path = Path(path)
        try:
            with np.load(path) as z:
                detector = json.loads(str(z["detector"])) if "detector" in z else None
                return cls(z["uv"], z["confidence"], z["colour"],
                           json.loads(str(z["cameras"])), json.loads(str(z["markers"])),
                           detector)
        except FileNotFoundError:
            raise InputError(f"{path}: detections file not found") from None
        except (KeyError, ValueError, OSError) as err:
            raise InputError(f"{path}: not a markers2d.npz written by capture ({err})") from None
