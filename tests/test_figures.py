import numpy as np
import pytest

from synth_data import family
from synth_data.bodies import default_body_spec
from synth_data.choreography import card_figure, default_figure
from synth_data.errors import InputError
from synth_data.figures import DWELL, motion, realise
from synth_data.skeleton import GROUPS, Skeleton

#: Velocity continuity across a repetition boundary, rad (or m) per beat, with h = 1e-4 beat.
VELOCITY_JUMP_TOL = 1e-2
#: Interior of a figure repeated without variation repeats to this tolerance (spline ends).
REPEAT_TOL = 1e-3


@pytest.fixture(scope="module")
def body():
    return Skeleton(default_body_spec())


def test_default_key_pose_counts_follow_the_paper(body):
    assert default_figure("salsa", body).keypose_truth() == {
        "beats": 8, "lower": 13, "upper": 12, "torso": 14, "hold_share": 0.5}
    assert default_figure("belly", body).keypose_truth() == {
        "beats": 3, "lower": 6, "upper": 8, "torso": 5, "hold_share": 0.5}


@pytest.mark.parametrize("genre", ["salsa", "belly"])
def test_key_poses_and_motion_stay_within_joint_limits(body, genre):
    figure = default_figure(genre, body)
    for group, poses in figure.key_poses.items():
        idx = body.group_indices(group)
        assert np.all(poses >= body.lower[idx]) and np.all(poses <= body.upper[idx])
    angles = motion(figure, body, np.linspace(-2, 5 * figure.beats, 2000), variability=2.0,
                    rng=0)
    assert np.all((angles >= body.lower) & (angles <= body.upper))


@pytest.mark.parametrize("genre", ["salsa", "belly"])
def test_motion_has_no_velocity_jump_at_repetition_boundaries(body, genre):
    figure = default_figure(genre, body)
    h = 1e-4
    for boundary in (figure.beats, 2 * figure.beats):
        f = motion(figure, body, np.array([boundary - h, boundary, boundary + h, -1.0,
                                           4 * figure.beats]), rng=3)
        jump = np.abs((f[2] - f[1]) / h - (f[1] - f[0]) / h)
        assert jump.max() < VELOCITY_JUMP_TOL


def test_dwell_holds_each_key_pose_and_eases_in_and_out_without_velocity_jumps(body):
    figure = default_figure("salsa", body)
    k = figure.n_keys("upper")
    spacing = figure.beats / k
    key = 3 * spacing  # key 3 of the upper body, no jitter at variability 0
    dwell = 0.6
    upper = body.group_indices("upper")
    # Held for dwell / 2 of the interval on both sides of the key time: exactly the key pose.
    held = key + np.array([-0.29, -0.1, 0.0, 0.1, 0.29]) * spacing
    angles = motion(figure, body, np.r_[held, -1.0, 3 * figure.beats], variability=0.0,
                    dwell=dwell)
    np.testing.assert_allclose(angles[:5, upper],
                               np.broadcast_to(figure.key_poses["upper"][3], (5, len(upper))),
                               atol=1e-12)
    h = 1e-4
    for edge in (key + dwell / 2 * spacing, key + 0.5 * spacing):  # end of the hold, mid-move
        f = motion(figure, body, np.array([edge - h, edge, edge + h, -1.0, 3 * figure.beats]),
                   variability=0.0, dwell=dwell)
        left, right = (f[1] - f[0]) / h, (f[2] - f[1]) / h
        assert np.abs(right - left).max() < VELOCITY_JUMP_TOL
    assert np.abs(right[upper]).max() > 0.1  # mid-move the arms do move (rad per beat)
    with pytest.raises(InputError, match=r"dwell must be in \[0, 1\), got 1.5"):
        motion(figure, body, np.r_[held, -1.0], dwell=1.5)


def test_variability_zero_repeats_exactly_and_one_varies(body):
    figure = default_figure("salsa", body)
    phase = np.linspace(0, 8, 50, endpoint=False)
    reps = np.concatenate([phase + 8 * r for r in range(6)])
    still = motion(figure, body, reps, variability=0.0, rng=1).reshape(6, 50, -1)
    assert np.abs(still[2] - still[3]).max() < REPEAT_TOL
    varied = motion(figure, body, reps, variability=1.0, rng=1).reshape(6, 50, -1)
    assert np.abs(varied[2] - varied[3]).max() > 0.02


