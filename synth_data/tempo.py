"""Tempo curves and the beat times they imply.

A tempo curve is an array ``tempo`` of shape ``(K, 2)``: rows of ``(time_s, bpm)``,
times non-decreasing, tempo linear in time between rows and constant before the first
and after the last row. A repeated time marks a step (the tempo of a new section).
The musical position is the *beat phase* ``phi(t) = phase0 + integral bpm(s) / 60 ds``
from the first beat at ``first_beat_s`` (``phi = 0`` there); beat ``n`` sounds where
``phi = n``. Integrating a piecewise-linear tempo is exact (quadratic per segment), so
beat times follow the curve to floating-point precision, and :func:`phase_to_time`
inverts :func:`time_to_phase` exactly.

Bar positions count 1 .. ``beats_per_bar`` with 1 the downbeat; beat 0 is a downbeat.

This module offers

- :func:`tempo_curve` -- ``constant``, ``ramp``, ``slow-fast`` (slowed down, then sped up)
  and ``drift`` (a slow, smooth wander around a tempo, as a live band's);
- :func:`validate_tempo` -- rejects tempi outside ``BPM_RANGE`` with the limits stated;
- :func:`time_to_phase`, :func:`phase_to_time` -- beat phase at times and times of phases;
- :func:`beat_times` -- the ``(B, 2)`` beats (time_s, bar_position) within a duration.
"""

from __future__ import annotations

import numpy as np

from synth_data.errors import InputError

#: Tempi accepted anywhere in the world (BPM).
BPM_RANGE = (40.0, 300.0)
TEMPO_KINDS = ("constant", "ramp", "slow-fast", "drift")
#: Default relative depth of the ``slow-fast`` and ``drift`` curves.
SLOW_FAST_DEPTH = 0.25
DRIFT_DEPTH = 0.04
#: A ``drift`` curve is a sum of this many sinusoids with periods drawn in ``DRIFT_PERIODS_S``,
#: sampled every ``DRIFT_STEP_S`` seconds.
DRIFT_PARTS = 3
DRIFT_PERIODS_S = (15.0, 60.0)
DRIFT_STEP_S = 0.5


def validate_tempo(tempo, *, name="tempo"):
    """Check a tempo curve and return it as a float array.

    Parameters
    ----------
    tempo : array_like [shape=(K, 2)]
        Rows of ``(time_s, bpm)``.
    name : str
        What the curve is, for the error message.

    Returns
    -------
    tempo : np.ndarray [shape=(K, 2)]

    Raises
    ------
    InputError
        If the shape is wrong, times decrease or a tempo lies outside ``BPM_RANGE``.
    """
    tempo = np.atleast_2d(np.asarray(tempo, dtype=float))
    if tempo.ndim != 2 or tempo.shape[1] != 2 or len(tempo) == 0:
        raise InputError(f"{name}: expected rows of (time_s, bpm), got shape {tempo.shape}")
    if not np.all(np.isfinite(tempo)):
        raise InputError(f"{name}: contains non-finite values")
    if np.any(np.diff(tempo[:, 0]) < 0):
        raise InputError(f"{name}: times must be non-decreasing, got {tempo[:, 0].tolist()}")
    lo, hi = BPM_RANGE
    bad = (tempo[:, 1] < lo) | (tempo[:, 1] > hi)
    if np.any(bad):
        raise InputError(f"{name}: tempo {tempo[bad, 1][0]:g} BPM outside the supported "
                         f"{lo:g}-{hi:g} BPM (is it in beats per minute?)")
    return tempo


