"""Tempo by autocorrelation of the onset envelope (Alonso, David & Richard, ISMIR 2004).

Method
------
The periodicity of the onset envelope ``e`` (see :mod:`dancebench.audio.onsets`) is its
autocorrelation ``r(lag)``: mean removed, unbiased (divided by the overlap ``K - lag``)
and normalised so that ``r(0) = 1``. A tempo of ``b`` BPM is a beat period of
``lag(b) = 60 * frame_rate / b`` frames; it scores

    S(b) = mean over h = 1..H of r(h * lag(b))      (a comb of H harmonics, H = 4),

sampled by linear interpolation on a log-spaced grid from ``bpm_min`` to ``bpm_max``
(``TEMPO_RANGE_BPM`` by default) in steps of ``step`` (0.5 %).

The tempo range
---------------
``TEMPO_RANGE_BPM`` (50-240 BPM) is a setting taken from the field's trackers, not from
any world this benchmark simulates: it lies between the ranges of madmom's DBN beat
tracker (55-215 BPM, Boeck et al. 2014), essentia's RhythmExtractor2013 (40-208 BPM)
and librosa, whose tempo estimator searches up to 320 BPM under a log-normal prior
(Ellis 2007); it reaches past 200 BPM, where fast dance music is still played.
A wider range admits more octave alternatives; the decision record on the tempo range
measures what that costs and buys.

Octave errors and their remedy
------------------------------
An autocorrelation peaks at every multiple of the beat period, so a pulse at ``b`` also
scores high at ``b/2`` and ``b/3`` (the comb makes those scores nearly equal), and
``2b`` or ``3b`` score high too when the subdivisions are played (eighth-note hi-hats,
the three eighths of a compound beat). A dotted rhythm, or a compound beat heard in
twos, makes ``3b/2`` and ``2b/3`` periodic as well. Periodicity alone cannot settle the
metrical level. This module therefore returns the best tempo path *with its
multiples*, the duple and triple relations and the dotted ones (x1/4, x1/3, x1/2,
x2/3, x1, x3/2, x2, x3, x4, those in range), and their comb scores; the level is
settled by :func:`dancebench.audio.levels.choose_level` with a second test, that the
beat is *sounded*: beats tracked at the true level meet an onset nearly every time,
beats at 2x, 3x or 3/2x the tempo find silence on some pulses between the beats. The
fastest level passing both tests wins, stretch by stretch of music. Music that sounds
every subdivision as evenly as its beats passes both at the faster level too (it is
then counted in its subdivisions); music whose beats are not all sounded can fail the
second at its own tempo (it is then counted at half of it). The decision record
``docs/decisions/0003-beat-tracking-on-the-music-family.md`` measures both.

Local tempo
-----------
Sliding windows of ``window_s`` (3 s: short enough not to smear a tempo ramp of 10 %
per second, long enough for three beats at 60 BPM) every ``hop_s`` (0.25 s) are scored
the same way (the comb keeps only harmonics inside half the window). The tempo path
through the windows maximises the summed score minus ``smoothness`` (50) times the
squared jump in octaves between neighbours; a change faster than ``max_change``
(20 % per second) costs a flat ``switch_cost`` (3, the score of several windows), so a
cut from one piece to another is followed but an octave slip is not worth it (dynamic
programming over the tempo range widened by ``margin``, 1.25, so that a track
sped up by a quarter is still followed). A single autocorrelation lag outscores a
comb's mean over several, so a free path can lock to a slow tempo whose window holds
one harmonic only, none of whose multiples need be the beat (2/5 of it, say). A second
path is therefore run on the tempi with at least ``MIN_PATH_HARMONICS`` (2) harmonics
in the window, and the path whose best multiple has the higher mean comb score is kept.
A multiple is offered where it stays on the grid, if that is at least ``MIN_INSIDE`` (a
quarter) of the track: a track that changes from one piece to another may need x2 in
one piece only, where x2 of the other would leave the grid.
The curve is reported at the window centres. :func:`global_tempo` gives the
whole-track comb peak nearest a tempo (the median of the final local tempo).

Whether there is a beat at all is :func:`dancebench.audio.pulse.pulse_evidence`.

Offers :func:`tempo_grid`, :func:`periodicity`, :func:`global_tempo`,
:func:`tempo_curves` and :func:`parabolic_offset`.

References
----------
S. Boeck, F. Krebs and G. Widmer, "A multi-model approach to beat tracking considering
heterogeneous music styles", ISMIR 2014.
D. P. W. Ellis, "Beat tracking by dynamic programming", Journal of New Music Research
36(1), 2007.
"""

