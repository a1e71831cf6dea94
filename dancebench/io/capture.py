"""A capture folder read back against the take it claims to be of (``capture.json``).

``dancebench capture`` records in ``capture.json`` the :func:`~dancebench.io.meta.take_id`
of its take (the sha256 of ``take.json``, which lists the sha256 of every file), the
marker names of its ``body.json`` and its frame count. :func:`check_capture` refuses a
capture whose record disagrees with the take it is handed, so captures swapped between
takes, or a take whose ``body.json`` changed after the capture, are errors naming both
folders instead of a model trained on the wrong motion. A capture without
``capture.json`` (angles from elsewhere) is checked by its array shape alone, by the
caller.
"""

from __future__ import annotations

from pathlib import Path

from dancebench.errors import InputError
from dancebench.files import read_json, short_repr
from dancebench.io.meta import take_id


def check_capture(capture_dir, take):
    """Refuse a capture that is not of ``take`` (a :class:`~dancebench.io.Take`).

    Parameters
    ----------
    capture_dir : path-like
        Output folder of ``dancebench capture``.
    take : dancebench.io.Take

    Returns
    -------
    record : dict or None
        The parsed ``capture.json``, or None when the folder has none.

    Raises
    ------
    InputError
        ``capture.json`` is malformed, incomplete, or of another take, body or length.
    """
    path = Path(capture_dir) / "capture.json"
    if not path.exists():
        return None
    record = read_json(path, "capture record (written by `dancebench capture`)")
    if not isinstance(record, dict):
        raise InputError(f"{path}: a JSON {type(record).__name__}, expected the object "
                         "`dancebench capture` writes")
    again = f"; capture the take again: `dancebench capture {take.path} --out DIR`"
    if record.get("status") != "complete":
        raise InputError(f"{path}: status {short_repr(record.get('status'))}, expected "
                         "'complete'" + again)
    recorded = record.get("take_id")
    if recorded is not None and recorded != take_id(take.path):
        raise InputError(f"{path}: a capture of take {short_repr(record.get('take'))} (id "
                         f"{short_repr(recorded)}), not of {take.path} (id "
                         f"{take_id(take.path)}); give each --take its own --capture, in "
                         "the same order")
    markers = record.get("markers")
    names = [m.name for m in take.body.markers]
    if markers is not None and markers != names:
        raise InputError(f"{path}: tracked the markers {short_repr(markers)}, but "
                         f"{take.path / 'body.json'} has {short_repr(names)}" + again)
    if record.get("n_frames", take.n_frames) != take.n_frames:
        raise InputError(f"{path}: {short_repr(record['n_frames'])} frames, the take has "
                         f"{take.n_frames}" + again)
    return record
