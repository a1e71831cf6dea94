"""Figure timing from detected beats: each figure's length in beats and its tempo.

The paper reports that a salsa figure spans 8 beats at 185 BPM on average and a belly
figure 3 beats at 134 BPM. Here both numbers come from the system's own outputs: beat
times detected in the take's audio (:func:`dancebench.audio.analyze`) and the labelled
repetitions of ``segments.csv`` (frames at the take's fps).

- Beats per repetition: the detected beats in ``[start - q, end - q)`` seconds with
  ``q`` a quarter of the median inter-beat interval, so a beat detected slightly
  before the labelled start still counts and the beat that opens the next repetition
  does not. A figure's length is the most common count over its repetitions.
- Tempo: ``60 / mean`` of the inter-beat intervals between consecutive detected beats
  that both lie within the same repetition, pooled over the figure's repetitions.

Several takes are pooled by :func:`combine_timings`: the beat counts of all repetitions
and the tempo weighted by each take's number of repetitions.

This module offers :class:`FigureTiming`, :func:`figure_timing` and :func:`combine_timings`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.errors import InputError


@dataclass(frozen=True)
class FigureTiming:
    """Length and tempo of one figure.

    Attributes
    ----------
    beats : int
        Most common number of beats per repetition.
    bpm : float
        Mean tempo within the repetitions.
    beat_counts : tuple of int
        Beats counted in each repetition.
    """

    beats: int
    bpm: float
    beat_counts: tuple


def figure_timing(beat_times, segments, fps, *, source="segments.csv"):
    """Beats per figure and tempo of every labelled figure.

    Parameters
    ----------
    beat_times : np.ndarray [shape=(B,)]
        Detected beat times in seconds, increasing.
    segments : list of tuple
        ``(figure, genre, start_frame, end_frame)``, end exclusive.
    fps : float
        Frame rate of the segments.
    source : str
        For error messages.

    Returns
    -------
    timing : dict of str to FigureTiming
    """
    beats = np.asarray(beat_times, dtype=float)
    if beats.ndim != 1 or len(beats) < 2 or np.any(np.diff(beats) <= 0):
        raise InputError(f"{source}: need at least 2 increasing beat times to time the "
                         f"figures, got {len(beats)}; did beat tracking fail on the take?")
    q = 0.25 * np.median(np.diff(beats))
    counts, intervals = {}, {}
    for figure, _, start, end in segments:
        t0, t1 = start / fps - q, end / fps - q
        inside = beats[(beats >= t0) & (beats < t1)]
        counts.setdefault(figure, []).append(len(inside))
        intervals.setdefault(figure, []).extend(np.diff(inside))
    timing = {}
    for figure, c in counts.items():
        if not intervals[figure]:
            raise InputError(f"{source}: fewer than 2 detected beats inside every repetition "
                             f"of {figure!r}; the repetitions are too short or the beats "
                             "were missed")
        values, freq = np.unique(c, return_counts=True)
        timing[figure] = FigureTiming(int(values[np.argmax(freq)]),
                                      float(60.0 / np.mean(intervals[figure])), tuple(c))
    return timing


def combine_timings(timings):
    """Pool :func:`figure_timing` results of several takes (module docstring).

    Parameters
    ----------
    timings : list of dict of str to FigureTiming

    Returns
    -------
    timing : dict of str to FigureTiming
    """
    pooled = {}
    for timing in timings:
        for figure, t in timing.items():
            pooled.setdefault(figure, []).append(t)
    out = {}
    for figure, parts in pooled.items():
        counts = sum((p.beat_counts for p in parts), ())
        values, freq = np.unique(counts, return_counts=True)
        bpm = np.average([p.bpm for p in parts], weights=[len(p.beat_counts) for p in parts])
        out[figure] = FigureTiming(int(values[np.argmax(freq)]), float(bpm), counts)
    return out
