"""Leaderboards: every tracker and beat tracker, ours and the plugins, ranked over the worlds.

One table per stage and score (:data:`BOARDS`). An entrant's value in a world is its
score averaged over the recordings of that stage (the test takes for tracking; every
analysed recording for beats); a world where it lacks a recording ours has (it failed
there) counts as missing, so the ``worlds`` column says on how many of the family's
worlds it ran through. Over those worlds: the mean with its 95 % Student-t interval and
the worst world (:func:`dancebench.bench.stats.summarise`), ranked by the mean from the
better end. Report seeds only, as every distribution of the report.

Offers :data:`BOARDS`, :func:`board_values` and :func:`leaderboard_section`.
"""

from __future__ import annotations

import math

import numpy as np

from dancebench.bench.formats import fmt, fmt_interval
from dancebench.bench.report import Section, Table
from dancebench.bench.stats import summarise

#: ``(stage title, metric prefix, metric, label, better end)`` of each board.
BOARDS = (
    ("tracking", "tracking", "mpjpe_mm", "MPJPE (mm)", "lower"),
    ("tracking", "tracking", "angle_error_deg", "joint angle error (deg)", "lower"),
    ("beats", "audio", "f_measure", "beat F-measure", "higher"),
    ("beats", "audio", "acc1", "tempo Acc1", "higher"),
)


def _entries(metrics, prefix, metric):
    """``{entrant: {subject: value}}`` of one world's metrics for one board."""
    out = {}
    for name, value in metrics.items():
        parts = name.split(".")
        if parts[0] != prefix or parts[-1] != metric or not isinstance(value, int | float):
            continue
        if prefix == "tracking" and len(parts) == 4 and parts[1].endswith("-test"):
            out.setdefault(parts[2], {})[parts[1]] = float(value)
        elif prefix == "audio" and len(parts) in (3, 4):
            who = "ours" if len(parts) == 3 else parts[2]
            out.setdefault(who, {})[parts[1]] = float(value)
    return out


def board_values(worlds, prefix, metric):
    """Per entrant, its per-world value (recording mean), NaN where it missed a recording.

    Parameters
    ----------
    worlds : dict
        ``{label: flat metrics}`` of the family's worlds.
    prefix, metric : str
        As in :data:`BOARDS`.

    Returns
    -------
    dict
        ``{entrant: [value per world]}``.
    """
    per_world = [_entries(m, prefix, metric) for m in worlds.values()]
    entrants = sorted({e for w in per_world for e in w})
    out = {}
    for e in entrants:
        values = []
        for w in per_world:
            subjects = set().union(*w.values()) if w else set()
            mine = w.get(e, {})
            ok = subjects and set(mine) >= subjects and all(math.isfinite(v)
                                                            for v in mine.values())
            values.append(float(np.mean(list(mine.values()))) if ok else math.nan)
        out[e] = values
    return out


def _rows(values, label, which):
    stats = {e: summarise([x for x in v if math.isfinite(x)], which)
             for e, v in values.items() if any(math.isfinite(x) for x in v)}
    order = sorted(stats, key=lambda e: stats[e]["mean"] * (1 if which == "lower" else -1))
    n = max((len(v) for v in values.values()), default=0)
    rows = [[rank, e, f"{stats[e]['n']}/{n}",
             fmt_interval(stats[e]["mean"], stats[e]["lo"], stats[e]["hi"], label),
             fmt(stats[e]["worst"], label)] for rank, e in enumerate(order, 1)]
    rows += [["-", e, f"0/{n}", "failed on every world", "-"] for e in values if e not in stats]
    return rows


def leaderboard_section(doc):
    """The report section of every board over the family's worlds of a bench ``doc``."""
    tables = []
    for stage, prefix, metric, label, which in BOARDS:
        values = board_values(doc["worlds"], prefix, metric)
        if values:
            tables.append(Table(["rank", "entrant", "worlds", f"{label}: mean [95 % interval]",
                                 "worst world"], _rows(values, f"{prefix}.x.{metric}", which),
                                f"{stage}: {label}"))
    text = ("Every tracker and beat tracker on the same recordings of every world: ours "
            "(apf, triangulate; ours) beside each plugin (dancebench plugins). A world's "
            "value is the mean over the test takes (tracking) or the analysed recordings "
            "(beats); a world where an entrant failed on a recording is not counted "
            "(worlds column). Ranked by the mean; the interval is Student's t over the "
            "worlds.")
    return Section("Leaderboards", text, tables)