from __future__ import annotations

import numpy as np

from dancebench.errors import InputError

N_HARMONICS = 4
MIN_PATH_HARMONICS = 2
MIN_INSIDE = 0.25
OCTAVE_MULTIPLES = (1 / 4, 1 / 3, 1 / 2, 2 / 3, 1.0, 3 / 2, 2.0, 3.0, 4.0)
#: Default tempo range in BPM (the module docstring says where it comes from).
TEMPO_RANGE_BPM = (50.0, 240.0)


def tempo_grid(bpm_min=TEMPO_RANGE_BPM[0], bpm_max=TEMPO_RANGE_BPM[1], *, step=0.005):
    """Log-spaced candidate tempi.

    Parameters
    ----------
    bpm_min, bpm_max : float
        Tempo range in beats per minute, ``0 < bpm_min < bpm_max``.
    step : float
        Relative step between neighbouring candidates.

    Returns
    -------
    bpm : np.ndarray [shape=(G,)]
        Candidate tempi, increasing, from ``bpm_min`` to ``bpm_max``.

    Examples
    --------
    A log-spaced grid, one step of 0.5 % apart:

    >>> grid = tempo_grid(60.0, 200.0)
    >>> float(grid[0]), round(float(grid[1] / grid[0]), 3)
    (60.0, 1.005)
    """
    if not 0 < bpm_min < bpm_max:
        raise InputError(f"tempo range must satisfy 0 < bpm_min < bpm_max, got "
                         f"[{bpm_min}, {bpm_max}] BPM")
    count = int(np.ceil(np.log(bpm_max / bpm_min) / np.log1p(step))) + 1
    return np.geomspace(bpm_min, bpm_max, count)


def _autocorrelation(frames, max_lag):
    """Unbiased normalised autocorrelation of each row, lags 0..max_lag-1."""
    frames = frames - frames.mean(axis=-1, keepdims=True)
    length = frames.shape[-1]
    n_fft = 1 << int(np.ceil(np.log2(2 * length)))
    spectrum = np.fft.rfft(frames, n_fft, axis=-1)
    r = np.fft.irfft(spectrum * np.conj(spectrum), n_fft, axis=-1)[..., :max_lag]
    r = r / (length - np.arange(max_lag))
    zero = r[..., :1]
    return np.divide(r, zero, out=np.zeros_like(r), where=zero > 0)


def periodicity(envelope, frame_rate, bpm, *, max_lag_s=None):
    """Comb score ``S(b)`` of each candidate tempo for one envelope or a batch.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,) or (W, K)]
        Onset envelope(s) at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    bpm : np.ndarray [shape=(G,)]
        Candidate tempi (see :func:`tempo_grid`).
    max_lag_s : float or None
        Longest lag used by the comb; default half the envelope length.

    Returns
    -------
    score : np.ndarray [shape=(G,) or (W, G)]
        Mean normalised autocorrelation at the first harmonics of each beat period that
        fit within ``max_lag_s`` (at least the first).
    """
    envelope = np.asarray(envelope, dtype=float)
    length = envelope.shape[-1]
    max_lag = length / 2 if max_lag_s is None else min(max_lag_s * frame_rate, length - 1)
    periods = 60.0 * frame_rate / np.asarray(bpm, dtype=float)
    harmonics = np.arange(1, N_HARMONICS + 1)[:, None] * periods
    used = (harmonics <= max_lag) | (np.arange(N_HARMONICS) == 0)[:, None]
    r = _autocorrelation(envelope, int(np.ceil(harmonics[used].max())) + 2)
    lags = np.clip(harmonics, 0, r.shape[-1] - 1.001)
    low = np.floor(lags).astype(int)
    frac = lags - low
    values = r[..., low] * (1 - frac) + r[..., low + 1] * frac
    return (values * used).sum(axis=-2) / used.sum(axis=0)


def _peaks(score):
    """Indices of the local maxima of a 1-D score, ends included."""
    padded = np.concatenate([[-np.inf], score, [-np.inf]])
    return np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] > padded[2:]))


