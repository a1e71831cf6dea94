"""Dancers who turn and travel (synth_data.turns): off by default, seeded, in view."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from synth_data import family, rig, scenarios, turns
from synth_data.bodies import default_body_spec
from synth_data.errors import InputError
from synth_data.humanoid import Humanoid
from synth_data.skeleton import Skeleton

SHORT = {"preset": "smoke", "duration_s": 6}


def _heading(angles):
    """Unwrapped azimuth (rad) of the pelvis's forward (x) axis per frame."""
    forward = Rotation.from_rotvec(angles[:, 3:6]).apply([1.0, 0.0, 0.0])
    return np.unwrap(np.arctan2(forward[:, 1], forward[:, 0]))


def test_nobody_turns_by_default_and_turn_share_0_changes_nothing():
    for card in ("family", "paper"):
        plain = scenarios.build("salsa-test", seed=3, card=card, **SHORT)
        zero = scenarios.build("salsa-test", seed=3, card=card, turn_share=0, **SHORT)
        assert "turns" not in plain.card and "turns" not in plain.config
        np.testing.assert_array_equal(plain.angles, zero.angles)
        np.testing.assert_array_equal(plain.audio, zero.audio)
        assert plain.card == zero.card and plain.body_spec == zero.body_spec
    assert "turns" not in family.world_card(None, "paper")
    root_rz = next(d for d in default_body_spec()["dofs"] if d["name"] == "root_rz")
    assert root_rz["limits"] == [-3.1, 3.1]


def test_same_seed_same_turns_and_the_music_is_the_take_without_them():
    a = scenarios.build("belly-train", seed=7, turn_share=1.0, **SHORT)
    b = scenarios.build("belly-train", seed=7, turn_share=1.0, **SHORT)
    plain = scenarios.build("belly-train", seed=7, **SHORT)
    np.testing.assert_array_equal(a.angles, b.angles)
    assert a.config["turns"] == b.config["turns"] and a.card == b.card
    assert a.config["turns"], "turn_share=1 turns in every repetition"
    np.testing.assert_array_equal(a.audio, plain.audio)
    assert not np.array_equal(a.angles, plain.angles)


@pytest.mark.parametrize("seed", [105, 123])
def test_the_heading_covers_every_drawn_turn_at_most_at_the_drawn_rate(seed):
    made = scenarios.build("salsa-test", seed=seed, turn_share=1.0, **SHORT)
    heading = _heading(made.angles)
    settings = made.card["turns"]
    n = len(heading)
    for turn in made.config["turns"]:
        start, end = turn["start_frame"], turn["end_frame"]
        if end >= n:
            continue
        turned = heading[min(end + 1, n - 1)] - heading[max(start - 1, 0)]
        # the figure's own twist of the pelvis (< 0.3 rad) rides on the turn
        assert abs(turned - 2 * np.pi * turn["turns"]) < 0.5
    fastest_beats_per_s = made.tempo[:, 1].max() / 60.0
    for turn in made.config["turns"]:  # a smoothstep's peak rate is 1.5 times its mean
        peak = 1.5 * abs(turn["turns"]) / (turn["end_beat"] - turn["start_beat"])
        assert peak * fastest_beats_per_s <= settings["max_turn_rate"] * (1 + 1e-9)
        assert turns.MAX_TURN_RATE[0] <= settings["max_turn_rate"] <= turns.MAX_TURN_RATE[1]


def test_a_720_degree_spin_is_in_the_truth_without_clipping():
    made = scenarios.build("salsa-test", seed=105, turn_share=1.0, max_turn_rate=2.0, **SHORT)
    spins = [t for t in made.config["turns"] if abs(t["turns"]) == 2.0]
    assert spins, "seed 105 draws a 720-degree spin"
    heading = _heading(made.angles)
    assert np.ptp(heading) > 4 * np.pi - 0.5
    body = Skeleton(made.body_spec)
    assert body.upper[5] == pytest.approx(turns.ROOT_YAW_LIMIT)
    assert np.all((made.angles >= body.lower) & (made.angles <= body.upper))
    assert np.abs(made.angles[:, 5]).max() > np.pi  # the yaw runs on past +-pi


def test_the_exp_map_is_continuous_until_a_full_turn_renormalises_it():
    yaw = np.linspace(0.0, 4 * np.pi, 2001)
    tilt = Rotation.from_rotvec(np.column_stack([0.1 * np.sin(yaw), 0.08 + 0 * yaw, 0 * yaw]))
    rotations = Rotation.from_euler("z", yaw[:, None]) * tilt
    lower = np.array([-0.7, -0.7, -turns.ROOT_YAW_LIMIT])
    v = turns.seamless_rotvec(rotations, lower, -lower)
    assert np.all((v >= lower) & (v <= -lower))
    assert np.allclose((Rotation.from_rotvec(v) * rotations.inv()).magnitude(), 0, atol=1e-9)
    steps = np.linalg.norm(np.diff(v, axis=0), axis=1)
    jumps = steps > 0.1
    assert 1 <= jumps.sum() <= 3  # only where the continuous one leaves the box
    np.testing.assert_allclose(steps[jumps], 2 * np.pi, atol=0.5)
    assert np.abs(v[:, 2]).max() > 1.5 * np.pi


@pytest.mark.parametrize("card", ["family", "paper"])
def test_travel_stays_in_its_bounds_and_every_marker_in_view(card):
    for seed in (1, 4):
        made = scenarios.build("salsa-test", seed=seed, card=card, turn_share=0.5,
                               travel_m=1.5, **SHORT)
        settings = made.card["turns"]
        assert settings["travel_m"] == settings["travel_cap_m"] <= turns.TRAVEL_M[1]
        body = Skeleton(made.body_spec)
        root_xy = np.linalg.norm(made.angles[:, :2], axis=1)
        assert root_xy.max() <= settings["travel_m"] + 0.3  # plus the figure's own steps
        studio = rig.make_rig(**(made.rig_options or {}), width=640, height=480)
        uv = studio.project(Humanoid(body).positions(made.angles)[1])
        inside = ((uv[..., 0] >= 0) & (uv[..., 0] < 640) & (uv[..., 1] >= 0)
                  & (uv[..., 1] < 480))
        assert inside.sum(axis=0).min() >= 2  # every marker, every frame


def test_travel_path_never_leaves_its_radius_nor_walks_too_fast():
    times = np.arange(3000) / 30.0
    path = turns.travel_path(1.2, times, np.random.default_rng(0))
    assert np.linalg.norm(path, axis=1).max() <= 1.2 + 1e-12
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() * 30 <= turns.TRAVEL_SPEED_M_S


@pytest.mark.parametrize("options, message", [
    ({"turn_share": 1.5}, "turn_share=1.5"),
    ({"turn_share": 0.5, "max_turn_rate": 5}, "max_turn_rate=5"),
    ({"turn_share": 0.5, "travel_m": -1}, "travel_m=-1"),
    ({"turn_share": "often"}, "turn_share='often'"),
])
def test_bad_turn_options_are_named(options, message):
    with pytest.raises(InputError, match=message):
        scenarios.build("salsa-test", seed=0, **SHORT, **options)
