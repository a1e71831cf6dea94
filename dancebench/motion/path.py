"""The postures of a scheduled figure and the path and timing the body moves along.

Postures. The three group HMMs of a figure share one clock, the figure's beat phase,
so torso, arms and legs stay in step. State ``i`` of a group occupies the beat-phase
interval ``beats * (offset_ + phases_[i .. i+1])`` (its share of the figure measured on
the training repetitions, so state durations scale with the beat period; ``offset_`` is
where the group's clock starts, :mod:`dancebench.motion.figures`, so the last states
of a figure run on into the next beat span). A state is a stationary segment (one
Gaussian), so its mean is *held* over the middle share ``GroupHMM.hold_share_`` of its
interval, the share the captured dancer rests at a pose
(:func:`dancebench.motion.repetitions.hold_share`; 0 for motion that never stops): two
key frames with the mean, at the ends of that middle part (one, for a share of 0)
(:func:`key_frames`). A figure cut short keeps the states whose intervals it completes.
The torso key frames are mapped from the figure's own frame
(:func:`~dancebench.motion.features.torso_absolute`) with the origin carried from figure
to figure by each figure's closing offset. With ``variability > 0`` each key frame is
drawn from its state's Gaussian, scaled by ``variability``; ``variability=0`` plays the
state means.

Path and timing. Between holds the body moves along a path and on a timing, as
animators separate them (Lasseter, "Principles of traditional animation applied to 3D
computer animation", SIGGRAPH 1987: slow in and slow out): the path is one C2 cubic
spline per DoF through the poses (a knot at each hold's middle), and each move from one
hold to the next eases in and out along it (a smoothstep in time); a pose that is not
held is passed through at the pace of the path (a cubic Hermite timing that starts or
ends at rest only at a hold). The speed is zero at every hold, so the motion is C1
whatever the path's tangents, still during each hold and moving in between. Where a
spline segment would swing out of the range of its two poses by more than
``OVERSHOOT`` (a quarter) of their difference, or ``MIN_OVERSHOOT`` (0.02 rad) for poses
nearly alike, that DoF moves straight between them instead, so large pose changes do
not make the spline ring (:func:`eased_spline`). A spline and not a monotone curve: the
dancers' own motion passes through its key poses on smooth curves, and the moves
between holds are what the kinematic beats are made of (measurements:
``docs/decisions/0007-synthesis-path-and-alignment.md``).

Offers :func:`key_frames`, :func:`eased_spline`, :func:`evaluate_keys`,
:func:`drop_after` and :func:`continuous_expmaps`.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from dancebench.body import GROUPS
from dancebench.motion.features import heading, torso_absolute, yaw_matrix
from dancebench.motion.schedule import time_at

#: A spline segment may swing out of its two poses' range by this share of their
#: difference, or this much (rad or m), before that DoF moves straight (module docstring).
OVERSHOOT = 0.25
MIN_OVERSHOOT = 0.02


def key_frames(fig, times, origin, rng, variability):
    """Key-frame times and values per group for one (possibly cut) figure."""
    n_used = len(times) - 1
    out = {}
    for group in GROUPS:
        hmm = fig.groups[group]
        low, high = (fig.beats * (hmm.offset_ + hmm.phases_[i]) for i in (np.s_[:-1], np.s_[1:]))
        centre, half = (low + high) / 2, hmm.hold_share_ * (high - low) / 2
        # a cut figure keeps the states it completes; a whole one runs on by its offset
        keep = high <= n_used + 1e-9 if n_used < fig.beats else np.ones(len(low), bool)
        keep[0] = True
        values = hmm.means_[keep].copy()
        if variability > 0:
            for k, cov in enumerate(hmm.covars_[keep]):
                values[k] += variability * rng.multivariate_normal(np.zeros(len(cov)), cov)
        ends = np.column_stack([centre - half, centre + half])[keep]
        if n_used < fig.beats:
            ends = np.minimum(ends, n_used)
        t = time_at(np.asarray(times, dtype=float), ends.ravel())
        out[group] = (t, np.repeat(values, 2, axis=0))
    rel = out["torso"][1]
    out["torso"] = (out["torso"][0], torso_absolute(rel, origin))
    end = fig.closing if n_used == fig.beats else rel[-1]
    x0, y0, psi0 = origin
    xy = yaw_matrix(psi0)[:2, :2] @ end[:2] + (x0, y0)
    return out, (float(xy[0]), float(xy[1]), float(psi0 + heading(end[3:])))


def eased_spline(times, values, t):
    """Poses at times ``t`` from key frames: a spline path timed by holds and eases.

    Runs of equal key frames are holds; a single key frame is a pose passed through. The
    path is one C2 cubic spline through the poses, a knot at each hold's middle, except
    that a DoF moves straight between two poses where the spline would overshoot them
    (``OVERSHOOT``, ``MIN_OVERSHOOT``). Each move between two poses is timed by a cubic
    Hermite curve in time that starts (ends) at rest at a hold and at the path's own pace
    at a pose passed through: between two holds a smoothstep (each hold is still, each
    move eases in and out), between two poses passed through the path at constant pace.
    The motion is C1.
    """
    new = np.r_[True, np.any(np.diff(values, axis=0) != 0, axis=1)]
    starts = times[new]
    ends = times[np.r_[np.flatnonzero(new)[1:] - 1, len(times) - 1]]
    poses = values[new]
    if len(poses) == 1:
        return np.repeat(poses, len(t), axis=0)
    knots = (starts + ends) / 2
    t = np.clip(t, starts[0], ends[-1])
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(poses) - 2)
    span = np.maximum(starts[1:] - ends[:-1], 1e-12)
    gaps = np.diff(knots)
    pace = span / gaps  # the path advances at the pace of time at a pose passed through
    held = ends - starts > 1e-4
    m0, m1 = np.where(held[:-1], 0.0, pace)[k], np.where(held[1:], 0.0, pace)[k]
    u = np.clip((t - ends[k]) / span[k], 0.0, 1.0)
    h = (u ** 3 - 2 * u ** 2 + u) * m0 + (3 * u ** 2 - 2 * u ** 3) + (u ** 3 - u ** 2) * m1
    ease = h[:, None]
    spline = CubicSpline(knots, poses)
    along = spline(knots[:-1, None] + np.linspace(0.0, 1.0, 17) * gaps[:, None])
    low, high = np.minimum(poses[:-1], poses[1:]), np.maximum(poses[:-1], poses[1:])
    room = np.maximum(OVERSHOOT * (high - low), MIN_OVERSHOOT)
    curved = (along.min(axis=1) >= low - room) & (along.max(axis=1) <= high + room)
    return np.where(curved[k], spline(knots[k] + ease[:, 0] * gaps[k]),
                    poses[k] + ease * (poses[k + 1] - poses[k]))


def evaluate_keys(curves, index, n_dof, t):
    """Motion ``(len(t), n_dof)`` from the key frames ``{group: (times, values)}``."""
    motion = np.empty((len(t), n_dof))
    for g, (kt, kv) in curves.items():
        motion[:, index[g]] = eased_spline(kt, kv, t)
    return motion


def drop_after(group_keys, time_s):
    """Remove the trailing key frames later than ``time_s`` (keeping at least one)."""
    times, values = group_keys
    while len(times) > 1 and times[-1] > time_s:
        times.pop()
        values.pop()


def continuous_expmaps(v):
    """Flip each exp map to the equivalent closest to its predecessor (rows of (K, 3)).

    Examples
    --------
    A turn of -3 rad about z is the turn of 2 pi - 3 rad the other way, nearer to 3 rad:

    >>> import numpy as np
    >>> continuous_expmaps(np.array([[0.0, 0.0, 3.0], [0.0, 0.0, -3.0]]))[:, 2].round(4)
    array([3.    , 3.2832])
    """
    v = v.copy()
    for k in range(1, len(v)):
        angle = np.linalg.norm(v[k])
        if angle > 1e-9:
            alt = v[k] * (1.0 - 2.0 * np.pi / angle)
            if np.linalg.norm(alt - v[k - 1]) < np.linalg.norm(v[k] - v[k - 1]):
                v[k] = alt
    return v
