"""Beat and tempo scores of an audio analysis against the world's truth.

Conventions: beat times in seconds, tempi in BPM, tempo curves as rows
``(time_s, bpm)`` (the ``tempo.csv`` of a track's ``truth/`` and of
``dancebench analyze-audio``). Estimated beats may be empty; a missing tempo is ``None``.

Beat accuracy uses mir_eval (Davies, Degara & Plumbley 2009; Raffel et al. 2014), not a
re-implementation: F-measure (+-70 ms), CMLt and AMLt (continuity, 17.5 % of the
period), Cemgil (40 ms Gaussian). mir_eval's own ``evaluate`` drops all beats in the
first 5 s (a tracker's settling time). Here that trim is an explicit ``trim_s``; by
default (``trim_s=None``) it is 5 s for references longer than 15 s and 0 for shorter
clips, which would otherwise lose a third of their beats or more. The trim used is
reported.

Tempo: ``tempo_error_bpm`` (estimate minus reference), Acc1 (within 4 % of the
reference) and Acc2 (within 4 % of the reference times 1, 2, 1/2, 3 or 1/3), as in
Gouyon et al. (2006); local tempo: the share of the reference's time span where the
estimated curve is within 4 % of the true curve (both interpolated linearly, held at
their ends), on a 0.1 s grid.

Offers :func:`beat_scores`, :func:`reference_tempo`, :func:`tempo_error_bpm`,
:func:`acc1`, :func:`acc2`, :func:`local_tempo_within` and :func:`evaluate`. The driver
that runs them over the world's music is :mod:`dancebench.studies.beats`.
"""

from __future__ import annotations

import warnings
from collections import OrderedDict

import mir_eval
import numpy as np

from dancebench.errors import InputError

TEMPO_TOLERANCE = 0.04
LONG_CLIP_S = 15.0
DEFAULT_TRIM_S = 5.0
GRID_S = 0.1
ACC2_FACTORS = (1.0, 2.0, 0.5, 3.0, 1.0 / 3.0)


def _beats(times, name):
    times = np.asarray(times, dtype=float).reshape(-1)
    if not np.all(np.isfinite(times)):
        raise InputError(f"{name}: beat times must be finite seconds")
    if np.any(np.diff(times) <= 0):
        raise InputError(f"{name}: beat times must be strictly increasing seconds")
    return times


def _curve(curve, name):
    curve = np.asarray(curve, dtype=float)
    if curve.ndim != 2 or curve.shape[1] != 2 or len(curve) == 0:
        raise InputError(f"{name}: a tempo curve needs rows (time_s, bpm), got shape "
                         f"{curve.shape}")
    if not np.all(np.isfinite(curve)) or np.any(curve[:, 1] <= 0):
        raise InputError(f"{name}: tempo curve values must be finite with bpm > 0")
    return curve[np.argsort(curve[:, 0], kind="stable")]


def beat_scores(reference, estimated, *, trim_s=None):
    """F-measure, CMLt, AMLt and Cemgil of estimated beats (mir_eval).

    Parameters
    ----------
    reference : np.ndarray [shape=(B,)]
        True beat times in seconds, increasing, at least two.
    estimated : np.ndarray [shape=(E,)]
        Estimated beat times in seconds, increasing; may be empty (all scores 0).
    trim_s : float or None
        Beats before this time are ignored in both lists; ``None`` chooses 5 s for a
        reference longer than 15 s, else 0.

    Returns
    -------
    scores : OrderedDict
        ``f_measure``, ``cmlt``, ``amlt``, ``cemgil`` in [0, 1], and ``trim_s``.

    Examples
    --------
    Beats 40 ms late are still within the 70 ms F-measure window:

    >>> import numpy as np
    >>> ref = np.arange(0.0, 10.0, 0.5)
    >>> float(beat_scores(ref, ref + 0.04)["f_measure"])
    1.0
    """
    reference = _beats(reference, "reference beats")
    estimated = _beats(estimated, "estimated beats")
    if len(reference) < 2:
        raise InputError(f"reference beats: {len(reference)} given, at least two needed")
    if trim_s is None:
        trim_s = DEFAULT_TRIM_S if reference[-1] > LONG_CLIP_S else 0.0
    ref = mir_eval.beat.trim_beats(reference, min_beat_time=trim_s)
    est = mir_eval.beat.trim_beats(estimated, min_beat_time=trim_s)
    if len(ref) < 2:
        raise InputError(f"reference beats: fewer than two after the first {trim_s:g} s; "
                         "pass a smaller trim_s for so short a clip")
    if len(est) < 2:
        f_measure = cmlt = amlt = cemgil = 0.0
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            f_measure = mir_eval.beat.f_measure(ref, est)
            _, cmlt, _, amlt = mir_eval.beat.continuity(ref, est)
            cemgil = mir_eval.beat.cemgil(ref, est)[0]
    return OrderedDict([("f_measure", float(f_measure)), ("cmlt", float(cmlt)),
                        ("amlt", float(amlt)), ("cemgil", float(cemgil)),
                        ("trim_s", float(trim_s))])


