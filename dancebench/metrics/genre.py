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

Offers those, and :func:`measure`, which trains classifiers as the bench does (each
training seed's takes and genre music, at a bench preset's lengths) and scores them on
held-out tracks (:data:`TEST_TRACKS`: the test takes, ``mixed``, ``tempo-ramp`` and
``unknown`` as rock and as waltz). The measurements on the world family are in
``docs/decisions/0006-genre-on-the-family.md``.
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
    """
    reference = _intervals(reference)
    centres, genres = _centres(windows)
    truth = _reference_at(reference, centres)
    pairs = [(_expected(t, known_genres), g) for t, g in zip(truth, genres, strict=True)
             if t is not None]
    return float(np.mean([t == g for t, g in pairs])) if pairs else float("nan")


def unknown_rate(windows):
    """Share of windows labelled ``"unknown"``."""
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
    """
    delays = change_delays(reference, windows, known_genres=known_genres)
    return OrderedDict([
        ("window_accuracy", window_accuracy(reference, windows, known_genres=known_genres)),
        ("unknown_rate", unknown_rate(windows)),
        ("n_windows", len(windows)),
        ("n_changes", len(delays)),
        ("max_change_delay_s", float(delays.max()) if len(delays) else float("nan")),
    ])


#: Held-out tracks of :func:`measure`: scenario and its options.
TEST_TRACKS = (("salsa-test", {}), ("belly-test", {}), ("mixed", {}), ("tempo-ramp", {}),
               ("unknown", {"style": "rock"}), ("unknown", {"style": "waltz"}))


def _scenario_audio(name, seed, world, duration_s, **options):
    """Audio of a scenario built in memory as ``dancebench generate`` seeds it (N,)."""
    from synth_data.scenarios import build

    made = build(name, preset=world, seed=seed, duration_s=float(duration_s), **options)
    return made.audio, made.sample_rate, made.genres


def measure(*, train_seeds=(0, 1, 2, 3), test_offsets=(10, 20), bench="default", music=None,
            tests=TEST_TRACKS, options=None):
    """Train as the bench does, score held-out tracks, time the prediction.

    For every training seed a classifier learns from that seed's ``salsa-train`` and
    ``belly-train`` audio plus ``music`` ``salsa-music`` / ``belly-music`` tracks
    (options ``index`` 0 .. music - 1), at the lengths of the bench preset; it is
    scored on the test tracks of the seeds ``seed + offset``.

    Parameters
    ----------
    train_seeds : sequence of int
        Root seeds of the training recordings, one classifier each.
    test_offsets : sequence of int
        Held-out seeds of a classifier, as offsets from its training seed (not 0).
    bench : str
        Bench preset (:data:`dancebench.bench.config.BENCH_PRESETS`): world preset and
        the length of takes, tracks and training music.
    music : int or None
        Training music tracks per genre; ``None`` takes the bench preset's.
    tests : sequence of (str, dict)
        Held-out scenarios and their options.
    options : dict or None
        Keyword options of :class:`~dancebench.audio.genre.GenreClassifier`.

    Returns
    -------
    rows : list of OrderedDict
        Per test track: ``name`` (``unknown:STYLE`` for an unknown track),
        ``train_seed``, ``seed``, the :func:`evaluate` scores and ``realtime_x`` (audio
        seconds classified per second of compute).
    """
    import time

    from dancebench.audio.genre import GenreClassifier
    from dancebench.bench.config import MUSIC, get_bench_preset

    p = get_bench_preset(bench)
    music = p.music if music is None else int(music)
    if 0 in test_offsets:
        raise InputError("measure: a test offset of 0 scores the training seed itself; "
                         "held-out seeds need offsets other than 0")
    rows = []
    for train_seed in train_seeds:
        tracks, labels = [], []
        for take, music_name in MUSIC.items():
            genre = take.split("-")[0]
            recordings = [(take, p.train_s, {})] + [(music_name, p.music_s, {"index": i})
                                                    for i in range(music)]
            for name, length, extra in recordings:
                audio, sr, _ = _scenario_audio(name, train_seed, p.world, length, **extra)
                tracks.append(audio)
                labels.append(genre)
        classifier = GenreClassifier(**(options or {})).fit(tracks, labels, sr)
        for offset in test_offsets:
            for name, extra in tests:
                length = p.test_s if name.endswith("-test") else p.track_s
                audio, sr, reference = _scenario_audio(name, train_seed + offset, p.world,
                                                       length, **extra)
                began = time.process_time()
                windows = classifier.predict_windows(audio, sr)
                seconds = time.process_time() - began
                label = ":".join([name, *map(str, extra.values())])
                row = OrderedDict([("name", label), ("train_seed", train_seed),
                                   ("seed", train_seed + offset)])
                row.update(evaluate(reference, windows, known_genres=classifier.genres_))
                row["realtime_x"] = len(audio) / sr / max(seconds, 1e-9)
                rows.append(row)
    return rows
