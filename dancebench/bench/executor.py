"""Executors for independent units of work: a local process pool or Dask distributed.

Both run ``fn(item)`` for every item and return the results in item order, so a
benchmark gives identical numbers whichever executor runs it (each unit carries its
own seed; nothing depends on scheduling order).

- :func:`make_executor` -- ``"local"`` (a :class:`concurrent.futures.ProcessPoolExecutor`,
  the embedded default), ``"serial"`` (in-process, for debugging and tiny runs) or a
  Dask scheduler address such as ``"tcp://10.0.0.5:8786"``.
- :class:`Executor` -- the interface: ``map(fn, items, *, desc=None) -> list`` with a
  progress bar, and ``close()``; usable as a context manager.
- :func:`pool_size` -- the local pool's size from ``--workers``: at least 1 (0, negative or
  non-integer counts are refused), at most the cores of the machine (a larger count is
  clamped to them with a warning: more processes than cores only contend for them).

Every worker process (of the local pool, or of the Dask workers connected when the
executor starts) shares one numba compiler with the others on its machine
(:func:`dancebench.compile_lock.install`): numba's on-disk kernel cache is not safe for
concurrent writers, and the lock lets all units of a stage start at once instead of one
unit compiling alone first.

A local pool's workers end with their parent: on Linux each asks the kernel for SIGTERM
when the process that started it dies (``prctl(PR_SET_PDEATHSIG)``), so a bench killed by
``kill -9`` or by its caller's death leaves no idle worker behind.

Ctrl-C always wins: the local pool's workers start with SIGINT blocked (a terminal sends
it to the whole process group, and a worker inside numba's compiled code may swallow it), the
parent waits in short slices and checks :func:`dancebench.outdir.raise_if_interrupted`
between them, and on an interrupt it terminates the workers at once instead of waiting
for their units.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import warnings

from dancebench import compile_lock
from dancebench.errors import InputError, WorkerError
from dancebench.outdir import raise_if_interrupted
from dancebench.progress import progress_bar

#: How often (seconds) the parent looks for a swallowed Ctrl-C while units run.
POLL_S = 0.2
#: ``prctl`` option: the signal a process gets when its parent dies (Linux, prctl(2)).
PR_SET_PDEATHSIG = 1


def _start_worker(parent_pid):
    """Start-up of a local pool's worker: end with the parent, share numba's compiler."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        if os.getppid() != parent_pid:  # the parent died before the request was made
            os._exit(1)
    compile_lock.install()


def pool_size(workers):
    """Worker processes of a local pool for a ``--workers`` value (module docstring).

    Examples
    --------
    >>> pool_size(1)
    1
    >>> pool_size(None) == os.cpu_count()
    True
    """
    cores = os.cpu_count() or 1
    if workers is None:
        return cores
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers {workers!r}: expected a whole number >= 1 (the local "
                         f"pool's processes; this machine has {cores} cores)")
    if workers > cores:
        warnings.warn(f"--workers {workers} is more than this machine's {cores} cores; "
                      f"using {cores}", stacklevel=2)
        return cores
    return workers


def _connect(address, timeout_s):
    """A Dask client of the scheduler at ``address``, or an error within ``timeout_s``.

    ``distributed.Client`` honours its timeout while it cannot connect, but can wait much
    longer on a peer that accepts the connection and never answers; the connection is
    therefore made in a helper thread that is abandoned at the deadline.
    """
    from distributed import Client  # optional and heavy: only for --scheduler

    box = {}

    def connect():
        try:
            box["client"] = Client(address, timeout=f"{timeout_s}s")
        except BaseException as err:  # reported below, in the caller's thread
            box["error"] = err

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if "client" in box:
        return box["client"]
    why = box.get("error") or "no answer"
    raise InputError(f"cannot reach the Dask scheduler at {address!r} within {timeout_s:g} s "
                     f"({why}); start one with `dask scheduler` or drop --scheduler")


