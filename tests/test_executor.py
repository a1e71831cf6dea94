import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from outdir_fixtures import env

from dancebench.bench.executor import Executor, make_executor, pool_size
from dancebench.errors import InputError, WorkerError


def _seeded_sum(seed):
    """A unit of work whose result depends only on its own seed."""
    return float(np.random.default_rng(seed).normal(size=1000).sum())


def _dies(code):
    """A unit of work whose process dies, as one killed for memory does."""
    os._exit(code)


def _lock_installed(_):
    """The lock file this worker's numba compilations are serialised on, if any."""
    from dancebench import compile_lock

    return [str(p) for p in compile_lock._INSTALLED]


def test_local_pool_matches_serial():
    seeds = list(range(6))
    with make_executor("serial", progress=False) as ex:
        serial = ex.map(_seeded_sum, seeds)
    with make_executor("local", workers=2, progress=False) as ex:
        local = ex.map(_seeded_sum, seeds)
    assert serial == local


def test_dask_cluster_matches_local_pool():
    distributed = pytest.importorskip("distributed")
    seeds = list(range(6))
    with make_executor("serial", progress=False) as ex:
        expected = ex.map(_seeded_sum, seeds)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with make_executor(cluster.scheduler_address, progress=False) as ex:
            got = ex.map(_seeded_sum, seeds)
    assert got == expected


def test_unknown_kind_and_unreachable_scheduler():
    with pytest.raises(InputError, match="not one of 'serial', 'local', 'dask'"):
        Executor("threads")
    with pytest.raises(InputError, match="cannot reach the Dask scheduler"):
        Executor("dask", address="tcp://127.0.0.1:1", timeout_s=1)


def test_worker_counts_are_checked_and_clamped_to_the_cores():
    for bad in (0, -1, 2.5, True, "2"):
        with pytest.raises(InputError, match=r"--workers .*: expected a whole number >= 1"):
            pool_size(bad)
    cores = os.cpu_count()
    with pytest.warns(UserWarning, match=f"more than this machine's {cores} cores"):
        assert pool_size(cores + 1) == cores
    assert pool_size(None) == cores and pool_size(1) == 1


def test_a_silent_scheduler_is_named_with_the_timeout():
    pytest.importorskip("distributed")
    with socket.socket() as silent:  # accepts connections, never answers
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        with pytest.raises(InputError, match=f"{address}.* within 2 s"):
            Executor("dask", address=address, timeout_s=2)


@pytest.mark.smoke
def test_dask_runs_bench_units_like_the_local_pool(tmp_path):
    """A real stage unit (world generation + capture) gives identical files on Dask."""
    distributed = pytest.importorskip("distributed")
    from dancebench.bench.cache import stage_key
    from dancebench.bench.units import capture_unit, generate_unit
    from dancebench.capture.config import CaptureConfig

    options = {"duration_s": 0.5, "width": 160, "height": 120, "n_cameras": 3}
    key = stage_key("generate", options=options)
    results = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        for name, scheduler in (("local", "local"), ("dask", cluster.scheduler_address)):
            root = tmp_path / name
            with make_executor(scheduler, workers=2, progress=False) as ex:
                gen = (str(root), False, key, "random", "smoke", 3, options)
                (take, _), = ex.map(generate_unit, [gen])
                cap = (str(root), False, "k", str(take / "data"), CaptureConfig(), None)
                (entry, _), = ex.map(capture_unit, [cap])
            results[name] = ((take / "data" / "truth" / "angles.npy").read_bytes(),
                             (entry / "angles.npy").read_bytes())
    assert results["local"] == results["dask"]


def test_a_dying_worker_is_a_clear_error():
    with make_executor("local", workers=1, progress=False) as ex:
        with pytest.raises(WorkerError, match="worker process died during capture"):
            ex.map(_dies, [3], desc="capture")


def test_pool_workers_share_one_numba_compiler_lock(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    with make_executor("local", workers=2, progress=False) as ex:
        seen = ex.map(_lock_installed, range(4))
    assert seen == [[str(tmp_path / ".dancebench-compile.lock")]] * 4


#: A parent that starts a pool of two, prints its workers' pids and waits.
POOL_PARENT = """
import os, time
from dancebench.bench.executor import make_executor

def pid(_):
    return os.getpid()

if __name__ == "__main__":
    ex = make_executor("local", workers=2, progress=False)
    print(*ex.map(pid, [0, 1]), flush=True)
    time.sleep(60)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl(PR_SET_PDEATHSIG)")
def test_the_pool_workers_end_when_their_parent_is_killed(tmp_path):
    (tmp_path / "parent.py").write_text(POOL_PARENT)
    proc = subprocess.Popen([sys.executable, str(tmp_path / "parent.py")],
                            stdout=subprocess.PIPE, text=True, env=env())
    workers = [int(p) for p in proc.stdout.readline().split()]
    assert workers and proc.pid not in workers and all(_alive(p) for p in workers)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10.0
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers)


def _alive(pid):
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
