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
3. Level (the octave remedy of :mod:`dancebench.audio.tempo`), chosen per stretch of
   music, not once per track (:func:`choose_level`). First the stretches: in every
   window the levels whose comb score is within ``octave_ratio`` (0.75) of the best
   compete and the fastest whose best-phase pulse train meets an onset nearly every time
   (:func:`beat_presence` at least ``min_presence``, 0.18) wins; a level path agreeing
   with the most window winners, less 1.5 s of windows per change, cuts the track, a
   stretch whose windows are unsure of its level (mean comb below 0.4 or passing on
   fewer than half its windows) is merged into its neighbour, and each cut is moved to
   the window of least comb score near it (a window straddling a change of music fits
   neither tempo). Then each stretch is tracked on its own (its phase found afresh; the
   tempo rows of windows reaching over its ends left out) at the fastest level whose
   mean comb is within ``octave_ratio`` of the best and whose beats pass the presence
   test. Neighbouring stretches at the same level, or an octave apart on an unchanged
   path (one piece heard at two levels), are merged and tracked again, so a track of
   one tempo is tracked whole, as by a global level choice. The level is chosen from
   the onsets alone: how often the chords change (1 to 8 beats, or irregularly, in
   real music) does not tell the beat from its subdivisions or its grouping, and no
   bar length is assumed.

Times are in seconds, envelope frame ``k`` at ``k / frame_rate`` (see
:mod:`dancebench.audio.onsets`); peak positions are refined to a fraction of a frame
by parabolic interpolation.

Offers :func:`track_beats`, :func:`beat_presence`, :func:`choose_level`,
:func:`beat_tempo_curve` and :func:`librosa_beats`.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d

from dancebench.audio.tempo import parabolic_offset

LEVEL_MULTIPLES = (1 / 3, 1 / 2, 1.0, 2.0, 3.0)
MAX_DISAGREEMENT = 0.1
MIN_STRETCH_COMB = 0.4
MIN_STRETCH_PASS = 0.5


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


def _level_path(choice, n_levels, switch_cost):
    """Level index per window agreeing most with ``choice`` (W,), less ``switch_cost`` a switch."""
    levels = np.arange(n_levels)
    total = (levels == choice[0]).astype(float)
    back = np.zeros((len(choice), n_levels), dtype=int)
    for w in range(1, len(choice)):
        stay, best = total, int(np.argmax(total))
        switch = total[best] - switch_cost
        back[w] = np.where(stay >= switch, levels, best)
        total = np.maximum(stay, switch) + (levels == choice[w])
    path = np.empty(len(choice), dtype=int)
    path[-1] = int(np.argmax(total))
    for w in range(len(choice) - 1, 0, -1):
        path[w - 1] = back[w, path[w]]
    return path


