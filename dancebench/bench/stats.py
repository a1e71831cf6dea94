"""Distributions of a metric over the worlds of a family: mean, interval, 5th percentile, worst.

A bench reports every metric over ``N`` worlds (report seeds, :mod:`dancebench.bench.seeds`).
Which end is *worse* depends on the metric: an error in mm is worse when larger, an
F-measure when smaller, and a count of states is neither. :func:`direction` says which,
from the metric's dotted name (``STAGE.SUBJECT[.VARIANT].METRIC``); :func:`summarise`
gives the statistics a reader wants, the worst ones taken at the worse end.

Conventions: ``p5`` is the 5th percentile from the worse end (the 95th for a
lower-is-better metric), by linear interpolation (``numpy.percentile``); the interval is
the 95 % Student-t interval of the mean (the mean itself for one world).

- :data:`DIRECTIONS` -- ``(pattern, direction)`` by metric name.
- :func:`direction` -- ``"lower"``, ``"higher"`` or ``None`` (neither is better).
- :func:`summarise` -- ``{"n", "mean", "lo", "hi", "p5", "worst", "min", "max"}``.
"""

from __future__ import annotations

import fnmatch
import math

import numpy as np
from scipy import stats as _scipy_stats

from dancebench.errors import InputError

#: First match wins; fnmatch patterns over the whole dotted name (``*`` spans dots).
DIRECTIONS = (
    ("*.n_frames", None), ("*.states_*", None), ("*.beats_per_figure", None),
    ("*.bpm", None), ("*.train_repetitions", None), ("*.frames_held", None),
    ("*error*", "lower"), ("*_mm", "lower"), ("*frames_over_*", "lower"),
    ("*delay*", "lower"), ("*offset*", "lower"), ("*lost*", "lower"), ("*_deg", "lower"),
    ("*_deg_*", "lower"), ("*_deg/*", "lower"), ("*spread*", "lower"), ("*dtw*", "lower"),
    ("*", "higher"),
)


def direction(name):
    """Which end of a metric is better.

    Parameters
    ----------
    name : str
        Dotted metric name.

    Returns
    -------
    {"lower", "higher", None}

    Examples
    --------
    >>> direction("tracking.salsa-test.apf.mpjpe_mm")
    'lower'
    >>> direction("audio.mixed.f_measure")
    'higher'
    >>> direction("motion.salsa.states_lower") is None
    True
    """
    for pattern, which in DIRECTIONS:
        if fnmatch.fnmatchcase(name, pattern):
            return which
    raise AssertionError("the last pattern matches every name")  # pragma: no cover


def summarise(values, which):
    """Statistics of one metric over worlds.

    Parameters
    ----------
    values : sequence of float
        One finite value per world, at least one.
    which : {"lower", "higher", None}
        The better end (:func:`direction`); ``None`` gives no ``p5`` or ``worst``.

    Returns
    -------
    dict
        ``n``, ``mean``, ``lo`` and ``hi`` (95 % t-interval of the mean), ``p5`` (5th
        percentile from the worse end), ``worst``, ``min``, ``max``; ``p5`` and ``worst``
        are ``None`` when neither end is better.

    Examples
    --------
    >>> s = summarise([1.0, 2.0, 3.0], "lower")
    >>> s["mean"], s["worst"], s["p5"]
    (2.0, 3.0, 2.9)
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or len(x) == 0 or not np.all(np.isfinite(x)):
        raise InputError(f"a distribution needs one finite value per world, got {values!r}")
    if which not in ("lower", "higher", None):
        raise InputError(f"direction {which!r}: expected 'lower', 'higher' or None")
    mean = float(x.mean())
    if len(x) > 1:
        half = float(_scipy_stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    else:
        half = 0.0
    out = {"n": int(len(x)), "mean": mean, "lo": mean - half, "hi": mean + half,
           "p5": None, "worst": None, "min": float(x.min()), "max": float(x.max())}
    if which == "lower":
        out["p5"], out["worst"] = float(np.percentile(x, 95)), out["max"]
    elif which == "higher":
        out["p5"], out["worst"] = float(np.percentile(x, 5)), out["min"]
    return out