def test_same_seed_same_motion_other_seed_differs(body):
    figure = default_figure("belly", body)
    phase = np.linspace(0, 12, 300)
    a, b = motion(figure, body, phase, rng=5), motion(figure, body, phase, rng=5)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - motion(figure, body, phase, rng=6)).max() > 1e-3


def test_realised_key_times_increase_and_repetitions_start_on_their_beat(body):
    figure = default_figure("salsa", body)
    knots = realise(figure, body, 4, first_repetition=-1, variability=3.0, rng=2)
    for group, (times, poses) in knots.items():
        k = figure.n_keys(group)
        assert np.all(np.diff(times) > 0)
        np.testing.assert_array_equal(times[::k], [-8.0, 0.0, 8.0, 16.0])
        assert poses.shape == (4 * k, len(body.group_indices(group)))


def test_salsa_steps_left_forward_on_one_and_right_back_on_five(body):
    angles = motion(default_figure("salsa", body), body, np.array([0.5, 4.5]), variability=0.0)
    names = body.dof_names
    l_hip, r_hip = names.index("l_hip_ry"), names.index("r_hip_ry")
    assert angles[0, l_hip] < angles[0, r_hip] - 0.2  # left thigh forward (flexed)
    assert angles[1, r_hip] > angles[1, l_hip] + 0.2  # right thigh back (extended)


def test_belly_circles_the_hips_with_raised_arms(body):
    angles = motion(default_figure("belly", body), body, np.linspace(0, 3, 61), variability=0.0)
    names = body.dof_names
    ty = angles[:, names.index("root_ty")]
    assert ty.max() > 0.03 and ty.min() < -0.03
    assert angles[:, names.index("l_shoulder_rx")].min() > 0.8
    assert angles[:, names.index("r_shoulder_rx")].max() < -0.8


def test_bad_figure_settings_are_rejected(body):
    with pytest.raises(InputError, match="key poses >= 2"):
        default_figure("salsa", body, lower=1)
    with pytest.raises(InputError, match="variability must be >= 0"):
        realise(default_figure("salsa", body), body, 2, variability=-1.0)
    with pytest.raises(InputError, match="n_repetitions"):
        realise(default_figure("salsa", body), body, 0)


def test_unknown_genres_and_groups_are_rejected(body):
    with pytest.raises(InputError, match="no dance figure for genre 'tango'; known: salsa, belly"):
        default_figure("tango", body)
    with pytest.raises(InputError, match=r"unknown groups \['arms'\]"):
        default_figure("salsa", body, arms=3)


# ---------------------------------------------------------------- the world family
#: Slow motion: a group's speed below this share of its median speed.
STILL_SHARE = 0.05
#: How far (rad) a family figure's arm may swing inwards past hanging (spline overshoot).
ARM_INWARD_TOL = 0.1
#: Samples per beat of the speed checks.
SAMPLES_PER_BEAT = 200


def _family_entries(seeds=range(10000, 10030)):
    for seed in seeds:
        for genre, entry in family.world_card(seed)["genres"].items():
            yield seed, genre, entry


def _longest_still_run(figure, body, group, *, rng):
    """Longest run of slow motion of a group over 4 repetitions, in key intervals."""
    phase = np.linspace(0, 4 * figure.beats, 4 * figure.beats * SAMPLES_PER_BEAT)
    angles = motion(figure, body, phase, rng=rng)[:, body.group_indices(group)]
    speed = np.linalg.norm(np.diff(angles, axis=0), axis=1)
    still = np.r_[False, speed < STILL_SHARE * np.median(speed), False].astype(int)
    edges = np.flatnonzero(np.diff(still))
    longest = (edges[1::2] - edges[::2]).max() if len(edges) else 0
    return longest / (figure.beats / figure.n_keys(group) * SAMPLES_PER_BEAT)


