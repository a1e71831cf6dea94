"""Small file helpers shared by every stage: atomic writes, hashes, checked JSON/TOML reads.

- :func:`atomic_write` -- write a file aside and rename it into place, so a reader never
  sees half a file and a failure leaves the old one (or none).
- :func:`sha256_file` -- hex digest of a file's bytes.
- :func:`check_input_file` -- refuse, before anything opens it, an input that is missing,
  is not a regular file (a FIFO would block the reader, a device such as ``/dev/zero``
  never ends) or is larger than a limit.
- :func:`short_repr` -- a bad value, cut short for an error message.
- :func:`read_json`, :func:`read_toml` -- check, then parse a file, or raise one
  :class:`~dancebench.errors.InputError` naming the file and what it should have been.
- :func:`read_csv` -- check, then read a CSV table whose first row must be its header.
- :func:`links_outside`, :func:`refuse_links_outside` -- the entries of a folder that
  lead outside it (symbolic links to elsewhere), which the take reader refuses unless
  ``--allow-outside`` is given and the model readers always refuse (dancebench writes
  a model as one self-contained folder).

Symbolic links are followed: what counts is the file they lead to.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import stat
import tempfile
import tomllib
from pathlib import Path

from dancebench.errors import InputError

#: What to do about a link out of a model folder (the model readers refuse one).
MODEL_HINT = ("a model is one self-contained folder (dancebench writes no links): copy it "
              "whole, following links (cp -rL)")
#: Largest JSON or TOML file the readers parse (bytes): metadata, configs and metric files
#: are kilobytes; anything near this is not one of them.
MAX_TEXT_BYTES = 64 * 2**20


def atomic_write(path, data):
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path : path-like
    data : str, bytes or callable
        Text, bytes, or a function called with a temporary path (same folder, same
        suffix, so ``np.save`` or ``savefig`` keep their format) to write into.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    tmp = Path(tmp)
    try:
        if callable(data):
            data(tmp)
        else:
            tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o644)  # mkstemp makes the file private to its owner
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def sha256_file(path, *, chunk=1 << 20):
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def links_outside(folder, *, skip=()):
    """Entries below ``folder`` whose resolved path leaves it (symbolic links elsewhere).

    Parameters
    ----------
    folder : path-like
    skip : iterable of str
        Top-level names not to look into (``truth`` of a take: the system never opens it).

    Returns
    -------
    outside : list of (Path, Path)
        ``(entry, where it leads)``, sorted; empty when everything stays inside or
        ``folder`` is not a folder (its readers say so). A link to a folder is reported,
        not followed.
    """
    if not Path(folder).is_dir():
        return []
    root = Path(folder).resolve()
    found, stack = [], [Path(folder)]
    while stack:
        for entry in sorted(stack.pop().iterdir()):
            if entry.parent == Path(folder) and entry.name in skip:
                continue
            target = entry.resolve()
            if not target.is_relative_to(root):
                found.append((entry, target))
            elif entry.is_dir() and not entry.is_symlink():
                stack.append(entry)
    return sorted(found)


def refuse_links_outside(folder, what, hint, *, skip=(), error=InputError):
    """Raise ``error`` naming the first entry of :func:`links_outside`, if there is one.

    Parameters
    ----------
    folder : path-like
    what : str
        What the folder is (``"take"``, ``"model"``), for the message.
    hint : str
        What to do instead, for the message.
    skip : iterable of str
        As :func:`links_outside`.
    error : type
        The :class:`~dancebench.errors.InputError` subclass to raise.
    """
    outside = links_outside(folder, skip=skip)
    if outside:
        entry, target = outside[0]
        more = f" (and {len(outside) - 1} more)" if len(outside) > 1 else ""
        raise error(f"{entry}: leads outside the {what} folder {folder}, to {target}{more}; "
                    + hint)


def short_repr(value, limit=60):
    """``repr`` of a value read from a file, cut to ``limit`` characters for a message.

    Examples
    --------
    >>> short_repr("x" * 100, limit=10)
    "'xxxxxx..."
    """
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _kind(mode):
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_input_file(path, what="file", *, max_bytes=None):
    """Make sure ``path`` is a regular file of at most ``max_bytes`` before it is opened.

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for the error message.
    max_bytes : int, optional
        Largest accepted size; None accepts any size.

    Returns
    -------
    size : int
        The file's size in bytes.

    Raises
    ------
    InputError
        The file is missing, unreadable to ``stat``, not a regular file, or too large.
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except OSError as err:
        raise InputError(f"{path}: cannot access the {what} ({err.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{path}: is {_kind(info.st_mode)}, expected the {what} as a "
                         "regular file")
    if max_bytes is not None and info.st_size > max_bytes:
        raise InputError(f"{path}: {info.st_size} bytes, more than the {max_bytes} a {what} "
                         "may have (is it the right file?)")
    return info.st_size


