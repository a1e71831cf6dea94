"""The metrical level of the beat, chosen per stretch of music from the onsets alone.

Method (the octave remedy of :mod:`dancebench.audio.tempo`, after Alonso, David &
Richard, ISMIR 2004)
----------------------------------------------------------------------------------------
The level is chosen per stretch of music, not once per track (:func:`choose_level`).
First the stretches: in every window the levels whose comb score is within
``octave_ratio`` (0.65) of the best compete (the best among the levels whose comb
averages at least two harmonics: a slow level with one harmonic in the window scores a
single autocorrelation lag, which a bar of repetitive music makes higher than any mean
over beats; see :func:`_rated`), and the fastest whose best-phase pulse train
meets an onset nearly every time (:func:`beat_presence` at least ``min_presence``, 0.18)
wins. The ratio is loose because a fast level's comb averages lags a slower level's
comb skips (its odd harmonics), which a room's reverberation and expressive timing
blur more than the bar-length lags; the presence test, not the comb, then decides;
a level path agreeing with the most window winners, less 1.5 s of windows per
change, cuts the track, a stretch whose windows are unsure of its level (mean comb below
0.4 or passing on fewer than half its windows) is merged into its neighbour, and each
cut is moved to the window of least comb score near it (a window straddling a change of
music fits neither tempo). Then each stretch is tracked on its own (its phase found
afresh; the tempo rows of windows reaching over its ends left out) at the fastest level
whose mean comb is within ``octave_ratio`` of the best and whose beats pass the presence
test in their median window (:func:`dancebench.audio.beats.local_presence`: over a whole
stretch the quietest passage would decide). Neighbouring stretches at the same level,
or an octave apart on an unchanged path (one piece heard at two levels), are merged
and tracked again, so a track of one tempo is tracked whole, as by a global level
choice. The level is chosen from the onsets
alone: how often the chords change (1 to 8 beats, or irregularly, in real music) does
not tell the beat from its subdivisions or its grouping, and no bar length is assumed.

Beats along a chosen level are tracked by :func:`dancebench.audio.beats.track_beats`.
Offers :func:`choose_level`.
"""

from __future__ import annotations

import numpy as np

from dancebench.audio.beats import MAX_DISAGREEMENT, local_presence, track_beats, window_presence
from dancebench.audio.tempo import MIN_PATH_HARMONICS

MIN_STRETCH_COMB = 0.4
MIN_STRETCH_PASS = 0.5


def _rated(combs, harmonics):
    """Comb scores a level's rivals are measured against: -inf for a lone-lag comb.

    A comb of one harmonic (a slow level whose second beat falls outside the window)
    is a single autocorrelation lag, which outscores a mean over several (a bar of
    repetitive music correlates better than its beats). Such a level still competes,
    but sets the bar, and wins as best, only where no level averages
    ``MIN_PATH_HARMONICS`` harmonics. ``combs`` and ``harmonics`` are (L, W) or (L,).
    """
    several = harmonics >= MIN_PATH_HARMONICS
    several = several | ~several.any(axis=0, keepdims=True)
    return np.where(several, combs, -np.inf)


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


