"""The output-folder contract of every command, and interruptions that always win.

Every command that writes a folder (``capture``, ``analyze-audio``, ``train``,
``synthesize``, ``bench``, ``compare``, the model writers, the bench's stage cache) goes
through :class:`OutputDir` (docs/outputs.md):

- An existing non-empty target is refused unless ``force``; with ``force`` it is
  replaced whole, never merged, and only if dancebench made it: every folder it makes
  holds the marker file :data:`MARKER`. A folder without one is never deleted.
- The output is written into a fresh hidden sibling ``.NAME.tmp-PID-RANDOM`` and
  renamed into place only when the writer returned: the old folder is renamed aside
  (``.NAME.old-PID-RANDOM``), the new one renamed in, the old one deleted. Both renames
  run with SIGINT and SIGTERM blocked.
- An exception, Ctrl-C or SIGTERM (under :func:`signals_raise`) removes the hidden
  folder: the previous content under the target name is intact and nothing new is
  there. After a ``kill -9`` the hidden folders stay behind; the next run into the same
  parent removes those that carry the marker and name a process that no longer runs
  (an ``old`` one whose target is missing, a swap killed between its two renames, is
  put back instead).
- A folder name taken from a config must be a plain name (:func:`check_name`), so it
  cannot leave the folder it is written under.

Ctrl-C: :func:`signals_raise` makes SIGINT raise :class:`KeyboardInterrupt` and SIGTERM
:class:`Terminated`, and remembers that the signal came. Code that runs Python callbacks
from native code (ctypes callbacks of llvmlite, used by numba) can swallow the exception;
:func:`raise_if_interrupted`, called between units of work and before any output is
renamed into place, raises it again.

This module offers :data:`MARKER`, :class:`OutputDir`, :func:`check_name`,
:class:`Terminated`, :func:`signals_raise` and :func:`raise_if_interrupted`.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import shutil
import signal
import threading
from pathlib import Path

from dancebench.errors import OutputError

#: File inside every folder dancebench writes; ``--force`` deletes only folders holding it.
MARKER = ".dancebench"
_HIDDEN = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)-[0-9a-f]{8}$")
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received = []  # signals that arrived under signals_raise, newest last


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (raised like Ctrl-C, so the same clean-up runs)."""