def test_family_figures_follow_their_card_within_the_joint_limits(body):
    for seed, genre, entry in _family_entries():
        figure = card_figure(genre, entry, body)
        assert figure.keypose_truth() == {"beats": entry["beats"], **entry["key_poses"],
                                          "hold_share": entry["hold_share"]}
        for group, poses in figure.key_poses.items():
            idx = body.group_indices(group)
            assert poses.shape == (entry["key_poses"][group], len(idx))
            assert np.all(poses >= body.lower[idx]) and np.all(poses <= body.upper[idx])
        angles = motion(figure, body, np.linspace(-1, 3 * figure.beats, 600), rng=seed)
        assert np.all((angles >= body.lower) & (angles <= body.upper))
    entry = family.world_card(10000)["genres"]["salsa"]
    again = card_figure("salsa", entry, body)
    assert all(np.array_equal(again.key_poses[g], card_figure("salsa", entry, body).key_poses[g])
               for g in GROUPS)
    other = card_figure("salsa", {**entry, "figure_seed": entry["figure_seed"] + 1}, body)
    assert not np.allclose(other.key_poses["upper"], again.key_poses["upper"])


def test_family_figures_dance_with_arms_legs_and_hips(body):
    names = body.dof_names
    arms = [names.index(n) for n in names if "shoulder" in n or "elbow" in n]
    legs = [names.index(n) for n in ("l_knee", "r_knee", "l_hip_ry", "r_hip_ry")]
    hips = [names.index(n) for n in ("root_rx", "root_ry", "root_rz")]
    for seed, genre, entry in _family_entries():
        figure = card_figure(genre, entry, body)
        angles = motion(figure, body, np.linspace(0, figure.beats, 400), variability=0.0)
        span = np.ptp(angles, axis=0)
        assert span[arms].max() > 0.3 and span[legs].max() > 0.1 and span[hips].max() > 0.05, (
            seed, genre)
        knees = angles[:, [names.index("l_knee"), names.index("r_knee")]]
        assert knees.min() > 0.0  # the dancer never locks a knee straight
        # arms stay out of the trunk: never swung inwards (rad, 0 = hanging along it)
        assert angles[:, names.index("l_shoulder_rx")].min() > -ARM_INWARD_TOL
        assert angles[:, names.index("r_shoulder_rx")].max() < ARM_INWARD_TOL


def test_a_figure_without_holds_never_stops_and_a_held_one_does(body):
    for seed, genre, entry in _family_entries(range(10000, 10010)):
        smooth = card_figure(genre, {**entry, "hold_share": 0.0}, body)
        held = card_figure(genre, {**entry, "hold_share": 0.3}, body)
        for group in GROUPS:
            assert _longest_still_run(smooth, body, group, rng=seed) == 0.0, (seed, genre, group)
            # a hold of 0.3 of the key interval: still for at least most of it
            assert _longest_still_run(held, body, group, rng=seed) > 0.25


def test_the_paper_card_gives_the_designed_figures(body):
    card = family.world_card(None, "paper")
    for genre in ("salsa", "belly"):
        figure = card_figure(genre, card["genres"][genre], body)
        designed = default_figure(genre, body)
        assert (figure.name, figure.beats) == (designed.name, designed.beats)
        assert all(np.array_equal(figure.key_poses[g], designed.key_poses[g]) for g in GROUPS)
        assert figure.hold_share == DWELL
    with pytest.raises(InputError, match="the paper's designed salsa figure has 8 beats"):
        card_figure("salsa", {**card["genres"]["salsa"], "beats": 4}, body)


def test_hold_share_zero_passes_through_the_key_poses_without_easing(body):
    figure = default_figure("belly", body)
    spacing = figure.beats / figure.n_keys("upper")
    upper = body.group_indices("upper")
    keys = np.arange(figure.n_keys("upper")) * spacing
    h = 1e-4
    at = motion(figure, body, np.r_[keys, -1.0, 2 * figure.beats], variability=0.0, dwell=0.0)
    np.testing.assert_allclose(at[:len(keys), upper], figure.key_poses["upper"], atol=1e-9)
    f = motion(figure, body, np.r_[keys - h, keys + h, -1.0, 2 * figure.beats],
               variability=0.0, dwell=0.0)
    speed = np.linalg.norm((f[len(keys):2 * len(keys)] - f[:len(keys)])[:, upper], axis=1) / (2 * h)
    assert speed.min() > 0.1  # rad per beat: moving through every key pose, not stopping
