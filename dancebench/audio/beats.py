"""Beat locations from a pulse train cross-correlated with the onset envelope.

Method (Alonso, David & Richard, ISMIR 2004, extended to a varying tempo)
------------------------------------------------------------------------
1. Phase: an artificial pulse train whose period follows the local tempo curve (the
   beat phase ``phi(t)`` is the integral of ``bpm(t) / 60``) is cross-correlated with
   the onset envelope over the first ``phase_window_s`` seconds, for ``n_phases``
   trial offsets in one period; the best offset places the first beat. A Paper-exact
   constant-period train is the special case of a flat curve.
2. Following: from that beat, each next beat is predicted one local period ahead and
   moved to the strongest onset within ``snap`` (15 %) of a period of the prediction,
   weighted by a Gaussian of width ``snap / 2`` periods around it; where no onset
   there is stronger than ``min_onset`` times the envelope's median at the beats so
   far, the prediction is kept (but predictions past the last supported beat at
   either end of the track are dropped: music has ended or not yet begun). Beats
   before the first one are found the same way backwards. This keeps a
   slowing-then-accelerating track locked, and corrects the drift a slightly wrong
   period would accumulate. The curve sets the period only up to its metrical level:
   of its multiples x1/3, x1/2, x1, x2, x3 the one nearest the median of the last four
   intervals is used, so a stretch where the local tempo estimate slips an octave does
   not make the beats slip with it. Where even that multiple is more than 10 % from
   the median interval (the estimate lags a fast ramp, or the music has just changed
   tempo), both periods are tried and the one meeting the stronger onset is kept.

The metrical level the curve is followed at is chosen in :mod:`dancebench.audio.levels`.

Times are in seconds, envelope frame ``k`` at ``k / frame_rate`` (see
:mod:`dancebench.audio.onsets`); peak positions are refined to a fraction of a frame
by parabolic interpolation.

Offers :func:`track_beats`, :func:`beat_presence`, :func:`local_presence`,
:func:`window_presence` and :func:`beat_tempo_curve`.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d

from dancebench.audio.tempo import parabolic_offset

LEVEL_MULTIPLES = (1 / 3, 1 / 2, 1.0, 2.0, 3.0)
MAX_DISAGREEMENT = 0.1


def _beat_phase(times, curve):
    """Beat phase phi(t) in beats: the integral of the interpolated tempo curve."""
    bpm = np.interp(times, curve[:, 0], curve[:, 1])
    steps = np.diff(times, prepend=times[0]) * bpm / 60.0
    return np.cumsum(steps)


def _first_beat(envelope, frame_rate, curve, *, n_phases, until_s, reach_s=0.03):
    """First pulse of the best-correlating pulse train over the opening ``until_s``."""
    times = np.arange(len(envelope)) / frame_rate
    phase = _beat_phase(times, curve)
    end = min(max(until_s, 2 * 60.0 / curve[:, 1].min()), times[-1])
    reach = max(1, int(round(reach_s * frame_rate)))
    peaks = maximum_filter1d(envelope, 2 * reach + 1)
    beat_numbers = np.arange(np.interp(end, times, phase) + 1)
    best, best_score = 0.0, -np.inf
    for offset in np.arange(n_phases) / n_phases:
        pulses = np.interp(beat_numbers + offset, phase, times, right=np.inf)
        pulses = pulses[pulses <= end]
        score = peaks[np.round(pulses * frame_rate).astype(int)].sum()
        if score > best_score:
            best, best_score = pulses[0], score
    return best


def beat_presence(envelope, frame_rate, beats, *, reach_s=0.03):
    """How reliably beats land on onsets.

    The ratio of the 5th to the 90th percentile of the strongest onset within
    ``reach_s`` of each beat: near 1 when every beat meets an onset of similar strength,
    near 0 when some beats (e.g. the off-beats of a train at twice the tempo) meet none.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds.
    reach_s : float
        Half-width of the neighbourhood searched around each beat, in seconds.

    Returns
    -------
    presence : float
        In [0, 1]; 0 for fewer than two beats.
    """
    return _presence(_onsets_at(envelope, frame_rate, beats, reach_s=reach_s))


def local_presence(envelope, frame_rate, beats, window_s, *, reach_s=0.03):
    """How reliably beats land on onsets, passage by passage: the median window presence.

    The beats are cut into consecutive windows of ``window_s`` from the first, and
    :func:`beat_presence` is taken within each window holding two or more; the median
    over the windows is returned. Over a whole track the 5th percentile of the beats'
    onsets falls into its quietest passage (a break, a fade, a soft bar played with
    expression) and fails beats that are sounded in every other passage; within a
    window a beat train at twice the tempo still finds silence on its off-beats.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds, increasing.
    window_s : float
        Length of each window, in seconds.
    reach_s : float
        Half-width of the neighbourhood searched around each beat, in seconds.

    Returns
    -------
    presence : float
        In [0, 1]; 0 for fewer than two beats.
    """
    beats = np.asarray(beats, dtype=float)
    if len(beats) < 2:
        return 0.0
    values = _onsets_at(envelope, frame_rate, beats, reach_s=reach_s)
    windows = np.floor((beats - beats[0]) / window_s).astype(int)
    counts = np.bincount(windows)
    each = [_presence(values[windows == w]) for w in np.flatnonzero(counts >= 2)]
    return float(np.median(each)) if each else _presence(values)


def _onset_peaks(envelope, frame_rate, *, reach_s=0.03):
    """The envelope's running maximum over ``reach_s`` either side of each frame (K,)."""
    reach = max(1, int(round(reach_s * frame_rate)))
    return maximum_filter1d(envelope, 2 * reach + 1)