def _read_text(path, what, max_bytes):
    check_input_file(path, what, max_bytes=max_bytes)
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as err:
        raise InputError(f"{path}: cannot read the {what} ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise InputError(f"{path}: not UTF-8 text ({err}); expected a {what}") from None


def _parse(path, what, max_bytes, loads, language):
    """Checked text of ``path`` parsed by ``loads``; parse failures become InputError."""
    path = Path(path)
    text = _read_text(path, what, max_bytes)
    try:
        return loads(text)
    except RecursionError:
        raise InputError(f"{path}: nested too deeply to parse; expected a {what}") from None
    except ValueError as err:  # a decode error, or an integer beyond Python's digit limit
        raise InputError(f"{path}: not valid {language} ({err}); expected a {what}") from None


def read_json(path, what="file", *, max_bytes=MAX_TEXT_BYTES):
    """Parse a JSON file.

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for the error message (``"body file"``, ``"baseline"``).
    max_bytes : int
        Largest accepted file size (:func:`check_input_file`).

    Raises
    ------
    InputError
        The file is missing, not a regular file, too large, or is not JSON.
    """
    return _parse(path, what, max_bytes, json.loads, "JSON")


def read_toml(path, what="file", *, max_bytes=MAX_TEXT_BYTES):
    """Parse a TOML file; checks and errors as :func:`read_json`."""
    return _parse(path, what, max_bytes, tomllib.loads, "TOML")


def read_csv(path, header, what="table", *, max_bytes=MAX_TEXT_BYTES, error=InputError):
    r"""Read a CSV table whose first row is ``header``; checks as :func:`read_json`.

    Parameters
    ----------
    path : path-like
    header : sequence of str
        The expected first row, column names in order.
    what : str
        What the file is, for the error message (``"timeline"``).
    max_bytes : int
        Largest accepted file size (:func:`check_input_file`).
    error : type
        The :class:`~dancebench.errors.InputError` subclass to raise.

    Returns
    -------
    rows : list of list of str
        The rows after the header, as text.

    Raises
    ------
    InputError
        (as ``error``) The file is missing, not a regular file, too large, not UTF-8
        CSV text, or its header is not ``header``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = pathlib.Path(folder) / "beats.csv"
    ...     _ = path.write_text("time_s,strength\n0.5,1\n")
    ...     read_csv(path, ["time_s", "strength"])
    [['0.5', '1']]
    """
    path, header = Path(path), list(header)
    try:
        rows = list(csv.reader(io.StringIO(_read_text(path, what, max_bytes), newline="")))
    except csv.Error as err:
        raise error(f"{path}: not a CSV text file ({err}); expected a {what} with the "
                    f"columns {header}") from None
    except InputError as err:
        if isinstance(err, error):
            raise
        raise error(str(err)) from None
    if not rows or rows[0] != header:
        raise error(f"{path}: header {short_repr(rows[0]) if rows else None}, expected "
                    f"{header}")
    return rows[1:]
