"""Genre classifiers trained as the bench trains them, scored on held-out tracks.

Offers :func:`measure` and its held-out tracks :data:`TEST_TRACKS` (the test takes,
``mixed``, ``tempo-ramp`` and ``unknown`` as rock and as waltz).
"""

from __future__ import annotations

import time
from collections import OrderedDict

from dancebench.audio.genre import GenreClassifier
from dancebench.bench.config import MUSIC, get_bench_preset
from dancebench.errors import InputError
from dancebench.metrics.genre import evaluate
from synth_data.scenarios import build

#: Held-out tracks of :func:`measure`: scenario and its options.
TEST_TRACKS = (("salsa-test", {}), ("belly-test", {}), ("mixed", {}), ("tempo-ramp", {}),
               ("unknown", {"style": "rock"}), ("unknown", {"style": "waltz"}))


def _scenario_audio(name, seed, world, duration_s, **options):
    """Audio of a scenario built in memory as ``dancebench generate`` seeds it (N,)."""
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