def parabolic_offset(values, index):
    """Offset in (-0.5, 0.5) of the vertex of the parabola through three samples.

    Parameters
    ----------
    values : np.ndarray [shape=(N,)]
        Sampled function.
    index : int
        A sample; the offset is 0 unless it is an interior local maximum.

    Returns
    -------
    offset : float
        Position of the interpolated peak relative to ``index``, in samples.
    """
    if not 0 < index < len(values) - 1:
        return 0.0
    left, mid, right = values[index - 1:index + 2]
    denom = left - 2 * mid + right
    if mid < left or mid < right or denom >= 0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / denom, -0.5, 0.5))


def _refine(bpm, score, index):
    """Parabolic interpolation of a peak on the log-tempo grid."""
    if index == len(bpm) - 1:
        return float(bpm[index])
    shift = parabolic_offset(score, index)
    log_bpm = np.log(bpm)
    return float(np.exp(log_bpm[index] + shift * (log_bpm[index + 1] - log_bpm[index])))


def global_tempo(envelope, frame_rate, near_bpm, *, bpm_min=TEMPO_RANGE_BPM[0],
                 bpm_max=TEMPO_RANGE_BPM[1]):
    """Whole-track tempo: the comb-score peak nearest a tempo (in octaves).

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    near_bpm : float
        Tempo of the chosen octave (the median of the local tempo curve).
    bpm_min, bpm_max : float
        Tempo range in BPM.

    Returns
    -------
    bpm : float
        The tempo in BPM, refined between grid points.
    """
    bpm = tempo_grid(bpm_min, bpm_max)
    score = periodicity(envelope, frame_rate, bpm)
    peaks = _peaks(score)
    chosen = peaks[np.argmin(np.abs(np.log2(bpm[peaks] / near_bpm)))]
    return _refine(bpm, score, chosen)


def _viterbi(score, octaves, smoothness, max_step, switch_cost):
    """Grid index per window of the best path (score minus the change penalty).

    On the log-spaced grid a move of ``d`` steps costs ``smoothness * (d * delta)^2``
    within ``max_step`` octaves and ``switch_cost`` beyond, so each window needs only the
    band of near moves and the single best far origin: O(W * band * G), not O(W * G^2).
    """
    delta = octaves[1] - octaves[0]
    reach = int(np.floor(max_step / delta + 1e-9))
    moves = np.arange(-reach, reach + 1)
    costs = smoothness * (moves * delta) ** 2
    n_windows, n_grid = score.shape
    total = score[0].copy()
    back = np.zeros(score.shape, dtype=int)
    index = np.arange(n_grid)
    for w in range(1, n_windows):
        padded = np.concatenate([np.full(reach, -np.inf), total, np.full(reach, -np.inf)])
        near = np.stack([padded[reach + m:reach + m + n_grid] for m in moves]) - costs[:, None]
        best_move = np.argmax(near, axis=0)
        best_near = near[best_move, index]
        far = int(np.argmax(total))
        use_far = total[far] - switch_cost > best_near
        back[w] = np.where(use_far, far, index + moves[best_move])
        total = np.where(use_far, total[far] - switch_cost, best_near) + score[w]
    path = np.empty(n_windows, dtype=int)
    path[-1] = int(np.argmax(total))
    for w in range(n_windows - 1, 0, -1):
        path[w - 1] = back[w, path[w]]
    return path


def _climb(score, index, reach=3):
    """Index of the highest score within ``reach`` grid steps of ``index``."""
    low, high = max(index - reach, 0), min(index + reach + 1, len(score))
    return low + int(np.argmax(score[low:high]))


