"""Dance figures: cyclic key-pose sequences per body group, and their varied realisations.

A figure (the paper's "dance figure", Ofli et al., ICASSP 2008) spans a fixed number of
beats. For each body group (``torso``, ``upper``, ``lower``; the DoF groups of
``body.json``) it holds a cyclic sequence of ``K_g`` key poses at key phases
``k / K_g`` of the figure, ``k = 0 .. K_g - 1``: key 0 falls on the figure's first beat.
The paper's figures (card ``paper``, :func:`default_figure`) mirror its state counts:

====== ===== ===== ===== =====
figure beats lower upper torso
====== ===== ===== ===== =====
salsa  8     13    12    14
belly  3     6     8     5
====== ===== ===== ===== =====

The figures themselves, the paper's designed ones and the family's procedural ones, are
made in :mod:`synth_data.choreography`.

A *realisation* repeats the figure back to back over beat phase (beats since the first
beat) and varies it per repetition like a person does: key times jitter, the excursion
from the figure's mean pose is scaled, and each key pose gets Gaussian noise, all scaled
by one ``variability`` setting and drawn from ``rng``. The realised key poses of all
repetitions are joined by one cubic spline per group over beat phase, evaluated through a
time warp that makes the dancer *hit and hold* each key pose, as dancers do: the motion
eases into the key pose (velocity falling smoothly to zero), holds it for a share
``dwell`` of the key interval (half before, half after the key time) and eases out
towards the next one; a figure with hold share 0 does not stop at all, the spline
passes through its key poses. Motion is C1 everywhere, across repetition boundaries too (no
velocity jumps). The holds give the figure countable poses: a left-to-right HMM of one
repetition needs one state per held pose (plus one: a repetition starts and ends in the
hold of key 0), and more states only model the short moves between holds (see
:data:`DWELL` for what was measured). The root height is left at rest:
:func:`synth_data.dances.plant_feet` sets it from the legs.

This module offers

- :class:`Figure` -- name, genre, beats and the key poses of each group;
- :func:`realise` -- the key poses of ``n`` varied repetitions over beat phase;
- :func:`motion` -- angles ``(T, n_dof)`` at given beat phases.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from synth_data.errors import InputError
from synth_data.skeleton import GROUPS

#: Per-repetition variation at ``variability = 1``: key-time jitter (fraction of the key
#: spacing, clipped to +-MAX_JITTER), relative amplitude, pose noise (rad, and m for
#: translations).
TIMING_JITTER = 0.08
MAX_JITTER = 0.3
AMPLITUDE_JITTER = 0.08
POSE_NOISE_RAD = 0.03
POSE_NOISE_M = 0.005
#: Share of every key interval the dancer holds the key poses in the paper's figures (see
#: :func:`motion`): half the time holding, half moving, a moderate "hit the pose" style
#: (peak speed three times the mean). The family draws its own (:mod:`synth_data.family`).
DWELL = 0.5
#: Realised key poses stay this far inside the joint limits (rad or m).
LIMIT_MARGIN = 0.02


@dataclass(frozen=True)
class Figure:
    """A dance figure: key poses per body group over a fixed number of beats.

    Attributes
    ----------
    name : str
        Figure name (written to ``segments.csv``).
    genre : str
        Music genre the figure is danced to.
    beats : int
        Beats per repetition.
    key_poses : dict of str to np.ndarray [shape=(K_g, n_g)]
        Per group, the ``K_g`` key poses over the group's DoF (order of
        ``Body.group_indices(group)``), key ``k`` at figure phase ``k / K_g``.
    hold_share : float
        Share of every key interval the dancer holds the key poses (see :func:`motion`).
    """

    name: str
    genre: str
    beats: int
    key_poses: dict
    hold_share: float = DWELL

    def n_keys(self, group):
        """Number of key poses of one group."""
        return len(self.key_poses[group])

    def keypose_truth(self):
        """The JSON-ready ``keyposes.json`` entry: beats, key poses per group, hold share."""
        return {"beats": self.beats, **{g: self.n_keys(g) for g in GROUPS},
                "hold_share": float(self.hold_share)}


# ---------------------------------------------------------------- realisation
def realise(figure, body, n_repetitions, *, first_repetition=0, variability=1.0, rng=None):
    """Key poses of ``n_repetitions`` varied repetitions, over beat phase.

    Repetition ``r`` (counted from ``first_repetition``, which may be negative for a
    lead-in) starts on beat ``r * figure.beats``.

    Parameters
    ----------
    figure : Figure
    body : synth_data.skeleton.Skeleton
    n_repetitions : int
        Number of repetitions, >= 1.
    first_repetition : int
        Index of the first repetition.
    variability : float
        Scale of the per-repetition timing, amplitude and pose variation, >= 0
        (0 repeats the figure exactly; 1 is a normal dancer).
    rng : None, int or np.random.Generator
        Source of the variation.

    Returns
    -------
    knots : dict of str to (np.ndarray [shape=(n_repetitions * K_g,)], np.ndarray [shape=(n_repetitions * K_g, n_g)])
        Per group, increasing key times in beats and the realised key poses.
    """  # noqa: E501
    if not variability >= 0:
        raise InputError(f"variability must be >= 0, got {variability}")
    if int(n_repetitions) != n_repetitions or n_repetitions < 1:
        raise InputError(f"n_repetitions must be a positive integer, got {n_repetitions}")
    rng = np.random.default_rng(rng)
    reps = np.arange(first_repetition, first_repetition + int(n_repetitions))
    amplitude = 1.0 + variability * AMPLITUDE_JITTER * rng.standard_normal(len(reps))
    knots = {}
    for group in GROUPS:
        keys = figure.key_poses[group]
        k, n = keys.shape
        idx = body.group_indices(group)
        spacing = figure.beats / k
        jitter = np.clip(variability * TIMING_JITTER * rng.standard_normal((len(reps), k)),
                         -MAX_JITTER, MAX_JITTER)
        jitter[:, 0] = 0.0  # every repetition starts on its beat
        times = (reps[:, None] * figure.beats + (np.arange(k) + jitter) * spacing).ravel()
        noise_scale = np.array([POSE_NOISE_M if body.dofs[i].role == "translation"
                                else POSE_NOISE_RAD for i in idx])
        mean = keys.mean(axis=0)
        poses = (mean + amplitude[:, None, None] * (keys - mean)
                 + variability * noise_scale * rng.standard_normal((len(reps), k, n)))
        lo, hi = body.lower[idx] + LIMIT_MARGIN, body.upper[idx] - LIMIT_MARGIN
        knots[group] = (times, np.clip(poses.reshape(-1, n), lo, hi))
    return knots


def motion(figure, body, beat_phase, *, variability=1.0, dwell=None, rng=None):
    """Joint angles of the figure danced back to back, at the given beat phases.

    Repetition ``r`` spans beats ``[r * beats, (r + 1) * beats)``; phases before 0 are a
    lead-in (repetition -1 and earlier). Knots extend one repetition beyond both ends
    so the spline is supported everywhere.

    Parameters
    ----------
    figure : Figure
    body : synth_data.skeleton.Skeleton
    beat_phase : np.ndarray [shape=(T,)]
        Beat phase of every frame (see :func:`synth_data.tempo.time_to_phase`).
    variability : float
        See :func:`realise`.
    dwell : float, optional
        Share of every key interval spent holding key poses, in [0, 1) (default: the
        figure's ``hold_share``). With ``u`` in
        [0, 1] across the interval between two key times, the spline is evaluated at the
        warped time ``smoothstep((u - dwell / 2) / (1 - dwell))`` (clipped to [0, 1]):
        the key pose is held for ``u < dwell / 2`` and ``u > 1 - dwell / 2``, and the
        move between has zero velocity at both ends (ease out, ease in). 0 is smooth
        motion: the spline is evaluated at the beat phase itself and passes through the
        key poses without stopping.
    rng : None, int or np.random.Generator

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
        DoF values within the joint limits; the root height is the rest height.
    """
    dwell = figure.hold_share if dwell is None else dwell
    if not 0.0 <= dwell < 1.0:
        raise InputError(f"dwell must be in [0, 1), got {dwell}")
    beat_phase = np.asarray(beat_phase, dtype=float)
    first = int(np.floor(beat_phase.min() / figure.beats)) - 1
    last = int(np.floor(beat_phase.max() / figure.beats)) + 1
    knots = realise(figure, body, last - first + 1, first_repetition=first,
                    variability=variability, rng=rng)
    angles = np.broadcast_to(body.rest_pose(), (len(beat_phase), body.n_dof)).copy()
    for group, (times, poses) in knots.items():
        if dwell == 0.0:  # smooth: through the key poses without stopping
            warped = beat_phase
        else:
            i = np.clip(np.searchsorted(times, beat_phase, side="right") - 1, 0,
                        len(times) - 2)
            span = times[i + 1] - times[i]
            u = np.clip((beat_phase - times[i]) / span, 0.0, 1.0)
            v = np.clip((u - dwell / 2) / (1.0 - dwell), 0.0, 1.0)
            warped = times[i] + span * v * v * (3.0 - 2.0 * v)
        angles[:, body.group_indices(group)] = CubicSpline(times, poses)(warped)
    return body.clip(angles)
