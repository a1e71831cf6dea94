"""Development and report seeds: the one place that says which worlds tune and which report.

Every rule, threshold and setting of the system is tuned on *development* seeds only;
``make bench``, CI and every number in a report are measured on *report* seeds. The two
ranges are disjoint, so a number in a report was never a target while tuning.

- :data:`DEV_SEEDS` -- ``range(0, 10000)``, for tuning and studies.
- :data:`REPORT_FIRST` -- the first report seed; report seeds are ``REPORT_FIRST`` and up.
- :func:`report_seeds` -- ``n`` consecutive report seeds.
- :func:`check_report_seeds` -- refuse development seeds where a report is made.
"""

from __future__ import annotations

from dancebench.errors import InputError

DEV_SEEDS = range(0, 10_000)
REPORT_FIRST = 10_000


def report_seeds(n, *, first=REPORT_FIRST):
    """``n`` consecutive report seeds from ``first``.

    Parameters
    ----------
    n : int
        Number of worlds, >= 1.
    first : int
        First seed, a report seed (>= :data:`REPORT_FIRST`).

    Returns
    -------
    list of int

    Examples
    --------
    >>> report_seeds(3)
    [10000, 10001, 10002]
    """
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise InputError(f"number of worlds {n!r}: expected a whole number >= 1")
    check_report_seeds([first])
    return list(range(int(first), int(first) + int(n)))


def check_report_seeds(seeds, *, allow_dev=False):
    """Refuse development seeds where a report is made.

    Parameters
    ----------
    seeds : sequence of int
    allow_dev : bool
        Accept development seeds too (a study while tuning, never a report or a gate).

    Raises
    ------
    InputError
        A seed is negative, not a whole number, or a development seed without ``allow_dev``.
    """
    for seed in seeds:
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise InputError(f"seed {seed!r}: expected a whole number >= 0")
        if seed in DEV_SEEDS and not allow_dev:
            raise InputError(f"seed {seed} is a development seed (0-{DEV_SEEDS[-1]}); reports "
                             f"and gates use report seeds >= {REPORT_FIRST} (pass --dev to "
                             "study a development seed)")