def tempo_curve(kind, bpm, duration_s, *, end_bpm=None, depth=None, rng=None):
    """A tempo curve of one of the standard shapes.

    Parameters
    ----------
    kind : {"constant", "ramp", "slow-fast", "drift"}
        ``constant``: ``bpm`` throughout. ``ramp``: linear from ``bpm`` to ``end_bpm``.
        ``slow-fast``: ``bpm`` for the first sixth, slowed down linearly to
        ``bpm * (1 - depth)`` at 40 % of the duration, held, then sped up to
        ``bpm * (1 + depth)`` at 85 % and held to the end (the paper's second demo).
        ``drift``: ``bpm * (1 + depth * sum_k a_k sin(2 pi t / P_k + phi_k))`` with
        ``DRIFT_PARTS`` sinusoids, periods ``P_k`` uniform in ``DRIFT_PERIODS_S``,
        phases uniform and weights ``a_k`` uniform in [0.5, 1] normalised to sum 1 (all
        from ``rng``), sampled every ``DRIFT_STEP_S`` (linear in between): a smooth wander
        that stays within ``+-depth`` of ``bpm`` and turns over tens of seconds.
    bpm : float
        Starting tempo (BPM); the centre tempo of ``drift``.
    duration_s : float
        Length of the curve (s), > 0.
    end_bpm : float, optional
        Final tempo of a ramp.
    depth : float, optional
        Relative slow-down and speed-up of ``slow-fast``, in (0, 1) (default
        ``SLOW_FAST_DEPTH``); largest relative deviation of ``drift``, in [0, 1) (default
        ``DRIFT_DEPTH``).
    rng : int or np.random.Generator, optional
        Source of the periods, phases and weights of ``drift`` (required there, unused
        otherwise).

    Returns
    -------
    tempo : np.ndarray [shape=(K, 2)]
        Rows of ``(time_s, bpm)``, validated.

    Examples
    --------
    >>> tempo_curve("ramp", 100.0, 10.0, end_bpm=120.0)
    array([[  0., 100.],
           [ 10., 120.]])
    """
    if not duration_s > 0:
        raise InputError(f"tempo curve duration must be > 0 s, got {duration_s}")
    d = float(duration_s)
    if kind == "constant":
        rows = [(0.0, bpm), (d, bpm)]
    elif kind == "ramp":
        if end_bpm is None:
            raise InputError("a 'ramp' tempo curve needs end_bpm")
        rows = [(0.0, bpm), (d, end_bpm)]
    elif kind == "slow-fast":
        depth = SLOW_FAST_DEPTH if depth is None else depth
        if not 0.0 < depth < 1.0:
            raise InputError(f"slow-fast depth must be in (0, 1), got {depth}")
        slow, fast = bpm * (1.0 - depth), bpm * (1.0 + depth)
        rows = [(0.0, bpm), (d / 6, bpm), (0.4 * d, slow), (0.55 * d, slow), (0.85 * d, fast),
                (d, fast)]
    elif kind == "drift":
        depth = DRIFT_DEPTH if depth is None else depth
        if not 0.0 <= depth < 1.0:
            raise InputError(f"drift depth must be in [0, 1), got {depth}")
        if rng is None:
            raise InputError("a 'drift' tempo curve needs rng (its periods and phases are "
                             "drawn from it)")
        rng = np.random.default_rng(rng)
        periods = rng.uniform(*DRIFT_PERIODS_S, DRIFT_PARTS)
        phases = rng.uniform(0.0, 2 * np.pi, DRIFT_PARTS)
        weights = rng.uniform(0.5, 1.0, DRIFT_PARTS)
        t = np.linspace(0.0, d, int(np.ceil(d / DRIFT_STEP_S)) + 1)
        waves = np.sin(2 * np.pi * t[:, None] / periods + phases) @ (weights / weights.sum())
        rows = np.column_stack([t, bpm * (1.0 + depth * waves)])
    else:
        raise InputError(f"unknown tempo curve kind {kind!r}; known: {', '.join(TEMPO_KINDS)}")
    return validate_tempo(rows, name=f"{kind} tempo curve")


def _knot_phases(tempo, first_beat_s):
    """Beat phase at every knot time, ``phi(first_beat_s) = 0``."""
    t, b = tempo[:, 0], tempo[:, 1]
    seg = np.diff(t) * (b[:-1] + b[1:]) / 120.0  # exact for linear tempo
    phases = np.concatenate([[0.0], np.cumsum(seg)])
    return phases - _phase_unanchored(tempo, phases, np.asarray([first_beat_s]))[0]


