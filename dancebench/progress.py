"""Progress bars that redraw on a terminal and stay quiet in a log file.

On a terminal a bar redraws at most ten times a second (tqdm's default); written to a
file or a pipe (a CI log, ``nohup``), where every redraw is a new line, it writes at most
once every ``LOG_INTERVAL_S``. Offers :func:`progress_bar`.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

LOG_INTERVAL_S = 30.0


def progress_bar(*, total, desc, disable=False, **options):
    """A :class:`tqdm.tqdm` on stderr that does not flood a non-terminal stream.

    Parameters
    ----------
    total : int
        Units of work.
    desc : str or None
        Label.
    disable : bool
        No bar at all.
    **options
        Further :class:`tqdm.tqdm` options (``unit``, ``leave`` ...).

    Returns
    -------
    bar : tqdm.tqdm
    """
    interactive = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, disable=disable, file=sys.stderr,
                mininterval=0.1 if interactive else LOG_INTERVAL_S,
                maxinterval=10.0 if interactive else 10 * LOG_INTERVAL_S, **options)
