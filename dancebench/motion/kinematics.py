"""Kinematic beats of a motion, and a time warp that puts them on the music's beats.

Kinematic beats (Kim, Park & Shin, SIGGRAPH 2003; the definition of FACT, Li et al.,
ICCV 2021): the local minima of the mean joint speed, smoothed by a Gaussian of
``SMOOTH_S`` (FACT's 5 frames at 60 fps). They are where a dance "hits" its poses, and
what the Beat Align Score (:mod:`dancebench.metrics.synthesis`) compares with the
music's beats.

Beat alignment (after Kim et al. 2003, who time-warp captured motion so that its
kinematic beats meet the music's): :func:`beat_warp` anchors, for each music beat in
turn, the kinematic beat nearest it, if within ``reach`` (half) of a beat period, and
joins the anchors, the start and the end of the track by a monotone cubic (PCHIP), so
the motion is played faster or slower between anchors but never backwards. An anchor
that would play the stretch before it more than ``max_rate`` (1.5) times faster or
slower than recorded is left out, so no move becomes a jump. With half a period every
kinematic beat may go to its nearest beat; a quarter moves only those already near one
(measured in :mod:`dancebench.motion.synthesis`).

This module offers :data:`SMOOTH_S`, :func:`motion_beats` and :func:`beat_warp`.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import gaussian_filter1d
from scipy.signal import argrelextrema

from dancebench.errors import InputError

#: Gaussian smoothing of the joint speed before picking minima (s): FACT's 5 frames at 60 fps.
SMOOTH_S = 5 / 60
#: A kinematic beat is moved onto a music beat within this share of a beat period ...
REACH = 0.5
#: ... unless the stretch before it would be played more than this much faster or slower.
MAX_RATE = 1.5


def motion_beats(positions, fps, *, smooth_s=SMOOTH_S):
    """Kinematic beats: local minima of the smoothed mean joint speed.

    Parameters
    ----------
    positions : np.ndarray [shape=(T, J, 3)]
        Joint positions (m) per frame.
    fps : float
    smooth_s : float
        Standard deviation of the Gaussian smoothing of the speed (s).

    Returns
    -------
    times : np.ndarray [shape=(K,)]
        Seconds; the speed between frames ``k`` and ``k + 1`` is dated ``(k + 0.5) / fps``.
    """
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 3 or positions.shape[2] != 3 or len(positions) < 3:
        raise InputError(f"positions of shape {positions.shape} are not (T >= 3, J, 3)")
    speed = np.linalg.norm(np.diff(positions, axis=0), axis=2).mean(axis=1) * fps
    speed = gaussian_filter1d(speed, smooth_s * fps, mode="nearest")
    return (argrelextrema(speed, np.less)[0] + 0.5) / fps


def beat_warp(kinematic_beats, music_beats, duration_s, *, reach=REACH, max_rate=MAX_RATE):
    """Time warp moving kinematic beats near a music beat onto it (module docstring).

    Parameters
    ----------
    kinematic_beats : np.ndarray [shape=(K,)]
        Kinematic beats of the motion, seconds.
    music_beats : np.ndarray [shape=(B,)]
        Beats of the music, seconds.
    duration_s : float
        Length of the motion; 0 and ``duration_s`` map to themselves.
    reach : float
        Largest move of a kinematic beat, as a share of the local beat period.
    max_rate : float
        Largest speed-up or slow-down of the motion between anchors, > 1.

    Returns
    -------
    warp : callable
        Monotone map from output time to the time of the motion to play there.
    """
    kinematic = np.sort(np.asarray(kinematic_beats, dtype=float))
    beats = np.sort(np.asarray(music_beats, dtype=float))
    beats = beats[(beats > 0) & (beats < duration_s)]
    out, src = [0.0], [0.0]
    if len(kinematic) and len(beats) >= 2:
        periods = np.gradient(beats)
        nearest = kinematic[np.argmin(np.abs(kinematic[None, :] - beats[:, None]), axis=1)]
        for b, m, period in zip(beats, nearest, periods, strict=True):
            rate = (m - src[-1]) / (b - out[-1])
            if abs(m - b) <= reach * period and 1 / max_rate <= rate <= max_rate:
                out.append(float(b))
                src.append(float(m))
    while len(out) > 1 and not 1 / max_rate <= (duration_s - src[-1]) / (duration_s - out[-1]) \
            <= max_rate:
        out.pop()
        src.pop()
    return PchipInterpolator([*out, duration_s], [*src, duration_s])