class Executor:
    """Runs ``fn`` over items and returns results in order.

    Parameters
    ----------
    kind : str
        ``"serial"``, ``"local"`` or ``"dask"``.
    workers : int or None
        Worker processes of the local pool (:func:`pool_size`; default: the CPU count).
    address : str or None
        Dask scheduler address (``kind="dask"``).
    progress : bool
        Show a progress bar per ``map``.
    timeout_s : float
        How long to wait for the Dask scheduler to answer.
    """

    def __init__(self, kind="local", *, workers=None, address=None, progress=True,
                 timeout_s=8.0):
        self.kind, self.workers, self.address, self.progress = kind, workers, address, progress
        self._pool = None
        self._client = None
        if kind == "local":
            ctx = multiprocessing.get_context("spawn")
            self._pool = cf.ProcessPoolExecutor(max_workers=pool_size(workers), mp_context=ctx,
                                                initializer=_start_worker,
                                                initargs=(os.getpid(),))
        elif kind == "dask":
            self._client = _connect(address, timeout_s)
            self._client.run(compile_lock.install)
        elif kind != "serial":
            raise InputError(f"executor kind {kind!r} not one of 'serial', 'local', 'dask'")

    def map(self, fn, items, *, desc=None):
        """Apply ``fn`` to every item; results in item order.

        The first failure is re-raised after the other units have finished or been
        cancelled, so nothing is left running; a worker process that dies raises
        :class:`~dancebench.errors.WorkerError`.
        """
        items = list(items)
        bar = progress_bar(total=len(items), desc=desc,
                           disable=not self.progress or not items, leave=False)
        try:
            if self.kind == "serial":
                out = []
                for item in items:
                    out.append(fn(item))
                    raise_if_interrupted()
                    bar.update()
                return out
            if self.kind == "local":
                try:
                    return self._map_local(fn, items, bar)
                except KeyboardInterrupt:
                    self._terminate()
                    raise
                except cf.process.BrokenProcessPool:
                    raise WorkerError(
                        f"a worker process died during {desc or 'a unit of work'} (killed by "
                        "the system, e.g. out of memory, or crashed in a native library); "
                        "finished units are kept, so the same command resumes; --workers 1 "
                        "needs the least memory") from None
            from distributed import as_completed  # optional and heavy: only for --scheduler

            futures = self._client.map(fn, items, pure=False)
            try:
                for _ in as_completed(futures):
                    raise_if_interrupted()
                    bar.update()
            except KeyboardInterrupt:
                self._client.cancel(futures)
                raise
            return self._client.gather(futures)
        finally:
            bar.close()

    def _map_local(self, fn, items, bar):
        """Submit every item to the pool; wait in slices of :data:`POLL_S`."""
        # Workers start on submit; with SIGINT blocked here they start with it blocked (the
        # mask survives exec), so a terminal's Ctrl-C, sent to the whole process group, is
        # acted on by the parent alone, even while a worker is still starting up.
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            futures = [self._pool.submit(fn, item) for item in items]
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        pending = set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=POLL_S,
                                    return_when=cf.FIRST_COMPLETED)
            raise_if_interrupted()
            if done:
                bar.update(len(done))
        return [f.result() for f in futures]

    def _terminate(self):
        """Kill the pool's workers now: after Ctrl-C no unit may run on to its end."""
        # ProcessPoolExecutor has no public way to stop running units before Python 3.14.
        for process in list((self._pool._processes or {}).values()):
            process.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None

    def close(self):
        """Release the pool or the client connection."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._client is not None:
            self._client.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def make_executor(scheduler=None, *, workers=None, progress=True):
    """An executor from a command-line ``--scheduler`` value.

    Parameters
    ----------
    scheduler : str or None
        ``None`` or ``"local"``: a local process pool; ``"serial"``: in-process; anything
        else: the address of a Dask distributed scheduler.
    workers : int or None
        Size of the local pool.
    progress : bool
        Show progress bars.
    """
    if scheduler in (None, "local"):
        return Executor("local", workers=workers, progress=progress)
    if scheduler == "serial":
        return Executor("serial", progress=progress)
    return Executor("dask", address=scheduler, progress=progress)
