"""Smooth random motion within joint limits: the dancer of the ``random`` scenario.

Every DoF follows a piecewise-cubic Hermite (PCHIP) curve through random knots spaced
``knot_interval_s`` apart. PCHIP never overshoots its knots, so when every knot lies
within the joint limits the whole curve does, with a continuous first derivative.
Knots are drawn uniformly from the central ``amplitude`` fraction of each DoF's
limits; the root's horizontal translation stays within ``root_range_m`` of the centre
of the capture volume and its height near the rest height, so the dancer stays in
view. Conventions: frames at ``fps``, DoF order of the body, metres and radians.

This module offers :func:`random_motion`.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from synth_data.errors import InputError


def random_motion(body, n_frames, *, fps, rng, knot_interval_s=1.0, amplitude=0.5,
                  root_range_m=0.5, root_bob_m=0.05):
    """Smooth random DoF trajectories within the joint limits.

    Parameters
    ----------
    body : synth_data.skeleton.Skeleton
        The subject; its limits bound every DoF.
    n_frames : int
        Number of frames T (at least 1).
    fps : float
        Frame rate in Hz.
    rng : np.random.Generator or seed
        Source of randomness.
    knot_interval_s : float
        Time between random knots; smaller is faster motion.
    amplitude : float
        Fraction in (0, 1] of each rotational DoF's limit range the knots are drawn from,
        centred on the middle of the range.
    root_range_m : float
        Half-width of the square the root's x, y knots are drawn from (m).
    root_bob_m : float
        Half-range of the root height around the body's rest height (m).

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
        DoF values per frame, within ``body.lower`` and ``body.upper``.
    """
    if int(n_frames) < 1 or fps <= 0 or knot_interval_s <= 0 or not 0 < amplitude <= 1:
        raise InputError(f"random_motion: need n_frames >= 1, fps > 0, knot_interval_s > 0 "
                         f"and 0 < amplitude <= 1; got {n_frames}, {fps}, {knot_interval_s}, "
                         f"{amplitude}")
    rng = np.random.default_rng(rng)
    n_frames = int(n_frames)
    duration = (n_frames - 1) / fps
    n_knots = max(2, int(np.ceil(duration / knot_interval_s)) + 1)
    knot_t = np.linspace(0.0, max(duration, 1.0 / fps), n_knots)
    mid, half = (body.lower + body.upper) / 2, amplitude * (body.upper - body.lower) / 2
    lo, hi = mid - half, mid + half
    rest = body.rest_pose()
    lo[:2], hi[:2] = -root_range_m, root_range_m
    lo[2], hi[2] = rest[2] - root_bob_m, rest[2] + root_bob_m
    lo, hi = np.maximum(lo, body.lower), np.minimum(hi, body.upper)
    knots = rng.uniform(lo, hi, size=(n_knots, body.n_dof))
    angles = PchipInterpolator(knot_t, knots, axis=0)(np.arange(n_frames) / fps)
    return body.clip(angles)  # PCHIP stays within its knots; clip only removes rounding
