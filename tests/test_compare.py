import math

import numpy as np
import pytest

from dancebench.bench.compare import compare_table, paired, summarise


def test_summarise_known_interval():
    mean, half = summarise([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert half == pytest.approx(4.302653 * 1.0 / math.sqrt(3), rel=1e-5)
    assert math.isnan(summarise([5.0])[1])


def test_paired_detects_consistent_shift_only():
    rng = np.random.default_rng(0)
    a = rng.normal(10, 3, size=8)
    shifted = paired(a, a + 1.0 + rng.normal(0, 0.05, size=8))
    assert shifted["significant"] and shifted["mean"] == pytest.approx(1.0, abs=0.1)
    noise = paired(a, a + rng.normal(0, 1.0, size=8))
    assert noise["p"] > 0.01
    assert not paired(a, a)["significant"]


def test_compare_table_marks_significant_difference():
    runs = [[{"x": 1.0}, {"x": 1.1}, {"x": 0.9}], [{"x": 2.0}, {"x": 2.1}, {"x": 1.95}]]
    table = compare_table(["A", "B"], runs)
    assert table.splitlines()[0] == "| metric | A | B | B - A |"
    row = table.splitlines()[2]
    assert row.startswith("| x | 1 ± ") and row.endswith(" * |")


def test_compare_refuses_development_seeds_before_running(tmp_path):
    from dancebench.bench.compare import run_compare
    from dancebench.bench.config import BenchConfig
    from dancebench.errors import InputError

    class NoExecutor:
        def map(self, *args, **kwargs):
            raise AssertionError("nothing may run on development seeds")

    with pytest.raises(InputError, match="seed 0 is a development seed"):
        run_compare([BenchConfig()], seeds=[0, 1], preset="smoke", out=tmp_path,
                    executor=NoExecutor())
