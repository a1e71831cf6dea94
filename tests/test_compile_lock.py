"""dancebench.compile_lock: numba compilations wait for, and release, the shared file lock."""

import fcntl
import multiprocessing
import os
import sys
import time
from pathlib import Path

import pytest

from dancebench import compile_lock

KERNELS = '''
import numba

@numba.njit(cache=True)
def inner(x):
    return x + 1

@numba.njit(cache=True)
def outer(x):
    return inner(x) * 2
'''


def _compile_in_child(folder):
    """Install the lock, say so, compile two nested cached kernels, say so."""
    os.environ["NUMBA_CACHE_DIR"] = folder
    sys.path.insert(0, folder)
    compile_lock.install()
    Path(folder, "ready").touch()
    import kernels_for_lock_test as k

    assert k.outer(1) == 4
    free = _lock_is_free(compile_lock.lock_path())
    Path(folder, "done").write_text(str(free))


def _lock_is_free(path):
    """True when another open file description can take the lock at once."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    finally:
        os.close(fd)
    return True


def _wait_for(path, timeout_s=120.0):
    end = time.monotonic() + timeout_s
    while not path.exists():
        if time.monotonic() > end:
            pytest.fail(f"{path} did not appear within {timeout_s} s")
        time.sleep(0.05)


def test_a_compilation_waits_for_the_lock_and_releases_it(tmp_path):
    (tmp_path / "kernels_for_lock_test.py").write_text(KERNELS)
    fd = os.open(tmp_path / compile_lock.LOCK_NAME, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)  # another process is compiling
    child = multiprocessing.get_context("spawn").Process(target=_compile_in_child,
                                                          args=(str(tmp_path),))
    child.start()
    try:
        _wait_for(tmp_path / "ready")
        time.sleep(1.0)
        assert not (tmp_path / "done").exists()  # blocked on the lock, not compiled
        fcntl.flock(fd, fcntl.LOCK_UN)
        child.join(120)
    finally:
        os.close(fd)
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0
    assert (tmp_path / "done").read_text() == "True"  # nested compiles released it
    assert list((tmp_path).rglob("*.nbi"))  # the kernels went to this cache


def test_the_lock_lives_in_the_numba_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert compile_lock.lock_path() == tmp_path / compile_lock.LOCK_NAME