def _alive(pid):
    """Whether process ``pid`` runs (on this machine)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _remove_stale(parent):
    """Delete (or put back) the hidden leftovers of killed runs in ``parent``."""
    try:
        names = [p for p in parent.iterdir() if p.name.startswith(".")]
    except OSError:
        return
    for path in names:
        match = _HIDDEN.match(path.name)
        if (match is None or _alive(int(match["pid"])) or path.is_symlink()
                or not (path / MARKER).is_file()):
            continue
        target = parent / match["name"]
        if match["kind"] == "old" and not target.exists():
            with contextlib.suppress(OSError):  # another run may have put it back first
                os.replace(path, target)  # a swap killed between its renames
        else:
            shutil.rmtree(path, ignore_errors=True)


def _check_writable(parent, out):
    """Refuse, before any work, an ``out`` whose nearest existing ancestor is unwritable."""
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{out}: cannot write under {parent} (not a writable folder); "
                          "choose another --out")


def _hidden(parent, name, kind):
    return parent / f".{name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"


@contextlib.contextmanager
def _signals_blocked():
    """Hold SIGINT and SIGTERM until the block ends (they are delivered then)."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class OutputDir:
    """A folder written whole or not at all: ``with OutputDir(out) as tmp: write into tmp``.

    The checks run when the object is made, so a command refuses a bad ``--out`` before
    any work, and again before the rename (the folder may have appeared meanwhile).

    Parameters
    ----------
    out : path-like
        The target folder.
    force : bool
        Replace an existing non-empty target (one dancebench made) whole.
    what : str
        What is written (``"capture"``, ``"model"``), for messages and the marker.
    inputs : sequence of path-like
        The command's inputs: a target that is one of them or holds one is refused, even
        with ``force`` (``train --out TAKE`` would replace its own take).

    Raises
    ------
    OutputError
        The target is not a folder name, is a file or a symbolic link, is not empty and
        ``force`` is not given, was not made by dancebench, or holds an input.
    """

    def __init__(self, out, *, force=False, what="output", inputs=()):
        self.out = Path(out)
        self.force, self.what = bool(force), what
        self._path = Path(os.path.abspath(self.out))
        self._tmp = None
        if self.out.name in ("", ".", "..") or not self._path.name:
            raise OutputError(f"{out}: not a folder name; give the {what} folder to write, "
                              "e.g. --out runs/NAME")
        real = Path(os.path.realpath(self._path))
        for item in inputs:
            item = Path(os.path.realpath(item))
            if item == real or real in item.parents:
                raise OutputError(f"{out}: holds the input {item}; writing the {what} there "
                                  "would delete it: choose another --out")
        self.check()
        _check_writable(self._path.parent, out)

    def check(self):
        """Refuse a target that may not be replaced (see the class docstring)."""
        out, path = self.out, self._path
        if path.is_symlink():
            raise OutputError(f"{out}: is a symbolic link; give the folder itself as --out")
        if not path.exists():
            return
        if not path.is_dir():
            raise OutputError(f"{out}: exists and is not a folder; choose another --out for "
                              f"the {self.what}")
        try:
            content = [p.name for p in path.iterdir() if p.name != MARKER]
        except OSError as err:
            raise OutputError(f"{out}: cannot list the folder ({err.strerror})") from None
        if not content:
            return
        if not self.force:
            raise OutputError(f"{out}: exists and is not empty; pass --force to replace it "
                              "whole, or choose another --out")
        if not (path / MARKER).is_file():
            raise OutputError(f"{out}: was not made by dancebench (no {MARKER} file inside), "
                              "so --force does not delete it; move it away yourself or "
                              "choose another --out")

    def __enter__(self):
        parent = self._path.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            _remove_stale(parent)
            self._tmp = _hidden(parent, self._path.name, "tmp")
            self._tmp.mkdir()
            (self._tmp / MARKER).write_text(json.dumps({"made_by": "dancebench",
                                                        "what": self.what}) + "\n")
        except OSError as err:
            self._discard()
            raise OutputError(f"{self.out}: cannot write under {parent} ({err.strerror}); "
                              "is the folder writable?") from None
        return self._tmp

    def __exit__(self, kind, error, traceback):
        if kind is not None:
            self._discard()
            return False
        try:
            raise_if_interrupted()
            self.check()
            self._swap()
        except BaseException:
            self._discard()
            raise
        return False

    def _discard(self):
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def _swap(self):
        path, old = self._path, None
        with _signals_blocked():
            try:
                if path.exists():
                    old = _hidden(path.parent, path.name, "old")
                    os.replace(path, old)
                os.replace(self._tmp, path)
            except OSError as err:
                if old is not None and not path.exists():
                    os.replace(old, path)
                raise OutputError(f"{self.out}: could not rename the finished {self.what} "
                                  f"into place ({err.strerror}); the old content is kept") from None
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def check_name(name, what):
    """Refuse a folder name from a config that is not a plain name inside its folder.

    Parameters
    ----------
    name : str
    what : str
        Where the name comes from, for the message (``"bench.toml: name"``).

    Raises
    ------
    OutputError
        Empty, absolute, with a path separator, ``.``/``..`` or starting with a dot.
    """
    if (not isinstance(name, str) or not name or name.startswith(".") or "/" in name
            or "\\" in name or "\0" in name):
        raise OutputError(f"{what} = {name!r}: expected a plain folder name (no '/', no "
                          "leading '.'); it names a folder inside --out")
    return name


def _raise(signum, frame):
    _received.append(signum)
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


@contextlib.contextmanager
def signals_raise():
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`Terminated` in this block.

    Outside the main thread (where Python cannot install handlers) it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _raise) for s in _SIGNALS}
    _received.clear()
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _received.clear()


def raise_if_interrupted():
    """Raise again a Ctrl-C or SIGTERM that arrived under :func:`signals_raise`.

    Raises
    ------
    KeyboardInterrupt or Terminated
        A signal came and its exception may have been swallowed.
    """
    if _received:
        raise Terminated() if _received[-1] == signal.SIGTERM else KeyboardInterrupt()
