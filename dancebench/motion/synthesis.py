"""Beat-synchronous dance synthesis from figure HMMs (Ofli et al., ICASSP 2008, Sec. 4).

Given the beats detected in a test track, its genre per window and the trained
figures, the avatar dances as follows.

Schedule. Figures start on beats. At the current beat the genre of the music there
(the window whose centre is nearest) picks the figure: the figures of that genre in
turn. The figure spans its number of beats at the *local* tempo: its ``k``-th beat is
the ``k``-th detected beat after its start (beyond the last detected beat the last
inter-beat interval is repeated).

Metrical level. A beat tracker may lock to half or double the tempo a figure was
learnt at. Each figure is therefore danced at the metrical level closest to its
training tempo: when the detected tempo over the figure's span is below
``fig.bpm / LEVEL_SWITCH`` the figure's beats are half-beats (midpoints between
detected beats); above ``fig.bpm * LEVEL_SWITCH`` they are every other detected beat.
``LEVEL_SWITCH = sqrt(2)`` leaves a track that slows down or speeds up by up to 41 %
on its detected beats. Beat positions are counted in (fractional) detected-beat units,
so every figure still starts where the previous one ended, on a beat of its level.

With ``switch="boundary"`` (the paper's behaviour) a
genre change takes effect at the next figure boundary; with ``switch="beat"`` (the
default, the documented transition) a figure is cut at the first beat whose genre
differs and the new one starts there, the trajectory staying smooth. On the ``mixed``
track of the default preset (genre changes every 7 s; detected beats, the genre
classifier's windows) the default dances the right genre in 97.5 % of the windows,
against 92.5 % when switching at figure boundaries (a salsa figure lasts 2.6 s).

Unknown music. When the genre at a beat is ``"unknown"`` or has no figure, the
avatar holds the posture it has reached at that beat (a figure's run-on is cut there;
before any figure, the opening posture of the first figure) for one beat and asks again
at the next beat; a figure after an idle beat moves into its poses over half a beat;
the timeline shows figure ``"idle"``. Fewer than two detected beats make the whole track idle.

Postures. The three group HMMs of a figure share one clock, the figure's beat phase,
so torso, arms and legs stay in step. State ``i`` of a group occupies the beat-phase
interval ``beats * (offset_ + phases_[i .. i+1])`` (its share of the figure measured on
the training repetitions, so state durations scale with the beat period; ``offset_`` is
where the group's clock starts, :mod:`dancebench.motion.figures`, so the last states
of a figure run on into the next beat span). A state is a
stationary segment (one Gaussian), so its mean is *held* over the middle share
``GroupHMM.hold_share_`` of its interval, the share the captured dancer rests at a pose
(:func:`dancebench.motion.repetitions.hold_share`; 0 for motion that never stops): two key
frames with the mean, at the ends of that middle part (one, for a share of 0).
Between holds the body moves along a path and on a timing, as animators separate them:
the path is one C2 cubic spline per DoF through the poses (a knot at each hold's
middle), and each move from one hold to the next eases in and out along it (a
smoothstep in time); a pose that is not held is passed through at the pace of the path
(a cubic Hermite timing that starts or ends at rest only at a hold). The speed is zero
at every hold, so the motion is C1 whatever the path's tangents, still during each hold
and moving in between. Where a spline segment
would swing out of the range of its two poses by more than ``OVERSHOOT`` (a quarter) of
their difference, or ``MIN_OVERSHOOT`` (0.02 rad) for poses nearly alike, that DoF moves
straight between them instead: large pose changes do not make the spline ring (on the
tests' figures of random key poses the largest step between frames was 1.69 rad
without this, 0.64 with it). Why a spline and not a monotone curve: the dancers' own
motion passes through its key poses on smooth curves, and the moves between holds are
what the kinematic beats are made of. Measured on truth + N(0, 0.02) angles of
default-preset training takes, danced on the take's own beats (seeds 0-3): RMS angle
error to the dancer's motion (without alignment) 0.87-1.16 deg for salsa and 1.13-1.42
for belly, against 0.97-1.22 and 1.31-1.74 for straight moves and 1.06-1.30 and
1.47-1.82 for the monotone (PCHIP) curve through the hold key frames of earlier
versions.

Beat alignment (``align``, on by default; Kim, Park & Shin, SIGGRAPH 2003). The
motion's kinematic beats (speed minima, :func:`dancebench.motion.kinematics.motion_beats`)
are moved onto the nearest detected beat by a monotone time warp
(:func:`dancebench.motion.kinematics.beat_warp`: never more than 1.5 times faster or
slower than the figure's own timing, so some stay where they are). The poses and the
timeline are unchanged; the timing within a figure is not the dancer's any more.
Beat Align Score (harmonic mean) of 20 s default-preset test tracks danced with figures
learnt from truth + N(0, 0.02) angles of the training takes, seeds 0-7, mean (worst)
(:func:`dancebench.metrics.synthesis.measure_beat_alignment`; straight moves are
``OVERSHOOT = MIN_OVERSHOOT = 0``, close to the PCHIP curve of earlier versions):

=================================== ============= =============
synthesis                           salsa         belly
=================================== ============= =============
straight moves                      0.33 (0.20)   0.48 (0.42)
spline path                         0.41 (0.28)   0.44 (0.40)
spline path, aligned within 1/4     0.45 (0.32)   0.57 (0.49)
straight moves, aligned             0.56 (0.48)   0.63 (0.52)
spline path, aligned (the default)  0.56 (0.47)   0.59 (0.49)
the training takes' truth           0.42 (0.39)   0.47 (0.44)
=================================== ============= =============

Aligned, every seed dances above its own training take's truth in both genres (within
a quarter beat only: 3 of 8 salsa seeds below). The largest step between frames was
0.43 rad aligned and 0.33 without (the dancers': 0.48). The price is the dancer's
timing: danced on the training take's own beats, the frame-by-frame RMS angle
difference to the dancer grows from 0.9-1.4 deg to 4-7 deg (2-5 deg within a quarter
beat); the paper's Figure 5 (:func:`figure_trajectory`, DTW-aligned) is measured
without alignment.

A figure cut short (a genre change on a beat)
keeps the states whose intervals it completes. A move to *another* figure (or genre)
goes between poses further apart than the states of one figure, so it is given
``TRANSITION_BEATS`` (one beat): the key frames within half a beat of the boundary, on
either side, are left out (on the 60 s ``mixed`` track the largest step between frames
at a change of genre was 1.07 rad, 0.65 rad without holds; it is now below the
dancers' own). The torso key frames are mapped
from the figure's own frame (:func:`~dancebench.motion.features.torso_absolute`) with the
origin carried from figure to figure by each figure's closing offset. With
``variability > 0`` each key frame is drawn from its state's Gaussian, scaled by
``variability``, from ``rng``; ``variability=0`` plays the state means.

``timeline.csv`` has the header ``start_s,end_s,figure,genre,bpm``, one row per
scheduled figure or idle beat.

This module offers :class:`Entry`, :class:`Synthesis`, :func:`schedule`,
:func:`synthesize`, :func:`figure_trajectory` (one repetition from the state means, the
model side of the paper's Figure 5), :func:`write_timeline` and :func:`read_timeline`.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from dancebench.body import GROUPS
from dancebench.errors import InputError
from dancebench.files import atomic_write
from dancebench.motion.features import heading, torso_absolute, yaw_matrix
from dancebench.motion.kinematics import beat_warp, motion_beats

IDLE = "idle"
UNKNOWN = "unknown"
SWITCH_MODES = ("boundary", "beat")
TIMELINE_COLUMNS = ["start_s", "end_s", "figure", "genre", "bpm"]
#: A spline segment may swing out of its two poses' range by this share of their
#: difference, or this much (rad or m), before that DoF moves straight (module docstring).
OVERSHOOT = 0.25
MIN_OVERSHOOT = 0.02
#: A change to another figure leaves the key frames within half this many beats of the
#: boundary out on both sides (module docstring).
TRANSITION_BEATS = 1.0
#: Tempo ratio beyond which a figure is danced at half or double the detected beat rate.
LEVEL_SWITCH = np.sqrt(2.0)


@dataclass(frozen=True)
class Entry:
    """One row of ``timeline.csv``: a figure (or idle hold) between two beats."""

    start_s: float
    end_s: float
    figure: str
    genre: str
    bpm: float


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


def _genre_lookup(windows):
    """Function ``t -> genre`` of the window whose centre is nearest ``t``."""
    if not windows:
        return lambda t: UNKNOWN
    centres = np.array([(w[0] + w[1]) / 2 for w in windows])
    order = np.argsort(centres)
    centres, genres = centres[order], [windows[i][2] for i in order]

    def genre_at(t):
        k = int(np.searchsorted(centres, t))
        if k == len(centres) or (k > 0 and t - centres[k - 1] <= centres[k] - t):
            k -= 1
        return genres[k]

    return genre_at


def _time_at(beats, pos):
    """Time of fractional beat positions, extrapolating with the end intervals."""
    pos = np.asarray(pos, dtype=float)
    idx = np.arange(len(beats))
    first, last = beats[1] - beats[0], beats[-1] - beats[-2]
    return np.where(pos < 0, beats[0] + pos * first,
                    np.where(pos > idx[-1], beats[-1] + (pos - idx[-1]) * last,
                             np.interp(pos, idx, beats)))


def _level(beats, pos, fig):
    """Detected beats per figure beat: 0.5, 1 or 2 (module docstring)."""
    times = _time_at(beats, pos + np.arange(fig.beats + 1))
    ratio = 60.0 * fig.beats / (times[-1] - times[0]) / fig.bpm
    return 0.5 if ratio < 1 / LEVEL_SWITCH else 2.0 if ratio > LEVEL_SWITCH else 1.0


def schedule(figures, beat_times, windows, duration_s, *, switch="beat"):
    """Place figures on the beats (see the module docstring).

    Parameters
    ----------
    figures : list of FigureModel
    beat_times : np.ndarray [shape=(B,)]
        Detected beats in seconds.
    windows : list of tuple
        ``(start_s, end_s, genre, ...)`` genre per window.
    duration_s : float
        Length of the track.
    switch : str
        ``"boundary"`` or ``"beat"``.

    Returns
    -------
    plan : list of tuple
        ``(Entry, figure or None, times of the entry's n + 1 figure beats)``.
    """
    if switch not in SWITCH_MODES:
        raise InputError(f"switch={switch!r} is not one of {SWITCH_MODES}")
    beats = np.sort(np.asarray(beat_times, dtype=float))
    beats = beats[beats < duration_s]
    if len(beats) < 2:
        return [(Entry(0.0, float(duration_s), IDLE, UNKNOWN, 0.0), None,
                 np.array([0.0, float(duration_s)]))]
    genre_at = _genre_lookup(windows)
    by_genre, turn = {}, {}
    for fig in figures:
        by_genre.setdefault(fig.genre, []).append(fig)
    plan, pos = [], 0.0
    while pos <= len(beats) - 1 and _time_at(beats, pos) < duration_s:
        genre = genre_at(float(_time_at(beats, pos)))
        options = by_genre.get(genre)
        if options:
            fig = options[turn.get(genre, 0) % len(options)]
            turn[genre] = turn.get(genre, 0) + 1
            n, step = fig.beats, _level(beats, pos, fig)
            if switch == "beat":
                later = _time_at(beats, pos + step * np.arange(1, n))
                cut = [k + 1 for k, t in enumerate(later)
                       if t < beats[-1] and genre_at(float(t)) != genre]
                n = cut[0] if cut else n
            name = fig.name
        else:
            fig, n, step, name = None, 1, 1.0, IDLE
        times = _time_at(beats, pos + step * np.arange(n + 1))
        plan.append((Entry(float(times[0]), float(times[-1]), name, genre,
                           float(60.0 * n / (times[-1] - times[0]))), fig, times))
        pos += step * n
    return plan


def _key_frames(fig, times, origin, rng, variability):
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
        t = _time_at(np.asarray(times, dtype=float), ends.ravel())
        out[group] = (t, np.repeat(values, 2, axis=0))
    rel = out["torso"][1]
    out["torso"] = (out["torso"][0], torso_absolute(rel, origin))
    end = fig.closing if n_used == fig.beats else rel[-1]
    x0, y0, psi0 = origin
    xy = yaw_matrix(psi0)[:2, :2] @ end[:2] + (x0, y0)
    return out, (float(xy[0]), float(xy[1]), float(psi0 + heading(end[3:])))


def _eased_spline(times, values, t):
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


def _evaluate(curves, index, n_dof, t):
    """Motion ``(len(t), n_dof)`` from the key frames ``{group: (times, values)}``."""
    motion = np.empty((len(t), n_dof))
    for g, (kt, kv) in curves.items():
        motion[:, index[g]] = _eased_spline(kt, kv, t)
    return motion


def _drop_after(group_keys, time_s):
    """Remove the trailing key frames later than ``time_s`` (keeping at least one)."""
    times, values = group_keys
    while len(times) > 1 and times[-1] > time_s:
        times.pop()
        values.pop()


def _continuous_expmaps(v):
    """Flip each exp map to the equivalent closest to its predecessor (rows of (K, 3))."""
    v = v.copy()
    for k in range(1, len(v)):
        angle = np.linalg.norm(v[k])
        if angle > 1e-9:
            alt = v[k] * (1.0 - 2.0 * np.pi / angle)
            if np.linalg.norm(alt - v[k - 1]) < np.linalg.norm(v[k] - v[k - 1]):
                v[k] = alt
    return v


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
        ``"boundary"`` or ``"beat"`` (module docstring).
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
    origin = (0.0, 0.0, 0.0)
    keys = {g: ([], []) for g in GROUPS}
    first, _ = _key_frames(figures[0], np.arange(figures[0].beats + 1.0), origin, rng, 0.0)
    hold = {g: first[g][1][0] for g in GROUPS}
    previous = None
    for entry, fig, times in plan:
        if fig is None:  # hold the pose reached by the start of the idle beat
            for g in GROUPS:
                _drop_after(keys[g], entry.start_s)
                if keys[g][0]:
                    hold[g] = keys[g][1][-1]
                keys[g][0].extend([entry.start_s, entry.end_s])
                keys[g][1].extend([hold[g], hold[g]])
            previous = IDLE
            continue
        frames, origin = _key_frames(fig, times, origin, rng, variability)
        reach = TRANSITION_BEATS / 2 * (times[1] - times[0])
        for g in GROUPS:
            t, v = frames[g]
            if previous is not None and previous is not fig:  # another figure: move slower
                if previous is not IDLE:
                    _drop_after(keys[g], entry.start_s - reach)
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
    n_frames = int(round(duration_s * fps))
    t = np.arange(n_frames) / fps
    curves = {}
    for g in GROUPS:
        kt, kv = np.asarray(keys[g][0]), np.asarray(keys[g][1])
        kt = np.maximum.accumulate(kt + 1e-6 * np.arange(len(kt)))
        if g == "torso":
            kv[:, 3:] = _continuous_expmaps(kv[:, 3:])
        curves[g] = (kt, kv)
    motion = _evaluate(curves, index, body.n_dof, t)
    if align and n_frames >= 3:
        kinematic = motion_beats(body.fk(body.clip(motion)), fps)
        warp = beat_warp(kinematic, np.asarray(beat_times, dtype=float), duration_s)
        motion = _evaluate(curves, index, body.n_dof, warp(t))
    return Synthesis(body.clip(motion), float(fps), [e for e, _, _ in plan])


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


def write_timeline(path, timeline):
    """Write ``timeline.csv`` atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TIMELINE_COLUMNS)
    for e in timeline:
        w.writerow([f"{e.start_s:.4f}", f"{e.end_s:.4f}", e.figure, e.genre, f"{e.bpm:.3f}"])
    atomic_write(path, lambda tmp: Path(tmp).write_text(buf.getvalue()))


def read_timeline(path):
    """Read ``timeline.csv`` into a list of :class:`Entry`."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError(f"{path}: timeline not found; run `dancebench synthesize`") from None
    if not rows or rows[0] != TIMELINE_COLUMNS:
        raise InputError(f"{path}: header {rows[0] if rows else None}, expected "
                         f"{TIMELINE_COLUMNS}")
    try:
        return [Entry(float(a), float(b), f, g, float(bpm)) for a, b, f, g, bpm in rows[1:]]
    except ValueError:
        raise InputError(f"{path}: rows must be start_s, end_s, figure, genre, bpm") from None