def _onsets_at(envelope, frame_rate, beats, *, reach_s=0.03, peaks=None):
    """Strongest onset within ``reach_s`` of each beat (B,) (``peaks`` precomputed)."""
    peaks = _onset_peaks(envelope, frame_rate, reach_s=reach_s) if peaks is None else peaks
    return peaks[np.clip(np.round(np.asarray(beats) * frame_rate).astype(int), 0,
                         len(envelope) - 1)]


def _presence(values):
    """Ratio of the 5th to the 90th percentile of beat onsets; 0 for fewer than two."""
    if len(values) < 2:
        return 0.0
    ranked = np.sort(values)
    low, top = np.interp([0.05, 0.9], np.linspace(0.0, 1.0, len(ranked)), ranked)
    return float(low / top) if top > 0 else 0.0


def _snap(envelope, frame_rate, predicted, period, snap):
    """Strongest weighted onset near a prediction: (time_s, onset strength) or None."""
    centre = predicted * frame_rate
    reach = snap * period * frame_rate
    low, high = int(np.ceil(centre - reach)), int(np.floor(centre + reach))
    low, high = max(low, 0), min(high, len(envelope) - 1)
    if high < low:
        return None
    frames = np.arange(low, high + 1)
    weight = np.exp(-0.5 * ((frames - centre) / (reach / 2)) ** 2)
    k = frames[int(np.argmax(envelope[frames] * weight))]
    return (k + parabolic_offset(envelope, k)) / frame_rate, float(envelope[k])


def _follow(envelope, frame_rate, curve, start, direction, *, snap, min_onset):
    """Beats from ``start`` onwards (direction +1) or backwards (-1), start excluded."""
    duration = (len(envelope) - 1) / frame_rate
    beats, strengths = [], [float(np.interp(start * frame_rate, np.arange(len(envelope)),
                                            envelope))]
    supported = 0
    t = start
    recent = [60.0 / float(np.interp(t, curve[:, 0], curve[:, 1]))]
    while True:
        period = 60.0 / float(np.interp(t, curve[:, 0], curve[:, 1]))
        own = float(np.median(recent[-4:]))
        period *= min(LEVEL_MULTIPLES, key=lambda m: abs(np.log(m * period / own)))
        if not -snap * period <= t + direction * period <= duration + snap * period:
            break
        found = _snap(envelope, frame_rate, t + direction * period, period, snap)
        if abs(np.log(period / own)) > np.log1p(MAX_DISAGREEMENT):
            alternative = _snap(envelope, frame_rate, t + direction * own, own, snap)
            if alternative is not None and (found is None or alternative[1] > found[1]):
                period, found = own, alternative
        predicted = t + direction * period
        if found is not None and found[1] >= min_onset * np.median(strengths):
            t = found[0]
            strengths.append(found[1])
            supported = len(beats) + 1
        else:
            t = predicted
        if not 0.0 <= t <= duration:
            break
        recent.append(abs(t - (beats[-1] if beats else start)))
        beats.append(t)
    return beats[:supported]


