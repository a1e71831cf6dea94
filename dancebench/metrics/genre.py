"""Genre classification scores of sliding windows against the world's genre intervals.

Conventions: reference genres are intervals ``(start_s, end_s, genre)`` (a track's
``truth/genre.csv``); predictions are windows ``(start_s, end_s, genre, ...)`` (extra
fields ignored) as from :meth:`dancebench.audio.genre.GenreClassifier.predict_windows`.
A window stands for its centre time. A reference genre outside ``known_genres`` (the
genres the classifier was trained on, e.g. the ``none`` of an ``unknown`` track)
expects the prediction ``"unknown"``.

- :func:`window_accuracy` -- share of windows whose genre matches the reference at
  their centre (windows whose centre lies in no interval are skipped).
- :func:`unknown_rate` -- share of windows reported ``"unknown"``.
- :func:`change_delays` -- for every change of reference genre at time ``c``, the
  delay from ``c`` to the centre of the first window centred at or after ``c`` whose
  genre is the new one (``inf`` if none is before the next change).
- :func:`evaluate` -- all of them as an ordered mapping.

The driver that trains classifiers as the bench does and scores them on held-out
tracks is :func:`dancebench.studies.genre.measure`; the measurements on the world family
are in ``docs/decisions/0006-genre-on-the-family.md``.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from dancebench.errors import InputError

UNKNOWN = "unknown"


def _intervals(reference):
    rows = [(float(a), float(b), str(g)) for a, b, g in reference]
    if not rows or any(b <= a for a, b, _ in rows):
        raise InputError("reference genres: need at least one interval (start_s, end_s, "
                         "genre) with end_s > start_s")
    return sorted(rows)


def _expected(genre, known_genres):
    return genre if known_genres is None or genre in known_genres else UNKNOWN


def _centres(windows):
    if not windows:
        raise InputError("predicted windows: none given (was the clip shorter than one "
                         "window?)")
    return np.array([(w[0] + w[1]) / 2 for w in windows]), [str(w[2]) for w in windows]


def _reference_at(reference, times):
    out = []
    for t in times:
        hits = [g for a, b, g in reference if a <= t < b]
        out.append(hits[0] if hits else None)
    return out


def window_accuracy(reference, windows, *, known_genres=None):
    """Share of windows classified as the reference genre at their centre.

    Parameters
    ----------
    reference : list of (float, float, str)
        True genre intervals in seconds.
    windows : list of tuple
        Predicted ``(start_s, end_s, genre, ...)``.
    known_genres : collection of str or None
        Genres the classifier knows; others expect ``"unknown"``.

    Returns
    -------
    accuracy : float
        In [0, 1]; NaN when no window centre lies inside the reference.

    Examples
    --------
    Two of three window centres fall where the reference says salsa:

    >>> ref = [(0.0, 6.0, "salsa")]
    >>> windows = [(0.0, 2.0, "salsa"), (2.0, 4.0, "belly"), (4.0, 6.0, "salsa")]
    >>> round(window_accuracy(ref, windows), 3)
    0.667
    """
    reference = _intervals(reference)
    centres, genres = _centres(windows)
    truth = _reference_at(reference, centres)
    pairs = [(_expected(t, known_genres), g) for t, g in zip(truth, genres, strict=True)
             if t is not None]
    return float(np.mean([t == g for t, g in pairs])) if pairs else float("nan")


def unknown_rate(windows):
    """Share of windows labelled ``"unknown"``.

    Examples
    --------
    >>> unknown_rate([(0.0, 3.0, "unknown"), (3.0, 6.0, "salsa")])
    0.5
    """
    _, genres = _centres(windows)
    return float(np.mean([g == UNKNOWN for g in genres]))


def change_delays(reference, windows, *, known_genres=None):
    """Delay (s) from each reference genre change to the first correct window.

    Parameters
    ----------
    reference : list of (float, float, str)
        True genre intervals in seconds.
    windows : list of tuple
        Predicted ``(start_s, end_s, genre, ...)``.
    known_genres : collection of str or None
        Genres the classifier knows; others expect ``"unknown"``.

    Returns
    -------
    delays : np.ndarray [shape=(C,)]
        One per change, in seconds, ``inf`` when no correct window is centred between
        the change and the next one; empty for a single-genre reference.

    Examples
    --------
    Salsa turns to belly at 4 s; the first window called belly is centred at 6 s:

    >>> ref = [(0.0, 4.0, "salsa"), (4.0, 8.0, "belly")]
    >>> windows = [(float(s), s + 2.0, "salsa" if s < 5 else "belly") for s in range(7)]
    >>> change_delays(ref, windows)
    array([2.])
    """
    reference = _intervals(reference)
    centres, genres = _centres(windows)
    delays = []
    for (_, _, before), (start, end, after) in zip(reference, reference[1:], strict=False):
        if before == after:
            continue
        want = _expected(after, known_genres)
        hits = [c for c, g in zip(centres, genres, strict=True)
                if start <= c < end and g == want]
        delays.append(min(hits) - start if hits else np.inf)
    return np.array(delays, dtype=float)


def evaluate(reference, windows, *, known_genres=None):
    """Window accuracy, unknown rate and change delays of one prediction.

    Parameters
    ----------
    reference : list of (float, float, str)
        True genre intervals in seconds.
    windows : list of tuple
        Predicted ``(start_s, end_s, genre, ...)``.
    known_genres : collection of str or None
        Genres the classifier knows; others expect ``"unknown"``.

    Returns
    -------
    scores : OrderedDict
        ``window_accuracy``, ``unknown_rate``, ``n_windows``, ``n_changes`` and
        ``max_change_delay_s`` (NaN without changes).

    Examples
    --------
    >>> ref = [(0.0, 4.0, "salsa"), (4.0, 8.0, "belly")]
    >>> windows = [(float(s), s + 2.0, "salsa" if s < 5 else "belly") for s in range(7)]
    >>> scores = evaluate(ref, windows)
    >>> round(scores["window_accuracy"], 3), scores["max_change_delay_s"]
    (0.714, 2.0)
    """
    delays = change_delays(reference, windows, known_genres=known_genres)
    return OrderedDict([
        ("window_accuracy", window_accuracy(reference, windows, known_genres=known_genres)),
        ("unknown_rate", unknown_rate(windows)),
        ("n_windows", len(windows)),
        ("n_changes", len(delays)),
        ("max_change_delay_s", float(delays.max()) if len(delays) else float("nan")),
    ])
