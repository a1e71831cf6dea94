"""Report and development seeds, and metric distributions over worlds."""

import math

import numpy as np
import pytest

from dancebench.bench.seeds import DEV_SEEDS, REPORT_FIRST, check_report_seeds, report_seeds
from dancebench.bench.stats import direction, summarise
from dancebench.errors import InputError


def test_report_seeds_start_after_every_development_seed():
    assert report_seeds(3) == [10000, 10001, 10002]
    assert report_seeds(2, first=10007) == [10007, 10008]
    assert REPORT_FIRST > DEV_SEEDS[-1]


@pytest.mark.parametrize("n", [0, -1, 2.5, True])
def test_report_seeds_refuse_a_bad_count(n):
    with pytest.raises(InputError, match="number of worlds"):
        report_seeds(n)


def test_development_seeds_are_refused_unless_asked_for():
    with pytest.raises(InputError, match="seed 5 is a development seed .*pass --dev"):
        check_report_seeds([10000, 5])
    with pytest.raises(InputError, match="development seed"):
        report_seeds(3, first=9999)
    check_report_seeds([5, 10000], allow_dev=True)
    with pytest.raises(InputError, match="whole number >= 0"):
        check_report_seeds([-1], allow_dev=True)


@pytest.mark.parametrize("name, which", [
    ("tracking.salsa-test.apf.mpjpe_mm", "lower"),
    ("tracking.salsa-test.apf.angle_error_deg_lower", "lower"),
    ("tracking.salsa-test.apf.frames_held", None),
    ("audio.mixed.f_measure", "higher"),
    ("genre.mixed.max_change_delay_s", "lower"),
    ("motion.salsa.states_lower", None),
    ("motion.salsa.state_count_error_lower", "lower"),
    ("synthesis.mixed.boundary_offset_median_ms", "lower"),
])
def test_direction_by_name(name, which):
    assert direction(name) == which


def test_summary_takes_the_worse_end():
    values = [0.9, 1.0, 0.5, 0.8]
    high = summarise(values, "higher")
    low = summarise(values, "lower")
    assert high["worst"] == 0.5 and low["worst"] == 1.0
    assert high["p5"] == pytest.approx(np.percentile(values, 5))
    assert low["p5"] == pytest.approx(np.percentile(values, 95))
    half = 3.182446 * np.std(values, ddof=1) / 2
    assert high["lo"] == pytest.approx(0.8 - half, rel=1e-5)
    assert high["hi"] == pytest.approx(0.8 + half, rel=1e-5)
    neither = summarise(values, None)
    assert neither["p5"] is None and neither["worst"] is None and neither["n"] == 4


def test_one_world_has_a_zero_width_interval():
    s = summarise([3.0], "lower")
    assert s["lo"] == s["hi"] == s["mean"] == s["worst"] == 3.0


@pytest.mark.parametrize("values", [[], [1.0, math.nan], [[1.0, 2.0]]])
def test_summary_refuses_missing_values(values):
    with pytest.raises(InputError, match="one finite value per world"):
        summarise(values, "higher")


def test_summary_refuses_an_unknown_direction():
    with pytest.raises(InputError, match="direction 'up'"):
        summarise([1.0], "up")
