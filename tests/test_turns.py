import dataclasses

import numpy as np
import pytest

from synth_data import dances, turns
from synth_data.errors import InputError
from synth_data.scenarios import PRESETS


def _heading(angles):
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec(angles[:, 3:6]).as_matrix()
    return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))


def test_turn_plan_sizes_rates_and_gaps():
    plan = turns.turn_plan(60.0, np.random.default_rng(0))
    start, length, deg = plan.T
    assert len(plan) > 10
    assert set(np.abs(deg)) <= set(turns.TURN_DEG) and {-1, 1} <= set(np.sign(deg))
    assert np.all(2 * np.abs(deg) / 360 / length <= turns.MAX_TURN_RATE + 1e-9)  # peak rate
    assert np.all(start[1:] - (start[:-1] + length[:-1]) >= turns.TURN_GAP_S)
    assert start[-1] + length[-1] <= 60.0


def test_heading_is_eased_and_ends_at_the_turn():
    plan = np.array([[1.0, 1.0, 360.0], [2.5, 2.0, -720.0]])
    t = np.linspace(0.0, 5.0, 5001)
    psi = np.degrees(turns.heading(plan, t))
    assert psi[t <= 1.0].max() == 0.0 and np.allclose(psi[(t >= 2.0) & (t <= 2.5)], 360.0)
    assert np.isclose(psi[-1], -360.0)
    rate = np.gradient(psi, t) / 360.0
    assert np.isclose(np.abs(rate).max(), 2.0, atol=0.01)   # twice the mean 1 turn/s


def test_turning_take_turns_and_keeps_the_dance():
    preset = dataclasses.replace(PRESETS["smoke"], duration_s=6.0)
    still = dances.salsa_train_take(preset, np.random.default_rng(1))
    perf = dances.salsa_train_take(preset, np.random.default_rng(1), turns="true",
                                   travel_m=1.5)
    plan = np.array(perf.config["turns"])
    assert len(plan) >= 1
    gained = np.degrees(_heading(perf.angles) - _heading(still.angles))
    assert np.isclose(gained[-1], plan[:, 2].sum(), atol=1.0)
    assert np.all(np.linalg.norm(perf.angles[:, 3:6], axis=-1) <= np.pi + 1e-9)
    assert np.array_equal(perf.angles[:, 6:], still.angles[:, 6:])      # limbs untouched
    assert np.linalg.norm(perf.angles[:, :2] - perf.angles[:, :2].mean(0), axis=-1).max() \
        <= 1.5 + 0.5
    again = dances.salsa_train_take(preset, np.random.default_rng(1), turns=True,
                                    travel_m=1.5)
    assert np.array_equal(again.angles, perf.angles)                     # seeded


def test_bad_turns_option_is_named():
    with pytest.raises(InputError, match="option turns='sometimes': expected true or false"):
        dances.salsa_train_take(PRESETS["smoke"], np.random.default_rng(0), turns="sometimes")