def _confident_stretches(path, combs, passed):
    """Merge each stretch of one level whose windows are unsure of it into its neighbour.

    A stretch keeps its level when its mean comb score is at least ``MIN_STRETCH_COMB``
    and its level passes the presence test on ``MIN_STRETCH_PASS`` of its windows.
    """
    path = path.copy()
    while True:
        cuts = np.flatnonzero(np.diff(path)) + 1
        if not len(cuts):
            return path
        edges = [0, *cuts, len(path)]
        runs = [(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        sure = [combs[path[a], a:b].mean() >= MIN_STRETCH_COMB
                and passed[path[a], a:b].mean() >= MIN_STRETCH_PASS for a, b in runs]
        if all(sure):
            return path
        weakest = min((i for i in range(len(runs)) if not sure[i]),
                      key=lambda i: combs[path[runs[i][0]], slice(*runs[i])].mean())
        a, b = runs[weakest]
        path[a:b] = path[a - 1] if a > 0 else path[b]


def _change_times(centres, best, cuts, reach):
    """Time of each change of level: the window of least comb score near each cut.

    A window straddling a change of music fits neither tempo, so its best comb score
    dips; the dip is searched within ``reach`` windows of the cut (and between cuts).
    """
    reach = max(1, int(round(reach)))
    bounds = [0, *cuts, len(centres)]
    times = []
    for i, cut in enumerate(cuts):
        low, high = max(cut - reach, bounds[i] + 1), min(cut + reach + 1, bounds[i + 2])
        times.append(float(centres[low + int(np.argmin(best[low:high]))]))
    return times


def _segment_beats(envelope, frame_rate, curve, start_s, end_s, *, clear_s, **options):
    """Beats tracked on the stretch ``[start_s, end_s)`` of the envelope alone, in seconds.

    The tempo rows of windows reaching over either end (within ``clear_s``, they hear
    the neighbouring music too) are left out unless no other row is inside.
    """
    low = int(round(start_s * frame_rate))
    high = min(int(round(end_s * frame_rate)), len(envelope))
    inside = (curve[:, 0] >= start_s) & (curve[:, 0] < end_s)
    clear = inside & (curve[:, 0] >= start_s + clear_s * (low > 0)) & \
        (curve[:, 0] < end_s - clear_s * (high < len(envelope)))
    inside = clear if clear.any() else inside
    rows = curve[inside] if inside.any() else curve[[np.argmin(np.abs(curve[:, 0] - start_s))]]
    local = np.column_stack([rows[:, 0] - low / frame_rate, rows[:, 1]])
    if high - low < 2 * frame_rate * 60.0 / rows[:, 1].min():
        return np.zeros(0)
    return track_beats(envelope[low:high], frame_rate, local, **options) + low / frame_rate


def choose_level(envelope, frame_rate, candidates, *, octave_ratio=0.75,
                 min_presence=0.18, window_s=3.0, switch_s=1.5, **options):
    """The metrical level of the beat, window by window, among octave multiples of a path.

    In each window (of ``window_s`` around each row of the curves) the levels whose comb
    score is within ``octave_ratio`` of the window's best compete, and the fastest whose
    beats (tracked along its whole curve) meet an onset nearly every time in that window
    (:func:`beat_presence` of the window's beats at least ``min_presence``) wins, else the
    best scoring one. The level path agreeing with the most window winners, less
    ``switch_s / hop`` windows per change of level, splits the track into stretches of
    one level (a change lasts at least ``switch_s``; a track of one tempo keeps one
    level). With one stretch the beats are those already tracked; with several (music
    changing from one piece to another) each stretch is tracked on its own, its phase
    found afresh, so the level follows the music: salsa in its beats, then a maqsum in
    its own.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    candidates : dict
        ``{multiple: (curve, comb)}`` from :func:`dancebench.audio.tempo.tempo_curves`
        (curves on the same window centres, ``comb`` per window).
    octave_ratio : float
        A level competes in a window if its comb score reaches this fraction of the best ...
    min_presence : float
        ... and its beats in the window have a :func:`beat_presence` of at least this.
    window_s : float
        Span around each window centre whose beats are tested, in seconds.
    switch_s : float
        Cost of a change of level, in seconds of windows.
    **options
        Keyword options of :func:`track_beats`.

    Returns
    -------
    curve : np.ndarray [shape=(W, 2)]
        The local tempo ``(time_s, bpm)`` at the chosen level of each window.
    beats : np.ndarray [shape=(B,)]
        Beats tracked at those levels, in seconds, increasing.
    """
    multiples = sorted(candidates, reverse=True)
    curves = np.stack([candidates[m][0] for m in multiples])
    combs = np.stack([candidates[m][1] for m in multiples])
    centres = curves[0, :, 0]
    competing = combs >= octave_ratio * combs.max(axis=0)
    choice = np.argmax(combs, axis=0)
    passed = np.zeros_like(competing)
    for i in np.flatnonzero(competing.any(axis=1)):
        passed[i] = competing[i] & (_window_presence(envelope, frame_rate, curves[i],
                                                     window_s / 2) >= min_presence)
    first_passed = np.argmax(passed, axis=0)
    choice = np.where(passed.any(axis=0), first_passed, choice)
    hop_s = float(np.median(np.diff(centres))) if len(centres) > 1 else 1.0
    path = _confident_stretches(_level_path(choice, len(multiples), switch_s / hop_s),
                                combs, passed)
    cuts = np.flatnonzero(np.diff(path)) + 1
    times = _change_times(centres, combs.max(axis=0), cuts, window_s / 2 / hop_s)
    while True:
        edges = [0.0, *times, len(envelope) / frame_rate]
        stretches = [_stretch_level(envelope, frame_rate, curves, combs, start_s, end_s,
                                    octave_ratio=octave_ratio, min_presence=min_presence,
                                    clear_s=window_s / 2, **options)
                     for start_s, end_s in zip(edges[:-1], edges[1:], strict=True)]
        paths = [np.median(curves[level, (centres >= a) & (centres < b), 1]
                           if np.any((centres >= a) & (centres < b)) else curves[level, :, 1])
                 / multiples[level] for (level, _), a, b in zip(stretches, edges[:-1], edges[1:],
                                                               strict=True)]
        same = [i for i in range(len(times))
                if _same_music(multiples[stretches[i][0]], multiples[stretches[i + 1][0]],
                               paths[i] / paths[i + 1])]
        if not same:
            break
        del times[same[0]]
    levels = np.array([level for level, _ in stretches])
    curve = curves[levels[np.searchsorted(times, centres, side="right")],
                   np.arange(len(centres))]
    beats = []
    for (_, found), level in zip(stretches, levels, strict=True):
        if beats and len(found):
            period = 60.0 / float(np.interp(found[0], *curves[level].T))
            found = found[found > beats[-1] + 0.5 * period]
        beats += list(found)
    return curve, np.array(beats)


def _same_music(level_a, level_b, path_ratio):
    """Whether two neighbouring stretches are one piece split by an octave doubt.

    The same level, or levels an octave apart (x2, x3, x4) on a tempo path that did not
    change (within ``MAX_DISAGREEMENT / 2``): one tempo heard at two metrical levels.
    A real change of music moves the path or the level by another ratio (salsa at 185 BPM
    then a maqsum at 134, x4/3).
    """
    ratio = max(level_a / level_b, level_b / level_a)
    octave = any(abs(ratio - k) < 1e-6 for k in (1, 2, 3, 4))
    return ratio < 1 + 1e-6 or (octave and abs(np.log(path_ratio)) < np.log1p(
        MAX_DISAGREEMENT / 2))


def _stretch_level(envelope, frame_rate, curves, combs, start_s, end_s, *, octave_ratio,
                   min_presence, clear_s, **options):
    """Level (index into ``curves``) and beats of the stretch ``[start_s, end_s)``.

    The fastest level whose mean comb score over the stretch is within ``octave_ratio``
    of the best and whose beats, tracked on the stretch alone, have a presence of at
    least ``min_presence``; else the best scoring level.
    """
    centres = curves[0, :, 0]
    inside = (centres >= start_s) & (centres < end_s)
    clear = inside & (centres >= start_s + clear_s * (start_s > 0)) & \
        (centres < end_s - clear_s * (end_s < len(envelope) / frame_rate))
    inside = clear if clear.any() else inside if inside.any() else np.ones_like(inside)
    means = combs[:, inside].mean(axis=1)
    best = int(np.argmax(means))
    competing = means >= octave_ratio * means[best]

    def tracked(level):
        """The stretch's beats at a level."""
        return _segment_beats(envelope, frame_rate, curves[level], start_s, end_s,
                              clear_s=clear_s, **options)

    for level in np.flatnonzero(competing):
        beats = tracked(level)
        if beat_presence(envelope, frame_rate, beats) >= min_presence:
            return int(level), beats
    return best, tracked(best)


def _window_presence(envelope, frame_rate, curve, half_width_s, *, n_phases=32):
    """Presence of the best-phase pulse train at each row's tempo within its window (W,).

    Around each centre ``t`` of ``curve`` (rows ``(time_s, bpm)``), pulses one period
    apart over ``[t - half_width_s, t + half_width_s]`` at the phase meeting the most
    onset; :func:`beat_presence` of the onsets they meet.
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
    """
    intervals = np.diff(beats)
    padded = np.pad(intervals, span // 2, mode="edge")
    median = np.median(np.lib.stride_tricks.sliding_window_view(padded, span), axis=1)
    return np.column_stack([(beats[1:] + beats[:-1]) / 2, 60.0 / median])


def librosa_beats(samples, sr, *, hop_length=128, start_bpm=130.0, tightness=100.0):
    """Beats and tempo from ``librosa.beat.beat_track``, for the side-by-side table.

    Tuned for the 60-200 BPM range: a 128-sample hop at 16 kHz (the same 8 ms as the
    spectral flux) and a tempo prior centred at 130 BPM (librosa's default 120 BPM
    prior with a 512-sample hop halves a 185 BPM track).

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono audio.
    sr : int
        Sample rate in Hz.
    hop_length : int
        Onset-envelope hop in samples.
    start_bpm : float
        Centre of librosa's tempo prior in BPM.
    tightness : float
        librosa's penalty on beats that stray from the tempo.

    Returns
    -------
    beats : np.ndarray [shape=(B,)]
        Beat times in seconds.
    bpm : float or None
        librosa's tempo estimate, ``None`` when it finds no beat.
    seconds : float
        Wall-clock time of the call.
    """
    import time

    import librosa

    began = time.perf_counter()
    tempo, frames = librosa.beat.beat_track(y=np.asarray(samples, dtype=np.float32), sr=sr,
                                            hop_length=hop_length, start_bpm=start_bpm,
                                            tightness=tightness, units="frames")
    seconds = time.perf_counter() - began
    bpm = float(np.atleast_1d(tempo)[0])
    times = librosa.frames_to_time(frames, sr=sr, hop_length=hop_length)
    return times, (bpm if bpm > 0 and len(times) else None), seconds
