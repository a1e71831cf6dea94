"""Metrics: the harness's scores of every stage against the world's ground truth.

Only this package, :mod:`dancebench.bench` and the CLI's ``generate`` read a take's
``truth/``; system stages never do. :mod:`dancebench.metrics.truth` loads the truth of a
take or track (and ``world.json``, how the world made it); the scoring modules
(tracking, detection, beats, genre, beat_alignment, synthesis) are pure functions
``metric(reference, estimated, *, param=default)`` with an ``evaluate()`` per module
returning an ordered mapping of named scores.
"""
