"""Lens distortion of the studio's cameras (issue 13): drawing, checking and rendering it.

A real lens bends rays: OpenCV's model maps a point's ideal normalised image coordinates
``(x, y)``, at radius ``r``, to ``x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 +
2 x^2)`` and likewise ``y`` (Brown 1966, "Decentering distortion of lenses",
Photogrammetric Engineering 32(3); the ``distortions = [k1, k2, p1, p2, k3]`` of
``cameras.toml``).

- **Drawing** (:func:`draw_distortions`). The preset's ``lens_distortion`` is the
  barrel distortion at the image corner, a fraction of the corner's radius; each camera
  splits it between ``k1`` and ``k2`` by a draw and adds a small decentring
  ``p1, p2``, all from the take's seed.
- **Checking** (:func:`check_distortions`). Coefficients whose radial map
  ``r (1 + k1 r^2 + k2 r^4 + k3 r^6)`` stops increasing inside the image fold it (two
  rays on one pixel): refused, naming the coefficient whose term turns the slope.
- **Rendering** (:class:`LensMap`). The renderer draws the ideal pinhole view of a
  canvas wide enough to hold every ray the distorted image sees, then resamples it:
  each output pixel's ideal position is ``cv2.undistortPoints`` of its own (iterated
  to convergence), and
  ``cv2.remap`` reads it (colour bilinearly, depth by the nearest).

This module offers :func:`draw_distortions`, :func:`check_distortions` and
:class:`LensMap`.
"""

from __future__ import annotations

import cv2
import numpy as np

from synth_data.errors import InputError

#: Names of OpenCV's five coefficients, in ``cameras.toml`` order.
COEFFICIENTS = ("k1", "k2", "p1", "p2", "k3")
#: Share of the corner distortion taken by ``k1`` (the rest by ``k2``), drawn uniformly.
K1_SHARE = (0.6, 1.0)
#: Largest decentring ``|p1|, |p2|`` as a fraction of the corner distortion.
DECENTRING_RATIO = 0.05
#: Radius, as a multiple of the corner's, up to which the radial map must increase.
FOLD_MARGIN = 1.25
#: Pixels of ideal canvas added beyond the rays the image sees (bilinear reads).
CANVAS_MARGIN_PX = 2


def _corner_radius(camera):
    """Normalised radius of the image corner farthest from the principal point."""
    (fx, _, cx), (_, fy, cy) = camera.matrix[:2]
    w, h = camera.size
    return float(np.hypot(max(cx, w - cx) / fx, max(cy, h - cy) / fy))


def draw_distortions(camera, strength, rng):
    """OpenCV coefficients of a barrel lens distorting the corner by ``strength``.

    Parameters
    ----------
    camera : synth_data.rig.Camera
    strength : float
        Radial displacement at the image corner, a fraction of its radius (>= 0).
    rng : np.random.Generator

    Returns
    -------
    np.ndarray [shape=(5,)]
        ``k1, k2, p1, p2, k3`` (``k3`` 0); zeros when ``strength`` is 0.
    """
    share = rng.uniform(*K1_SHARE)
    decentring = rng.uniform(-1.0, 1.0, size=2) * DECENTRING_RATIO * strength
    rc = _corner_radius(camera)
    k1, k2 = -share * strength / rc**2, -(1.0 - share) * strength / rc**4
    return np.array([k1, k2, *decentring, 0.0])


def check_distortions(camera):
    """Refuse coefficients whose radial map folds the image.

    Parameters
    ----------
    camera : synth_data.rig.Camera

    Raises
    ------
    InputError
        The slope ``1 + 3 k1 r^2 + 5 k2 r^4 + 7 k3 r^6`` is not positive for some ``r``
        up to :data:`FOLD_MARGIN` times the corner's radius; names the coefficient whose
        term is most negative there.
    """
    k1, k2, _, _, k3 = camera.distortions
    r = np.linspace(0.0, FOLD_MARGIN * _corner_radius(camera), 512)
    terms = np.stack([3 * k1 * r**2, 5 * k2 * r**4, 7 * k3 * r**6])
    folded = np.flatnonzero(1.0 + terms.sum(axis=0) <= 0)
    if folded.size:
        i = folded[0]
        name = ("k1", "k2", "k3")[int(np.argmin(terms[:, i]))]
        raise InputError(f"camera {camera.name}: distortion {name}="
                         f"{dict(zip(COEFFICIENTS, camera.distortions, strict=True))[name]:g} "
                         f"folds the image (the radial map turns back at normalised radius "
                         f"{r[i]:.3f}); expected a map increasing over the whole image")


class LensMap:
    """The ideal canvas a distorted camera's image is resampled from.

    Parameters
    ----------
    camera : synth_data.rig.Camera
        With distortion (:func:`check_distortions` passes).

    Attributes
    ----------
    pinhole : synth_data.rig.Camera
        The ideal camera of the canvas: the same pose and focal lengths, no distortion,
        the canvas's size, the principal point shifted by the canvas's origin.
    map_x, map_y : np.ndarray [shape=(H, W), dtype=float32]
        Canvas pixel read by each output pixel.
    """

    def __init__(self, camera):
        from dataclasses import replace

        check_distortions(camera)
        w, h = camera.size
        grid = np.stack(np.meshgrid(np.arange(w), np.arange(h)), axis=-1).reshape(-1, 1, 2)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
        ideal = cv2.undistortPoints(grid.astype(np.float64), camera.matrix, camera.distortions,
                                    R=None, P=camera.matrix, criteria=criteria).reshape(h, w, 2)
        origin = np.floor(ideal.reshape(-1, 2).min(axis=0)).astype(int) - CANVAS_MARGIN_PX
        end = np.ceil(ideal.reshape(-1, 2).max(axis=0)).astype(int) + CANVAS_MARGIN_PX + 1
        matrix = camera.matrix.copy()
        matrix[:2, 2] -= origin
        self.pinhole = replace(camera, size=tuple(int(s) for s in end - origin),
                               matrix=matrix, distortions=np.zeros(5))
        self.map_x, self.map_y = (ideal - origin).astype(np.float32).transpose(2, 0, 1)
        self._fixed = None  # the maps in fixed point, made at the first remap

    def remap(self, rgb, depth):
        """The output image and depth from the canvas's (``rgb`` uint8, ``depth`` metres).

        The colour is read bilinearly on its code values through OpenCV's fixed-point
        maps (``cv2.convertMaps``); the resampling is near one to one, so this differs
        from interpolating in linear light only on edge pixels, at a fifth of the cost.
        """
        if self._fixed is None:
            self._fixed = cv2.convertMaps(self.map_x, self.map_y, cv2.CV_16SC2)
        return (cv2.remap(rgb, *self._fixed, cv2.INTER_LINEAR),
                cv2.remap(depth.astype(np.float32), self.map_x, self.map_y, cv2.INTER_NEAREST))


def distort_rig(rig, strength, rng):
    """Give every camera of ``rig`` a lens of :func:`draw_distortions`, in rig order.

    Parameters
    ----------
    rig : synth_data.rig.Rig
        Changed in place (each camera's ``distortions``); checked by
        :func:`check_distortions`.
    strength : float
        The preset's ``lens_distortion``; 0 leaves the rig ideal.
    rng : np.random.Generator
    """
    if strength <= 0:
        return
    for camera in rig:
        camera.distortions = draw_distortions(camera, strength, rng)
        check_distortions(camera)