def tempo_curves(envelope, frame_rate, *, window_s=3.0, hop_s=0.25, smoothness=50.0,
                 max_change=0.2, switch_cost=3.0, margin=1.25, step=0.005,
                 bpm_min=TEMPO_RANGE_BPM[0], bpm_max=TEMPO_RANGE_BPM[1]):
    """Local tempo over sliding windows and its octave alternatives.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    window_s : float
        Window length in seconds (a track shorter than a window is one window).
    hop_s : float
        Hop between windows in seconds.
    smoothness : float
        Penalty per squared octave of tempo change between neighbouring windows.
    max_change : float
        Largest relative tempo change per second the path follows smoothly (20 %/s).
    switch_cost : float
        Cost of a faster change (a cut between pieces), in comb-score units.
    step : float
        Relative step of the tempo grid (0.5 %; peaks are refined between grid points).
    margin : float
        The local tempo may leave the range by this factor (a track sped up from 220 BPM
        by 25 % reaches 275 BPM), as long as its median stays inside.
    bpm_min, bpm_max : float
        Tempo range in BPM.

    Returns
    -------
    candidates : dict
        ``{multiple: (curve, comb, harmonics)}`` for each multiple of the best path (among
        ``OCTAVE_MULTIPLES``) that stays in the widened range on ``MIN_INSIDE`` (a
        quarter) of the windows and whose median is in range; ``curve`` has
        shape (W, 2), rows ``(time_s, bpm)`` at the window centres; ``comb`` (W,) is the
        comb score of each window at that tempo (0 where the multiple leaves the grid);
        ``harmonics`` (W,) how many harmonics that comb averages (:func:`harmonics_within`).
    """
    width = min(int(round(window_s * frame_rate)), len(envelope))
    hop = max(1, int(round(hop_s * frame_rate)))
    starts = np.arange(0, len(envelope) - width + 1, hop)
    frames = np.lib.stride_tricks.sliding_window_view(envelope, width)[starts]
    bpm = tempo_grid(bpm_min / margin, bpm_max * margin, step=step)
    max_lag_s = width / frame_rate / 2
    score = np.maximum(periodicity(frames, frame_rate, bpm, max_lag_s=max_lag_s), 0.0)
    octaves, max_step = np.log2(bpm), np.log2(1 + max_change) * hop_s
    times = (starts + width / 2) / frame_rate
    best = _candidates(_viterbi(score, octaves, smoothness, max_step, switch_cost), score, bpm,
                       times, bpm_min=bpm_min, bpm_max=bpm_max, step=step, max_lag_s=max_lag_s)
    combed = np.where(60.0 / bpm * MIN_PATH_HARMONICS <= max_lag_s, score, 0.0)
    if combed.any() and not np.array_equal(combed, score):
        other = _candidates(_viterbi(combed, octaves, smoothness, max_step, switch_cost),
                            score, bpm, times, bpm_min=bpm_min, bpm_max=bpm_max, step=step,
                            max_lag_s=max_lag_s)
        if _best_mean(other) > _best_mean(best):
            best = other
    return best


def _best_mean(candidates):
    return max((comb.mean() for _, comb, _ in candidates.values()), default=0.0)


def _candidates(path, score, bpm, times, *, bpm_min, bpm_max, step, max_lag_s):
    """The multiples of a path that stay in range: ``{multiple: (curve, comb, harmonics)}``."""
    windows = np.arange(len(path))
    candidates = {}
    for multiple in OCTAVE_MULTIPLES:
        shifted = path + int(round(np.log(multiple) / np.log(bpm[1] / bpm[0])))
        inside = (shifted >= 0) & (shifted < len(bpm))
        if inside.mean() < MIN_INSIDE:
            continue
        shifted = [_climb(score[w], i) for w, i in
                   zip(windows, np.clip(shifted, 0, len(bpm) - 1), strict=True)]
        local = [_refine(bpm, score[w], i) for w, i in zip(windows, shifted, strict=True)]
        if not bpm_min * (1 - step) <= np.median(local) <= bpm_max * (1 + step):
            continue
        candidates[multiple] = (np.column_stack([times, local]),
                                score[windows, shifted] * inside,
                                harmonics_within(np.asarray(local), max_lag_s))
    return candidates


def harmonics_within(bpm, max_lag_s):
    """How many comb harmonics of each tempo fit within ``max_lag_s`` (at least one).

    Parameters
    ----------
    bpm : np.ndarray [shape=(W,)]
        Tempi in BPM.
    max_lag_s : float
        Longest lag the comb uses, in seconds (half the tempo window).

    Returns
    -------
    count : np.ndarray [shape=(W,)]
        Integers in ``1..N_HARMONICS``.

    Examples
    --------
    >>> harmonics_within(np.array([50.0, 120.0, 200.0]), 1.5).tolist()
    [1, 3, 4]
    """
    periods = 60.0 / np.asarray(bpm, dtype=float)
    return np.clip(np.floor(max_lag_s / periods + 1e-9), 1, N_HARMONICS).astype(int)