def choose_level(envelope, frame_rate, candidates, *, octave_ratio=0.65,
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
        ``{multiple: (curve, comb, harmonics)}`` from
        :func:`dancebench.audio.tempo.tempo_curves` (curves on the same window centres,
        ``comb`` and its number of harmonics per window).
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
    harmonics = np.stack([candidates[m][2] for m in multiples])
    centres = curves[0, :, 0]
    choice, passed = _window_votes(envelope, frame_rate, curves, combs, harmonics,
                                   octave_ratio=octave_ratio, min_presence=min_presence,
                                   window_s=window_s)
    hop_s = float(np.median(np.diff(centres))) if len(centres) > 1 else 1.0
    path = _confident_stretches(_level_path(choice, len(multiples), switch_s / hop_s),
                                combs, passed)
    cuts = np.flatnonzero(np.diff(path)) + 1
    times = _change_times(centres, combs.max(axis=0), cuts, window_s / 2 / hop_s)
    stretches = _settled_stretches(envelope, frame_rate, multiples, curves, combs, harmonics,
                                   times, octave_ratio=octave_ratio,
                                   min_presence=min_presence, window_s=window_s, **options)
    levels = np.array([level for level, _ in stretches])
    curve = curves[levels[np.searchsorted(times, centres, side="right")],
                   np.arange(len(centres))]
    return curve, _joined_beats(stretches, curves)


def _window_votes(envelope, frame_rate, curves, combs, harmonics, *, octave_ratio,
                  min_presence, window_s):
    """Each window's level (the fastest competing level sounded there, else the best).

    Returns the chosen level index per window (W,) and whether each level passed both
    tests in each window (L, W).
    """
    rated = _rated(combs, harmonics)
    competing = combs >= octave_ratio * rated.max(axis=0)
    passed = np.zeros_like(competing)
    for i in np.flatnonzero(competing.any(axis=1)):
        passed[i] = competing[i] & (window_presence(envelope, frame_rate, curves[i],
                                                     window_s / 2) >= min_presence)
    choice = np.where(passed.any(axis=0), np.argmax(passed, axis=0), np.argmax(rated, axis=0))
    return choice, passed


def _settled_stretches(envelope, frame_rate, multiples, curves, combs, harmonics, times,
                       **options):
    """Level and beats of each stretch between the change ``times`` (edited in place).

    A change between two stretches of one piece heard at two levels
    (:func:`_same_music`) is dropped and the stretches are settled again, until every
    remaining change is a change of music.
    """
    centres = curves[0, :, 0]
    while True:
        edges = [0.0, *times, len(envelope) / frame_rate]
        stretches = [_stretch_level(envelope, frame_rate, curves, combs, harmonics, start_s,
                                    end_s, **options)
                     for start_s, end_s in zip(edges[:-1], edges[1:], strict=True)]
        paths = []
        for (level, _), a, b in zip(stretches, edges[:-1], edges[1:], strict=True):
            inside = (centres >= a) & (centres < b)
            bpm = curves[level, inside, 1] if inside.any() else curves[level, :, 1]
            paths.append(np.median(bpm) / multiples[level])
        same = [i for i in range(len(times))
                if _same_music(multiples[stretches[i][0]], multiples[stretches[i + 1][0]],
                               paths[i] / paths[i + 1])]
        if not same:
            return stretches
        del times[same[0]]


def _joined_beats(stretches, curves):
    """The stretches' beats in one increasing train (none within half a beat of the last)."""
    beats = []
    for level, found in stretches:
        if beats and len(found):
            period = 60.0 / float(np.interp(found[0], *curves[level].T))
            found = found[found > beats[-1] + 0.5 * period]
        beats += list(found)
    return np.array(beats)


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


def _stretch_level(envelope, frame_rate, curves, combs, harmonics, start_s, end_s, *,
                   octave_ratio, min_presence, window_s, **options):
    """Level (index into ``curves``) and beats of the stretch ``[start_s, end_s)``.

    The fastest level whose mean comb score over the stretch is within ``octave_ratio``
    of the best and whose beats, tracked on the stretch alone, have a presence of at
    least ``min_presence`` in the median window of ``window_s`` (:func:`local_presence`,
    the scale of the window test); else the best scoring level.
    """
    clear_s = window_s / 2
    centres = curves[0, :, 0]
    inside = (centres >= start_s) & (centres < end_s)
    clear = inside & (centres >= start_s + clear_s * (start_s > 0)) & \
        (centres < end_s - clear_s * (end_s < len(envelope) / frame_rate))
    inside = clear if clear.any() else inside if inside.any() else np.ones_like(inside)
    means = combs[:, inside].mean(axis=1)
    rated = _rated(means, np.median(harmonics[:, inside], axis=1))
    best = int(np.argmax(rated))
    competing = means >= octave_ratio * rated[best]

    def tracked(level):
        """The stretch's beats at a level."""
        return _segment_beats(envelope, frame_rate, curves[level], start_s, end_s,
                              clear_s=clear_s, **options)

    for level in np.flatnonzero(competing):
        beats = tracked(level)
        if local_presence(envelope, frame_rate, beats, window_s) >= min_presence:
            return int(level), beats
    return best, tracked(best)