def track_beats(envelope, frame_rate, curve, *, phase_window_s=8.0, n_phases=64, snap=0.15,
                min_onset=0.3):
    """Beat times following a local tempo curve.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    curve : np.ndarray [shape=(W, 2)]
        Local tempo rows ``(time_s, bpm)`` (see :func:`~dancebench.audio.tempo.tempo_curves`);
        held constant before the first and after the last row.
    phase_window_s : float
        Length of the opening stretch over which the pulse-train phase is chosen.
    n_phases : int
        Trial offsets per period for the pulse train.
    snap : float
        Largest correction of a predicted beat, as a fraction of the period.
    min_onset : float
        An onset weaker than this fraction of the median beat onset is not snapped to.

    Returns
    -------
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds, increasing.
    """
    first = _first_beat(envelope, frame_rate, curve, n_phases=n_phases,
                        until_s=phase_window_s)
    anchor = _snap(envelope, frame_rate, first, 60.0 / curve[0, 1], snap)
    first = first if anchor is None else anchor[0]
    options = {"snap": snap, "min_onset": min_onset}
    before = _follow(envelope, frame_rate, curve, first, -1, **options)
    after = _follow(envelope, frame_rate, curve, first, +1, **options)
    return np.array(before[::-1] + [first] + after)


def window_presence(envelope, frame_rate, curve, half_width_s, *, n_phases=32):
    """Presence of the best-phase pulse train at each row's tempo within its window.

    Around each centre ``t`` of ``curve``, pulses one period apart over
    ``[t - half_width_s, t + half_width_s]`` at the phase (of ``n_phases`` trials) meeting
    the most onset; :func:`beat_presence` of the onsets they meet.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    curve : np.ndarray [shape=(W, 2)]
        Rows ``(time_s, bpm)``: window centres and the tempo tested there.
    half_width_s : float
        Half the span of each window, in seconds.
    n_phases : int
        Trial phases per period.

    Returns
    -------
    presence : np.ndarray [shape=(W,)]
        In [0, 1]; 0 where the window holds fewer than two periods.
    """
    end = (len(envelope) - 1) / frame_rate
    peaks = _onset_peaks(envelope, frame_rate)
    out = np.zeros(len(curve))
    for w, (centre, bpm) in enumerate(curve):
        period = 60.0 / bpm
        start = max(centre - half_width_s, 0.0)
        count = int((min(centre + half_width_s, end) - start) / period)
        if count < 2:
            continue
        pulses = start + period * (np.arange(n_phases)[:, None] / n_phases
                                   + np.arange(count)[None, :])
        values = _onsets_at(envelope, frame_rate, pulses, peaks=peaks)
        out[w] = _presence(values[np.argmax(values.sum(axis=1))])
    return out


def beat_tempo_curve(beats, *, span=3):
    """Local tempo from the beats themselves: the median inter-beat interval.

    Parameters
    ----------
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds, increasing, ``B >= 2``.
    span : int
        Number of consecutive intervals whose median gives each value (odd).

    Returns
    -------
    curve : np.ndarray [shape=(B - 1, 2)]
        Rows ``(time_s, bpm)`` at the midpoints between consecutive beats.

    Examples
    --------
    Beats half a second apart are 120 BPM, dated between the beats:

    >>> import numpy as np
    >>> beat_tempo_curve(np.array([0.0, 0.5, 1.0, 1.5]))
    array([[  0.25, 120.  ],
           [  0.75, 120.  ],
           [  1.25, 120.  ]])
    """
    intervals = np.diff(beats)
    padded = np.pad(intervals, span // 2, mode="edge")
    median = np.median(np.lib.stride_tricks.sliding_window_view(padded, span), axis=1)
    return np.column_stack([(beats[1:] + beats[:-1]) / 2, 60.0 / median])
