"""One formatting rule per unit, keyed on a metric's name or a table column's header.

Every number a report, the summary or ``dancebench diff`` prints goes through
:func:`fmt`, so one unit reads the same everywhere (issue 20):

=========  =================================================  ====================
unit       recognised by                                      shown as
=========  =================================================  ====================
``mm``     name ends ``_mm`` (or ``_mm_...``); header ``(mm)``  1 decimal
``deg``    ``_deg`` in the name; header ``(deg)``               2 decimals
``bpm``    name ends ``_bpm`` or ``.bpm``; header ``BPM``       1 decimal
``time``   name ends ``_s`` or ``_ms``; header ``(s)``/``(ms)``  3 significant digits
``rate``   everything else (rates, shares, scores, counts)    3 significant digits
=========  =================================================  ====================

Python ``int`` cells (counts in a table) are printed whole, NaN as ``n/a``. An interval
is ``mean [lo, hi]`` (:func:`fmt_interval`), a change carries its sign (:func:`fmt_delta`).

- :data:`UNITS` -- ``(pattern, unit)`` by metric name, first match wins.
- :func:`unit` -- the unit of a metric name or column header.
- :func:`fmt`, :func:`fmt_interval`, :func:`fmt_delta` -- the strings.
"""

from __future__ import annotations

import fnmatch
import math

#: Metric-name patterns (fnmatch over the dotted name) to units; first match wins.
UNITS = (
    ("*frames_over_*", "rate"), ("*_mm", "mm"), ("*_mm_*", "mm"), ("*_deg", "deg"),
    ("*_deg_*", "deg"), ("*_deg/*", "deg"), ("*_bpm", "bpm"), ("*.bpm", "bpm"),
    ("*_ms", "time"), ("*_s", "time"),
)
#: Column-header fragments to units, for the tables of a world's sections.
HEADER_UNITS = (("(mm)", "mm"), ("(deg)", "deg"), ("bpm", "bpm"), ("(ms)", "time"),
                ("(s)", "time"))
DECIMALS = {"mm": 1, "deg": 2, "bpm": 1}  # the other units: 3 significant digits


def unit(label):
    """The unit of a dotted metric name or a table column header.

    Examples
    --------
    >>> unit("tracking.salsa-test.apf.mpjpe_mm"), unit("angle (deg)"), unit("audio.x.acc1")
    ('mm', 'deg', 'rate')
    """
    label = str(label)
    if "." in label and " " not in label:
        for pattern, which in UNITS:
            if fnmatch.fnmatchcase(label, pattern):
                return which
        return "rate"
    low = label.lower()
    for fragment, which in HEADER_UNITS:
        if fragment in low:
            return which
    return "rate"


def _significant(x, digits=3):
    if abs(x) >= 10 ** digits:
        return f"{x:.0f}"
    return f"{x:#.{digits}g}".rstrip(".")


def fmt(value, label=""):
    """A number as its unit's rule says; anything else as ``str``.

    Examples
    --------
    >>> fmt(3.7523, "tracking.a.apf.mpjpe_mm"), fmt(1.6551, "x.angle_error_deg")
    ('3.8', '1.66')
    >>> fmt(0.92018, "audio.a.f_measure"), fmt(158.11, "audio.a.estimated_bpm"), fmt(32618)
    ('0.920', '158.1', '32618')
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return "n/a" if value != value else str(value)
    which = unit(label)
    if which in DECIMALS:
        return f"{value:.{DECIMALS[which]}f}"
    return _significant(value)


def fmt_interval(mean, lo, hi, label=""):
    """``mean [lo, hi]`` in the unit's rule; the mean alone when the interval is a point.

    Examples
    --------
    >>> fmt_interval(3.75, 3.6, 3.9, "x.mpjpe_mm")
    '3.8 [3.6, 3.9]'
    """
    if lo is None or hi is None or (lo == mean == hi):
        return fmt(mean, label)
    return f"{fmt(mean, label)} [{fmt(lo, label)}, {fmt(hi, label)}]"


def fmt_delta(delta, label=""):
    """A change with its sign (``+0.4``, ``-0.010``), in the unit's rule.

    Examples
    --------
    >>> fmt_delta(0.375, "x.mpjpe_mm"), fmt_delta(-0.01, "x.f_measure")
    ('+0.4', '-0.0100')
    """
    if delta == 0:
        return "0"
    text = fmt(delta, label)
    return text if text.startswith(("-", "n/a")) else f"+{text}"
