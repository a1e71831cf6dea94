"""Which figure is danced when: figures placed on the detected beats of new music.

Schedule. Figures start on beats. At the current beat the genre of the music there
(the window whose centre is nearest) picks the figure: the figures of that genre in
turn. The figure spans its number of beats at the *local* tempo: its ``k``-th beat is
the ``k``-th detected beat after its start (beyond the last detected beat the last
inter-beat interval is repeated).

Metrical level. A beat tracker may lock to half or double the tempo a figure was
learnt at. Each figure is therefore danced at the metrical level closest to its
training tempo: when the detected tempo over the figure's span is below
``fig.bpm / LEVEL_SWITCH`` the figure's beats are half-beats (midpoints between
detected beats); above ``fig.bpm * LEVEL_SWITCH`` they are every other detected beat.
``LEVEL_SWITCH = sqrt(2)`` leaves a track that slows down or speeds up by up to 41 %
on its detected beats. Beat positions are counted in (fractional) detected-beat units,
so every figure still starts where the previous one ended, on a beat of its level.

Genre changes. With ``switch="boundary"`` (the paper's behaviour) a genre change takes
effect at the next figure boundary; with ``switch="beat"`` (the default, the documented
transition) a figure is cut at the first beat whose genre differs and the new one starts
there.

Unknown music. When the genre at a beat is ``"unknown"`` or has no figure, the avatar
idles for one beat and asks again at the next beat; the timeline shows figure
``"idle"``. Fewer than two detected beats make the whole track idle.

``timeline.csv`` has the header ``start_s,end_s,figure,genre,bpm``, one row per
scheduled figure or idle beat.

Offers :class:`Entry`, :func:`schedule`, :func:`time_at`, :func:`write_timeline` and
:func:`read_timeline`.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dancebench.errors import InputError
from dancebench.files import atomic_write, read_csv

IDLE = "idle"
UNKNOWN = "unknown"
SWITCH_MODES = ("boundary", "beat")
TIMELINE_COLUMNS = ["start_s", "end_s", "figure", "genre", "bpm"]
#: Tempo ratio beyond which a figure is danced at half or double the detected beat rate.
LEVEL_SWITCH = np.sqrt(2.0)


@dataclass(frozen=True)
class Entry:
    """One row of ``timeline.csv``: a figure (or idle hold) between two beats."""

    start_s: float
    end_s: float
    figure: str
    genre: str
    bpm: float


def _genre_lookup(windows):
    """Function ``t -> genre`` of the window whose centre is nearest ``t``."""
    if not windows:
        return lambda t: UNKNOWN
    centres = np.array([(w[0] + w[1]) / 2 for w in windows])
    order = np.argsort(centres)
    centres, genres = centres[order], [windows[i][2] for i in order]

    def genre_at(t):
        k = int(np.searchsorted(centres, t))
        if k == len(centres) or (k > 0 and t - centres[k - 1] <= centres[k] - t):
            k -= 1
        return genres[k]

    return genre_at


def time_at(beats, pos):
    """Time of fractional beat positions, extrapolating with the end intervals.

    Examples
    --------
    >>> import numpy as np
    >>> time_at(np.array([1.0, 1.5, 2.0]), [0.5, 3.0])
    array([1.25, 2.5 ])
    """
    pos = np.asarray(pos, dtype=float)
    idx = np.arange(len(beats))
    first, last = beats[1] - beats[0], beats[-1] - beats[-2]
    return np.where(pos < 0, beats[0] + pos * first,
                    np.where(pos > idx[-1], beats[-1] + (pos - idx[-1]) * last,
                             np.interp(pos, idx, beats)))


def _level(beats, pos, fig):
    """Detected beats per figure beat: 0.5, 1 or 2 (module docstring)."""
    times = time_at(beats, pos + np.arange(fig.beats + 1))
    ratio = 60.0 * fig.beats / (times[-1] - times[0]) / fig.bpm
    return 0.5 if ratio < 1 / LEVEL_SWITCH else 2.0 if ratio > LEVEL_SWITCH else 1.0


def schedule(figures, beat_times, windows, duration_s, *, switch="beat"):
    """Place figures on the beats (see the module docstring).

    Parameters
    ----------
    figures : list of FigureModel
    beat_times : np.ndarray [shape=(B,)]
        Detected beats in seconds.
    windows : list of tuple
        ``(start_s, end_s, genre, ...)`` genre per window.
    duration_s : float
        Length of the track.
    switch : str
        ``"boundary"`` or ``"beat"``.

    Returns
    -------
    plan : list of tuple
        ``(Entry, figure or None, times of the entry's n + 1 figure beats)``.
    """
    if switch not in SWITCH_MODES:
        raise InputError(f"switch={switch!r} is not one of {SWITCH_MODES}")
    beats = np.sort(np.asarray(beat_times, dtype=float))
    beats = beats[beats < duration_s]
    if len(beats) < 2:
        return [(Entry(0.0, float(duration_s), IDLE, UNKNOWN, 0.0), None,
                 np.array([0.0, float(duration_s)]))]
    genre_at = _genre_lookup(windows)
    by_genre, turn = {}, {}
    for fig in figures:
        by_genre.setdefault(fig.genre, []).append(fig)
    plan, pos = [], 0.0
    while pos <= len(beats) - 1 and time_at(beats, pos) < duration_s:
        genre = genre_at(float(time_at(beats, pos)))
        options = by_genre.get(genre)
        if options:
            fig = options[turn.get(genre, 0) % len(options)]
            turn[genre] = turn.get(genre, 0) + 1
            n, step = fig.beats, _level(beats, pos, fig)
            if switch == "beat":
                later = time_at(beats, pos + step * np.arange(1, n))
                cut = [k + 1 for k, t in enumerate(later)
                       if t < beats[-1] and genre_at(float(t)) != genre]
                n = cut[0] if cut else n
            name = fig.name
        else:
            fig, n, step, name = None, 1, 1.0, IDLE
        times = time_at(beats, pos + step * np.arange(n + 1))
        plan.append((Entry(float(times[0]), float(times[-1]), name, genre,
                           float(60.0 * n / (times[-1] - times[0]))), fig, times))
        pos += step * n
    return plan


def write_timeline(path, timeline):
    """Write ``timeline.csv`` atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TIMELINE_COLUMNS)
    for e in timeline:
        w.writerow([f"{e.start_s:.4f}", f"{e.end_s:.4f}", e.figure, e.genre, f"{e.bpm:.3f}"])
    atomic_write(path, lambda tmp: Path(tmp).write_text(buf.getvalue()))


def read_timeline(path):
    """Read ``timeline.csv`` into a list of :class:`Entry`."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: timeline not found; run `dancebench synthesize`")
    rows = read_csv(path, TIMELINE_COLUMNS, "timeline")
    try:
        return [Entry(float(a), float(b), f, g, float(bpm)) for a, b, f, g, bpm in rows]
    except ValueError:
        raise InputError(f"{path}: rows must be start_s, end_s, figure, genre, bpm") from None
