import numpy as np
import pytest

from dancebench.bench.executor import Executor, make_executor
from dancebench.errors import InputError


def _seeded_sum(seed):
    """A unit of work whose result depends only on its own seed."""
    return float(np.random.default_rng(seed).normal(size=1000).sum())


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