def reference_tempo(curve):
    """Global tempo of a tempo curve: its time-weighted median on a 0.1 s grid.

    Parameters
    ----------
    curve : np.ndarray [shape=(K, 2)]
        Rows ``(time_s, bpm)``.

    Returns
    -------
    bpm : float

    Examples
    --------
    Four seconds at 120 BPM, then one at 180:

    >>> reference_tempo([[0.0, 120.0], [4.0, 120.0], [4.01, 180.0], [5.0, 180.0]])
    120.0
    """
    curve = _curve(curve, "reference tempo")
    grid = np.arange(curve[0, 0], curve[-1, 0] + GRID_S / 2, GRID_S)
    return float(np.median(np.interp(grid, curve[:, 0], curve[:, 1])))


def tempo_error_bpm(reference_bpm, estimated_bpm):
    """Estimated minus reference tempo in BPM (NaN when no tempo was estimated).

    Examples
    --------
    >>> tempo_error_bpm(120.0, 123.0), tempo_error_bpm(120.0, None)
    (3.0, nan)
    """
    return float("nan") if estimated_bpm is None else float(estimated_bpm - reference_bpm)


def acc1(reference_bpm, estimated_bpm, *, tolerance=TEMPO_TOLERANCE):
    """True when the estimate is within ``tolerance`` (relative) of the reference.

    Examples
    --------
    >>> acc1(120.0, 124.0), acc1(120.0, 130.0), acc1(120.0, None)
    (True, False, False)
    """
    if estimated_bpm is None:
        return False
    return bool(abs(estimated_bpm / reference_bpm - 1.0) <= tolerance)


def acc2(reference_bpm, estimated_bpm, *, tolerance=TEMPO_TOLERANCE):
    """Acc1 against the reference times 1, 2, 1/2, 3 or 1/3 (octave errors forgiven).

    Examples
    --------
    Half the tempo is an octave error, forgiven by Acc2 but not by Acc1:

    >>> acc1(184.0, 92.0), acc2(184.0, 92.0)
    (False, True)
    """
    return any(acc1(reference_bpm * f, estimated_bpm, tolerance=tolerance)
               for f in ACC2_FACTORS)


def local_tempo_within(reference_curve, estimated_curve, *, tolerance=TEMPO_TOLERANCE):
    """Share of the reference span where the local tempo is within ``tolerance``.

    Parameters
    ----------
    reference_curve : np.ndarray [shape=(K, 2)]
        True rows ``(time_s, bpm)``.
    estimated_curve : np.ndarray [shape=(W, 2)]
        Estimated rows ``(time_s, bpm)``; with no rows the share is 0.

    Returns
    -------
    share : float
        In [0, 1], on a 0.1 s grid over the reference's time span.

    Examples
    --------
    >>> local_tempo_within([[0, 120], [10, 120]], [[0, 118], [10, 118]])
    1.0
    >>> local_tempo_within([[0, 120], [10, 120]], [[0, 60], [10, 60]])  # half the tempo
    0.0
    """
    reference_curve = _curve(reference_curve, "reference tempo")
    estimated_curve = np.asarray(estimated_curve, dtype=float).reshape(-1, 2)
    if len(estimated_curve) == 0:
        return 0.0
    estimated_curve = _curve(estimated_curve, "estimated tempo")
    grid = np.arange(reference_curve[0, 0], reference_curve[-1, 0] + GRID_S / 2, GRID_S)
    truth = np.interp(grid, reference_curve[:, 0], reference_curve[:, 1])
    guess = np.interp(grid, estimated_curve[:, 0], estimated_curve[:, 1])
    return float(np.mean(np.abs(guess / truth - 1.0) <= tolerance))


def evaluate(reference_beats, estimated_beats, reference_curve, *, estimated_bpm=None,
             estimated_curve=None, trim_s=None):
    """All beat and tempo scores of one analysis.

    Parameters
    ----------
    reference_beats : np.ndarray [shape=(B,)]
        True beat times in seconds.
    estimated_beats : np.ndarray [shape=(E,)]
        Estimated beat times in seconds.
    reference_curve : np.ndarray [shape=(K, 2)]
        True tempo curve ``(time_s, bpm)``.
    estimated_bpm : float or None
        Estimated global tempo.
    estimated_curve : np.ndarray [shape=(W, 2)] or None
        Estimated local tempo curve; ``None`` skips ``local_tempo_within``.
    trim_s : float or None
        See :func:`beat_scores`.

    Returns
    -------
    scores : OrderedDict
        :func:`beat_scores` then ``reference_bpm``, ``estimated_bpm`` (NaN if none),
        ``tempo_error_bpm``, ``acc1``, ``acc2`` and, with a curve,
        ``local_tempo_within``.

    Examples
    --------
    Every beat found 10 ms late, the tempo 1 BPM off:

    >>> import numpy as np
    >>> beats = np.arange(1, 9) * 0.5
    >>> scores = evaluate(beats, beats + 0.01, [[0, 120], [5, 120]], estimated_bpm=121.0)
    >>> scores["f_measure"], scores["tempo_error_bpm"], scores["acc1"]
    (1.0, 1.0, True)
    """
    scores = beat_scores(reference_beats, estimated_beats, trim_s=trim_s)
    bpm = reference_tempo(reference_curve)
    scores["reference_bpm"] = bpm
    scores["estimated_bpm"] = float("nan") if estimated_bpm is None else float(estimated_bpm)
    scores["tempo_error_bpm"] = tempo_error_bpm(bpm, estimated_bpm)
    scores["acc1"] = acc1(bpm, estimated_bpm)
    scores["acc2"] = acc2(bpm, estimated_bpm)
    if estimated_curve is not None:
        scores["local_tempo_within"] = local_tempo_within(reference_curve, estimated_curve)
    return scores
