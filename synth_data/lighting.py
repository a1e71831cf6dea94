"""The studio's light and the dancer's head at the ``lab`` and ``field`` levels (issue 13).

- **Key-light colour** (``key_light_k``). A tungsten or daylight lamp is near a black
  body of its colour temperature: :func:`kelvin_rgb` places it on the Planckian locus
  by the cubic approximation of Kim et al. (2002), "Design of advanced color temperature
  control system for HDTV applications", J. Korean Physical Society 41(6), takes its
  XYZ at unit luminance to linear sRGB (IEC 61966-2-1) and scales it to the luminance
  of D65 white, so that only the hue of the light changes.
- **Brightness drift** (``light_drop``). The lights dim steadily over the take, every
  light alike (:func:`brightness`); since the whole scene is lit by them, the frame's
  linear light scales by one factor, applied to the code values by
  :func:`dim` (a look-up table through the 2.2 gamma).
- **A head** (``head``): a skin-coloured ball on the neck under the head marker, which
  rests on its crown (:func:`add_head`), so that the head occludes what a head would.

This module offers :func:`kelvin_rgb`, :func:`brightness`, :func:`dim` and
:func:`add_head`.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Linear sRGB of CIE XYZ (IEC 61966-2-1).
_XYZ_TO_SRGB = np.array([[3.2406, -1.5372, -0.4986],
                         [-0.9689, 1.8758, 0.0415],
                         [0.0557, -0.2040, 1.0570]])
#: Head ball radius as a fraction of the neck-to-head-marker distance, and its colour.
HEAD_RADIUS_RATIO = 0.5
SKIN_RGBA = (0.80, 0.62, 0.50, 1.0)


def kelvin_rgb(kelvin):
    """Linear sRGB of a black body of colour temperature ``kelvin`` (1667-25000 K).

    Returns
    -------
    np.ndarray [shape=(3,)]
        Of the luminance of D65 white (``0.2126 R + 0.7152 G + 0.0722 B = 1``); 0 K
        gives white ``(1, 1, 1)``.
    """
    if kelvin == 0:
        return np.ones(3)
    t = float(kelvin)
    if t < 4000:
        x = -0.2661239e9 / t**3 - 0.2343589e6 / t**2 + 0.8776956e3 / t + 0.179910
    else:
        x = -3.0258469e9 / t**3 + 2.1070379e6 / t**2 + 0.2226347e3 / t + 0.240390
    if t < 2222:
        y = -1.1063814 * x**3 - 1.34811020 * x**2 + 2.18555832 * x - 0.20219683
    elif t < 4000:
        y = -0.9549476 * x**3 - 1.37418593 * x**2 + 2.09137015 * x - 0.16748867
    else:
        y = 3.0817580 * x**3 - 5.87338670 * x**2 + 3.75112997 * x - 0.37001483
    rgb = np.clip(_XYZ_TO_SRGB @ np.array([x / y, 1.0, (1.0 - x - y) / y]), 0.0, None)
    return rgb / (rgb @ (0.2126, 0.7152, 0.0722))


def brightness(t, n_frames, light_drop):
    """Light level at frame ``t`` of ``n_frames``: 1 at the start, ``1 - light_drop`` at the end."""
    return 1.0 - light_drop * t / max(n_frames - 1, 1)


def dim(rgb, level):
    """Scale a frame's linear light by ``level`` (code values through the 2.2 gamma)."""
    if level == 1.0:
        return rgb
    lut = np.round(np.arange(256) * level ** (1 / 2.2)).clip(0, 255).astype(np.uint8)
    return cv2.LUT(rgb, lut)


def add_head(geoms, poses, *, head_marker, neck_marker, marker_radius_m):
    """The geoms and poses with a head ball under the head marker.

    The ball lies on the line from the neck marker to the head marker, its top touching
    the head marker's ball, of radius :data:`HEAD_RADIUS_RATIO` of that distance less
    the marker's radius; the head is rigid to the trunk, so its pose follows the head
    marker's.

    Parameters
    ----------
    geoms : list of dict
        :meth:`synth_data.humanoid.Humanoid.geoms`.
    poses : np.ndarray [shape=(..., G, 4, 4)]
    head_marker, neck_marker : int
        Geom indices of the head and neck markers.
    marker_radius_m : float

    Returns
    -------
    geoms : list of dict
        With the head appended (a ``sphere`` named ``head``).
    poses : np.ndarray [shape=(..., G + 1, 4, 4)]
    """
    head, neck = poses[..., head_marker, :3, 3], poses[..., neck_marker, :3, 3]
    span = head - neck
    length = np.linalg.norm(span, axis=-1, keepdims=True)
    reach = float(np.median(length)) - marker_radius_m
    radius = HEAD_RADIUS_RATIO * reach
    pose = poses[..., head_marker, :, :].copy()
    pose[..., :3, 3] = head - span / length * (marker_radius_m + radius)
    geom = {"name": "head", "type": "sphere", "size": [radius, 0.0, 0.0],
            "rgba": list(SKIN_RGBA), "group": 0}
    return [*geoms, geom], np.concatenate([poses, pose[..., None, :, :]], axis=-3)
