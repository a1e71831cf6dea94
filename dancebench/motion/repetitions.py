"""The labelled repetitions of a figure, their denoised mean, its moves and its holds.

A dance figure is learnt from the *captured* angles of its labelled repetitions
(``segments.csv`` rows ``figure, genre, start_frame, end_frame``, end exclusive):
:func:`repetitions` validates and groups them, :func:`merge_repetitions` pools takes.
What the repetitions share is their mean over figure phase (:func:`mean_repetition`),
with the noise they disagree on filtered out (:func:`denoised_repetition`). Its speed
over phase (:func:`phase_speed`) tells where the dancer moves and where they rest:
:func:`move_phase` is the move nearest the figure's start (where the HMM clock starts,
see :mod:`dancebench.motion.figures`), :func:`hold_share` the share of each
move-to-move interval spent at rest.

Offers :func:`repetitions`, :func:`merge_repetitions`, :func:`mean_repetition`,
:func:`denoised_repetition`, :func:`phase_speed`, :func:`move_phase`,
:func:`hold_share` and :func:`cyclic_peaks`.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks
from scipy.stats import f as f_dist

from dancebench.errors import InputError

#: Family-wise false-alarm rate of the test that keeps a frequency of the mean repetition
#: (:func:`denoised_repetition`): a conventional significance level, not a tuned one.
SIGNIFICANCE = 0.01


def repetitions(angles, segments, *, source="segments.csv"):
    """Validated labelled repetitions, grouped by figure.

    Parameters
    ----------
    angles : np.ndarray [shape=(T, n_dof)]
        Captured angles of the take.
    segments : list of tuple
        ``(figure, genre, start_frame, end_frame)``, end exclusive.
    source : str
        Name of the segments file, for error messages.

    Returns
    -------
    reps : dict of str to tuple
        ``figure -> (genre, [angles[start:end], ...])`` in order of appearance.
    """
    n_frames = len(angles)
    reps, last_end = {}, None
    for figure, genre, start, end in sorted(segments, key=lambda s: s[2]):
        if not 0 <= start < end <= n_frames:
            raise InputError(f"{source}: segment {figure!r} [{start}, {end}) is outside the "
                             f"{n_frames} captured frames or empty (frames are 0-based, end "
                             "exclusive)")
        if last_end is not None and start < last_end:
            raise InputError(f"{source}: segment {figure!r} starting at frame {start} overlaps "
                             f"the previous one ending at {last_end}")
        last_end = end
        known = reps.setdefault(figure, (genre, []))
        if known[0] != genre:
            raise InputError(f"{source}: figure {figure!r} is labelled both {known[0]!r} and "
                             f"{genre!r}")
        known[1].append(np.asarray(angles[start:end], dtype=float))
    return reps


def merge_repetitions(per_take):
    """Merge :func:`repetitions` of several takes; each figure needs two or more repetitions."""
    merged = {}
    for reps, source in per_take:
        for figure, (genre, seqs) in reps.items():
            known = merged.setdefault(figure, (genre, [], []))
            if known[0] != genre:
                raise InputError(f"{source}: figure {figure!r} is labelled {genre!r} here but "
                                 f"{known[0]!r} in another take")
            known[1].extend(seqs)
            known[2].append(str(source))
    for figure, (_, seqs, sources) in merged.items():
        if len(seqs) < 2:
            raise InputError(f"{', '.join(sources)}: figure {figure!r} has {len(seqs)} "
                             "repetition; an HMM needs at least 2 (label more repetitions)")
    return {f: (g, s) for f, (g, s, _) in merged.items()}


def mean_repetition(sequences, n_frames):
    """Average of the repetitions over figure phase.

    Each repetition is resampled to ``n_frames`` points at phases ``k / n_frames`` by
    linear interpolation that wraps from its last frame to its first (a repetition
    ends where the next one starts), then the repetitions are averaged.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
    n_frames : int
        Points of the mean repetition, at least 2.

    Returns
    -------
    mean : np.ndarray [shape=(n_frames, D)]

    Examples
    --------
    Two repetitions of different lengths, averaged over figure phase:

    >>> import numpy as np
    >>> a = np.array([[0.0], [1.0], [2.0], [1.0]])
    >>> b = np.array([[0.0], [2.0], [0.0], [2.0], [4.0], [2.0]])
    >>> mean_repetition([a, b], 2).ravel()
    array([0., 2.])
    """
    phase = np.arange(n_frames) / n_frames
    return np.mean([np.stack([np.interp(phase * len(s), np.arange(len(s)), col, period=len(s))
                              for col in np.asarray(s, dtype=float).T], axis=1)
                    for s in sequences], axis=0)


def denoised_repetition(sequences, n_frames):
    """Mean repetition with the noise the repetitions disagree on filtered out.

    The repetitions are resampled over phase as in :func:`mean_repetition`. Their mean is
    expanded in a Fourier series over the figure (a repetition is one period); at each
    frequency ``k`` the power of the mean, ``P_k`` (summed over the features), is compared
    with the power its noise has, estimated from the repetitions themselves: the spread of
    the repetitions' own coefficients about the mean's, ``N_k = sum_i |X_ik - M_k|^2 /
    ((R - 1) R)`` for ``R`` repetitions. Each frequency is kept with the Wiener gain
    ``max(0, 1 - N_k / P_k)`` (Wiener, *Extrapolation, Interpolation, and Smoothing of
    Stationary Time Series*, 1949), so capture noise, which differs from repetition to
    repetition, is removed where it outweighs the figure. A frequency where the mean
    holds no more than noise has ``P_k / N_k`` distributed as ``F(2D, 2D(R - 1))``; only
    frequencies whose ratio is significant at :data:`SIGNIFICANCE` over all the tested
    frequencies (Bonferroni) are kept, the others would pass noise at gains up to a half.
    One repetition gives no noise estimate and is returned unfiltered.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
    n_frames : int
        Points of the mean repetition, at least 2.

    Returns
    -------
    mean : np.ndarray [shape=(n_frames, D)]
    """
    X = np.stack([mean_repetition([s], n_frames) for s in sequences])
    mean = X.mean(axis=0)
    n_reps, dims = len(X), X.shape[2]
    if n_reps < 2:
        return mean
    spectrum = np.fft.rfft(mean, axis=0)
    # each feature in units of its own spread, so that every one weighs alike in the test
    scale = np.maximum(np.std(X - mean, axis=(0, 1)), 1e-12)
    spread = np.fft.rfft((X - mean) / scale, axis=1)
    power = np.sum(np.abs(spectrum / scale) ** 2, axis=1)
    noise = np.sum(np.abs(spread) ** 2, axis=(0, 2)) / ((n_reps - 1) * n_reps)
    ratio = power / np.maximum(noise, 1e-300)
    significant = f_dist.sf(ratio, 2 * dims, 2 * dims * (n_reps - 1)) < (
        SIGNIFICANCE / len(power))
    gain = np.where(significant, np.clip(1.0 - 1.0 / np.maximum(ratio, 1e-300), 0.0, 1.0), 0.0)
    gain[0] = 1.0
    return np.fft.irfft(spectrum * gain[:, None], n=n_frames, axis=0)


def phase_speed(sequences):
    """Speed of the denoised mean repetition over phase, by central differences wrapping round.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]

    Returns
    -------
    speed : np.ndarray [shape=(N,)]
        Per frame, ``N`` is the shortest repetition's number of frames; the mean is
        :func:`denoised_repetition`.
    """
    n_frames = min(len(s) for s in sequences)
    if n_frames < 2:
        raise InputError(f"a repetition of {n_frames} frame has no speed; are the segments "
                         "empty?")
    mean = denoised_repetition(sequences, n_frames)
    # Central differences: half the noise of forward ones at the same time resolution.
    return np.linalg.norm(np.roll(mean, -1, axis=0) - np.roll(mean, 1, axis=0), axis=1) / 2


def move_phase(sequences):
    """Figure phase of the move nearest the start: where the HMM clock starts.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group.

    Returns
    -------
    offset : float
        Phase in ``(-0.5, 0.5]`` of the speed maximum of the mean repetition nearest
        phase 0 (cyclically); 0 for a group that does not move.
    """
    speed = phase_speed(sequences)
    if not np.median(speed) > 0:
        return 0.0
    peaks = cyclic_peaks(speed, 0.5 * np.median(speed))
    if len(peaks) == 0:
        return 0.0
    phases = peaks / len(speed)
    phases = np.where(phases > 0.5, phases - 1.0, phases)
    return float(phases[np.argmin(np.abs(phases))])


def hold_share(sequences, *, prominence=0.5):
    """Share of each move-to-move interval the motion rests at its pose.

    The repetitions' speed over phase (:func:`phase_speed`) is cut at its prominent
    minima (prominence at least ``prominence`` times the median speed), one interval per
    pose the dancer comes to. Synthesis plays each interval as a hold of a share ``h``
    followed by a move eased in and out by a smoothstep, whose peak speed is 1.5 times
    its mean; over the whole interval the mean speed is then ``(1 - h) / 1.5`` of the
    peak, so ``h = 1 - 1.5 * mean / peak`` per interval (clipped to ``[0, 1)``): a
    moment estimate of synthesis's own timing model from the captured motion. The
    median over the intervals is returned; 0 when the speed has fewer than two such
    minima (motion that never comes to rest) or the group does not move.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group.
    prominence : float
        Of a speed minimum, as a share of the median speed.

    Returns
    -------
    share : float
        In ``[0, 1)``.
    """
    speed = phase_speed(sequences)
    if not np.median(speed) > 0:
        return 0.0
    stops = np.sort(cyclic_peaks(-speed, prominence * np.median(speed)))
    if len(stops) < 2:
        return 0.0
    shares = []
    for a, b in zip(stops, np.r_[stops[1:], stops[0] + len(speed)], strict=True):
        part = speed[np.arange(a, b + 1) % len(speed)]
        if part.max() > 0:
            shares.append(1.0 - 1.5 * part.mean() / part.max())
    return float(np.clip(np.median(shares), 0.0, 1.0 - 1e-9)) if shares else 0.0


def cyclic_peaks(signal, prominence):
    """Indices of the peaks of a periodic signal whose prominence reaches ``prominence``.

    Three periods side by side, so peaks near the seam get their full prominence.

    Examples
    --------
    The first sample is a peak of the periodic signal, though not of the array alone:

    >>> import numpy as np
    >>> cyclic_peaks(np.array([3.0, 0.0, 1.0, 0.0, 0.0]), 0.5)
    array([0, 2])
    """
    n = len(signal)
    peaks, _ = find_peaks(np.tile(signal, 3), prominence=prominence)
    return peaks[(peaks >= n) & (peaks < 2 * n)] - n
