"""One numba compiler across processes: a file lock around numba's own compiler lock.

numba caches compiled kernels on disk (``cache=True``, under ``NUMBA_CACHE_DIR``), but
that cache is not safe for concurrent writers: two processes compiling the same kernel
at once can leave an index whose next load crashes the process. Within one process
numba serialises every compilation, including the cache lookup before it and the cache
write after it, under its global compiler lock, and announces that lock through its
event API (``numba.core.event``, kind ``"numba:compiler_lock"``, started before the lock
is taken and ended after it is released). :func:`install` adds a listener that holds an
exclusive ``fcntl.flock`` on one lock file while the outermost compiler lock is held, so
every process that installs it looks up, compiles and writes the cache one at a time.

Processes that run side by side -- the bench's pool workers and the plugin children --
install it at start-up; a cache hit then costs one uncontended lock, and a kernel is
compiled once and loaded by the others instead of compiled by all.

This module offers :func:`lock_path` and :func:`install`.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import threading
from pathlib import Path

#: Name of the lock file in the numba cache folder.
LOCK_NAME = ".dancebench-compile.lock"

_INSTALLED = {}


def lock_path():
    """The lock file: in ``NUMBA_CACHE_DIR``, or the temporary folder when it is unset."""
    folder = os.environ.get("NUMBA_CACHE_DIR") or tempfile.gettempdir()
    return Path(folder) / LOCK_NAME


class _FileLockListener:
    """numba event listener: the flock is held from the outermost start to its end.

    A virtual subclass of ``numba.core.event.Listener`` (registered by :func:`install`, so
    that importing this module does not import numba).
    """

    def __init__(self, path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        self._depth = 0
        self._guard = threading.Lock()

    def notify(self, event):
        """Dispatch a numba event to :meth:`on_start` or :meth:`on_end`."""
        (self.on_start if event.is_start else self.on_end)(event)

    def on_start(self, event):
        """Take the file lock unless this process already holds it."""
        with self._guard:
            if self._depth == 0:
                fcntl.flock(self._fd, fcntl.LOCK_EX)
            self._depth += 1

    def on_end(self, event):
        """Release the file lock when the outermost compiler lock is released."""
        with self._guard:
            self._depth -= 1
            if self._depth == 0:
                fcntl.flock(self._fd, fcntl.LOCK_UN)


def install():
    """Serialise this process's numba compilations with every other process that calls it.

    Idempotent; imports numba, so call it where numba is used anyway.

    Returns
    -------
    pathlib.Path
        The lock file.
    """
    path = lock_path()
    if path not in _INSTALLED:
        from numba.core import event

        event.Listener.register(_FileLockListener)
        listener = _FileLockListener(path)
        event.register("numba:compiler_lock", listener)
        _INSTALLED[path] = listener
    return path