def _slope(tempo, i, after):
    """Tempo slope (BPM/s) of the segment starting at knot ``i``; 0 outside the curve."""
    t, b = tempo[:, 0], tempo[:, 1]
    nxt = np.minimum(i + 1, len(t) - 1)
    span = t[nxt] - t[i]
    return np.where((span > 0) & after, (b[nxt] - b[i]) / np.where(span > 0, span, 1.0), 0.0)


def _phase_unanchored(tempo, knot_phases, times):
    t, b = tempo[:, 0], tempo[:, 1]
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
    dt = times - t[i]
    slope = _slope(tempo, i, dt >= 0)
    return knot_phases[i] + (b[i] * dt + 0.5 * slope * dt * dt) / 60.0


def time_to_phase(tempo, times_s, *, first_beat_s=0.0):
    """Beat phase (beats since the first beat) at given times.

    Parameters
    ----------
    tempo : array_like [shape=(K, 2)]
        The tempo curve.
    times_s : array_like [shape=(N,)]
        Times (s).
    first_beat_s : float
        Time of beat 0 (s).

    Returns
    -------
    phase : np.ndarray [shape=(N,)]
        Beat phase, negative before the first beat.
    """
    tempo = validate_tempo(tempo)
    times = np.asarray(times_s, dtype=float)
    return _phase_unanchored(tempo, _knot_phases(tempo, first_beat_s), times)


def phase_to_time(tempo, phases, *, first_beat_s=0.0):
    """Times (s) at which the beat phase reaches given values; inverse of :func:`time_to_phase`.

    Parameters
    ----------
    tempo : array_like [shape=(K, 2)]
        The tempo curve.
    phases : array_like [shape=(N,)]
        Beat phases (beats since the first beat); fractional values give subdivisions.
    first_beat_s : float
        Time of beat 0 (s).

    Returns
    -------
    times : np.ndarray [shape=(N,)]
    """
    tempo = validate_tempo(tempo)
    phases = np.asarray(phases, dtype=float)
    knots = _knot_phases(tempo, first_beat_s)
    t, b = tempo[:, 0], tempo[:, 1]
    i = np.clip(np.searchsorted(knots, phases, side="right") - 1, 0, len(t) - 1)
    dp = (phases - knots[i]) * 60.0  # beat-minutes: b * dt + slope * dt^2 / 2
    slope = _slope(tempo, i, dp >= 0)
    # root of slope/2 dt^2 + b dt - dp = 0 in its cancellation-free form
    disc = np.sqrt(np.maximum(b[i] ** 2 + 2.0 * slope * dp, 0.0))
    dt = 2.0 * dp / (b[i] + disc)
    return t[i] + dt


def beat_times(tempo, *, duration_s, beats_per_bar=4, first_beat_s=0.0):
    """Beats of a tempo curve within ``[0, duration_s)``.

    Parameters
    ----------
    tempo : array_like [shape=(K, 2)]
        The tempo curve.
    duration_s : float
        Length of the music (s).
    beats_per_bar : int
        Beats per bar (4 for salsa, belly dance and rock, 3 for a waltz).
    first_beat_s : float
        Time of beat 0, a downbeat (s), >= 0.

    Returns
    -------
    beats : np.ndarray [shape=(B, 2)]
        Rows of ``(time_s, bar_position)``, bar position 1 .. beats_per_bar.
    """
    if first_beat_s < 0 or first_beat_s >= duration_s:
        raise InputError(f"first beat at {first_beat_s} s must lie in [0, {duration_s}) s")
    if int(beats_per_bar) != beats_per_bar or beats_per_bar < 1:
        raise InputError(f"beats_per_bar must be a positive integer, got {beats_per_bar}")
    last = time_to_phase(tempo, [duration_s], first_beat_s=first_beat_s)[0]
    n = np.arange(int(np.ceil(last)))
    times = phase_to_time(tempo, n, first_beat_s=first_beat_s)
    n, times = n[times < duration_s], times[times < duration_s]
    return np.column_stack([times, n % int(beats_per_bar) + 1.0])
