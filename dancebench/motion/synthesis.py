"""Beat-synchronous dance synthesis from figure HMMs (Ofli et al., ICASSP 2008, Sec. 4).

Given the beats detected in a test track, its genre per window and the trained
figures, the avatar dances: figures are placed on the beats by genre
(:mod:`dancebench.motion.schedule`), each figure's states become held key poses joined
by eased moves along a spline path (:mod:`dancebench.motion.path`), and the motion is
time-warped onto the beats.

Transitions. A move to *another* figure (or genre) goes between poses further apart
than the states of one figure, so it is given ``TRANSITION_BEATS`` (one beat): the key
frames within half a beat of the boundary, on either side, are left out. After an idle
beat (unknown music) the avatar holds the posture it has reached at that beat (a
figure's run-on is cut there; before any figure, the opening posture of the first
figure), and a figure after an idle beat moves into its poses over half a beat.

Beat alignment (``align``, on by default; Kim, Park & Shin, "Rhythmic-motion synthesis
based on motion-beat analysis", SIGGRAPH 2003). The motion's kinematic beats (speed
minima, :func:`dancebench.motion.kinematics.motion_beats`) are moved onto the nearest
detected beat by a monotone time warp (:func:`dancebench.motion.kinematics.beat_warp`:
never more than 1.5 times faster or slower than the figure's own timing, so some stay
where they are). The poses and the timeline are unchanged; the timing within a figure
is not the dancer's any more. The paper's Figure 5 (:func:`figure_trajectory`,
DTW-aligned) is measured without alignment. What alignment and the path cost and gain:
``docs/decisions/0007-synthesis-path-and-alignment.md``.

This module offers :class:`Synthesis`, :func:`synthesize` and :func:`figure_trajectory`
(one repetition from the state means, the model side of the paper's Figure 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.body import GROUPS
from dancebench.errors import InputError
from dancebench.motion.kinematics import beat_warp, motion_beats
from dancebench.motion.path import continuous_expmaps, drop_after, evaluate_keys, key_frames
from dancebench.motion.schedule import IDLE, schedule

#: A change to another figure leaves the key frames within half this many beats of the
#: boundary out on both sides (module docstring).
TRANSITION_BEATS = 1.0


@dataclass
class Synthesis:
    """Synthesised motion and its timeline.

    Attributes
    ----------
    motion : np.ndarray [shape=(T, n_dof)]
        DoF values per frame at ``fps``.
    fps : float
    timeline : list of Entry
    """

    motion: np.ndarray
    fps: float
    timeline: list


def synthesize(figures, body, beat_times, windows, duration_s, *, fps=30.0,
               switch="beat", variability=0.0, align=True, rng=None):
    """Dance to a track.

    Parameters
    ----------
    figures : list of FigureModel
    body : dancebench.body.Body
    beat_times : np.ndarray [shape=(B,)]
        Detected beats of the track, seconds.
    windows : list of tuple
        ``(start_s, end_s, genre, ...)`` from the genre classifier.
    duration_s : float
        Track length in seconds.
    fps : float
        Frame rate of the motion.
    switch : str
        ``"boundary"`` or ``"beat"`` (:mod:`dancebench.motion.schedule`).
    variability : float
        Scale of the per-key-frame draws from the state Gaussians, >= 0.
    align : bool
        Time-warp the motion so that its kinematic beats near a beat fall on it
        (:func:`dancebench.motion.kinematics.beat_warp`).
    rng : None, int or np.random.Generator

    Returns
    -------
    synthesis : Synthesis
    """
    if not figures:
        raise InputError("no trained figures to dance")
    if not duration_s > 0 or not fps > 0:
        raise InputError(f"duration_s={duration_s} and fps={fps} must be positive")
    if variability < 0:
        raise InputError(f"variability must be >= 0, got {variability}")
    rng = np.random.default_rng(rng)
    plan = schedule(figures, beat_times, windows, duration_s, switch=switch)
    index = {g: body.group_indices(g) for g in GROUPS}
    curves = _curves(_plan_keys(figures, plan, rng, variability))
    n_frames = int(round(duration_s * fps))
    t = np.arange(n_frames) / fps
    motion = evaluate_keys(curves, index, body.n_dof, t)
    if align and n_frames >= 3:
        kinematic = motion_beats(body.fk(body.clip(motion)), fps)
        warp = beat_warp(kinematic, np.asarray(beat_times, dtype=float), duration_s)
        motion = evaluate_keys(curves, index, body.n_dof, warp(t))
    return Synthesis(body.clip(motion), float(fps), [e for e, _, _ in plan])


def _plan_keys(figures, plan, rng, variability):
    """Key frames ``{group: (times, values)}`` of every entry of the plan, in time order.

    An idle entry holds the pose reached by its start; a change of figure drops the
    keys within half of ``TRANSITION_BEATS`` of the change, so the move is slower.
    """
    origin = (0.0, 0.0, 0.0)
    keys = {g: ([], []) for g in GROUPS}
    first, _ = key_frames(figures[0], np.arange(figures[0].beats + 1.0), origin, rng, 0.0)
    hold = {g: first[g][1][0] for g in GROUPS}
    previous = None
    for entry, fig, times in plan:
        if fig is None:  # hold the pose reached by the start of the idle beat
            for g in GROUPS:
                drop_after(keys[g], entry.start_s)
                if keys[g][0]:
                    hold[g] = keys[g][1][-1]
                keys[g][0].extend([entry.start_s, entry.end_s])
                keys[g][1].extend([hold[g], hold[g]])
            previous = IDLE
            continue
        frames, origin = key_frames(fig, times, origin, rng, variability)
        reach = TRANSITION_BEATS / 2 * (times[1] - times[0])
        for g in GROUPS:
            t, v = frames[g]
            if previous is not None and previous is not fig:  # another figure: move slower
                if previous is not IDLE:
                    drop_after(keys[g], entry.start_s - reach)
                late = t >= entry.start_s + reach
                late[-1] = True
                t, v = t[late], v[late]
            if keys[g][0]:  # a run-on of clock offsets: keys stay in time order
                later = t > keys[g][0][-1] + 1e-3
                t, v = t[later], v[later]
            keys[g][0].extend(t)
            keys[g][1].extend(v)
            hold[g] = frames[g][1][-1]
        previous = fig
    return keys


def _curves(keys):
    """Key times made strictly increasing, and the torso rotations made continuous."""
    curves = {}
    for g in GROUPS:
        kt, kv = np.asarray(keys[g][0]), np.asarray(keys[g][1])
        kt = np.maximum.accumulate(kt + 1e-6 * np.arange(len(kt)))
        if g == "torso":
            kv[:, 3:] = continuous_expmaps(kv[:, 3:])
        curves[g] = (kt, kv)
    return curves


def figure_trajectory(fig, body, *, fps=30.0, bpm=None):
    """One repetition of a figure played from its state means at a constant tempo.

    Parameters
    ----------
    fig : FigureModel
    body : dancebench.body.Body
    fps : float
    bpm : float, optional
        Tempo; the figure's training tempo by default.

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
        ``T = round(beats * 60 / bpm * fps)`` frames from the figure's first beat.
    """
    period = 60.0 / (bpm or fig.bpm)
    duration = fig.beats * period
    beats = np.arange(2 * fig.beats) * period
    # The second of two repetitions: its start carries the first one's run-on (the
    # states' clock offset), as in a dance.
    motion = synthesize([fig], body, beats, [(0.0, 2 * duration, fig.genre)], 2 * duration,
                        fps=fps, align=False).motion
    n = int(round(duration * fps))
    return motion[len(motion) - n:]
