import numpy as np
import pytest
from motion_fixtures import FIGURES, default_body, make_take
from scipy.signal import lfilter

from dancebench.bench.config import bench_config_from_dict
from dancebench.body import GROUPS, Body
from dancebench.errors import InputError
from dancebench.motion.features import group_features
from dancebench.motion.repetitions import (
    denoised_repetition,
    hold_share,
    mean_repetition,
    merge_repetitions,
    repetitions,
)
from dancebench.motion.selection import (
    RULES,
    count_holds,
    count_poses,
    noise_floors,
    plot_sweeps,
    saturation_point,
    select_states,
    sweep,
)
from synth_data import choreography as world_figures
from synth_data.dances import dance
from synth_data.tempo import tempo_curve

#: The selected count must lie this close to the planted key-pose count (issue target).
STATE_TOL = 2
#: Captured-like angles: truth plus this Gaussian noise (rad; translations a tenth, in m),
#: about the error of the APF tracker on the default rig.
CAPTURE_NOISE_RAD = 0.03


def flowing_poses(keys, n_frames):
    """One repetition (n_frames, D): a periodic cubic spline through the K key poses."""
    from scipy.interpolate import CubicSpline

    k = len(keys)
    spline = CubicSpline(np.arange(k + 1), np.vstack([keys, keys[:1]]), bc_type="periodic")
    return spline(np.arange(n_frames) / n_frames * k)


def held_poses(keys, n_frames, *, dwell=0.5):
    """One repetition (n_frames, D) that holds each of the K key poses, then eases on."""
    k = len(keys)
    u = (np.arange(n_frames) / n_frames * k) % k
    i = np.floor(u).astype(int)
    w = np.clip((u - i - dwell) / (1.0 - dwell), 0.0, 1.0)
    w = w * w * (3.0 - 2.0 * w)
    nxt = np.roll(keys, -1, axis=0)
    return keys[i] * (1.0 - w[:, None]) + nxt[i] * w[:, None]


def test_saturation_rule_known_answer():
    states = np.arange(2, 8)
    curve = np.array([0.0, 5.0, 7.0, 9.0, 9.5, 10.0])  # gain 10; 80 % reached at n = 5
    assert saturation_point(states, curve) == 5
    assert saturation_point(states, curve, fraction=1.0) == 7
    assert saturation_point(states, np.full(6, 3.0)) == 2  # flat curve
    assert saturation_point(states, np.r_[curve[:5], np.nan]) == 5  # NaN = skipped count
    with pytest.raises(InputError, match="fraction 1.5 is not in \\(0, 1\\]"):
        saturation_point(states, curve, fraction=1.5)
    with pytest.raises(InputError, match="no finite log-likelihood"):
        saturation_point(states, np.full(6, np.nan))


def test_mean_repetition_averages_over_phase():
    # Repetitions of different lengths of one cycle average to the cycle at phases k / n.
    reps = [np.sin(2 * np.pi * np.arange(t) / t)[:, None] * [1.0, 2.0] for t in (30, 40, 50)]
    mean = mean_repetition(reps, 20)
    truth = np.sin(2 * np.pi * np.arange(20) / 20)[:, None] * [1.0, 2.0]
    assert mean.shape == (20, 2)
    np.testing.assert_allclose(mean, truth, atol=0.01)  # linear interpolation error


def test_denoised_repetition_removes_what_the_repetitions_disagree_on():
    # Four noisy repetitions of a two-harmonic cycle: the denoised mean is closer to the
    # cycle than the plain mean by more than the noise of one frequency would allow.
    rng = np.random.default_rng(1)
    n = 150
    phase = 2 * np.pi * np.arange(n) / n
    cycle = np.stack([np.sin(phase), 0.3 * np.cos(2 * phase) + 0.1], axis=1)
    reps = [cycle + rng.normal(0, 0.05, cycle.shape) for _ in range(4)]
    plain = np.sqrt(np.mean((mean_repetition(reps, n) - cycle) ** 2))
    clean = np.sqrt(np.mean((denoised_repetition(reps, n) - cycle) ** 2))
    assert clean < plain / 4
    np.testing.assert_array_equal(denoised_repetition(reps[:1], n), mean_repetition(reps[:1], n))


def test_long_noisy_repetitions_count_their_holds_not_their_noise():
    # Few, long repetitions (a 12-beat figure at a slow tempo) with capture noise of 2
    # degrees per frame: speed ripples of the noise outnumber the holds unless filtered.
    rng = np.random.default_rng(5)
    keys = rng.uniform(-0.3, 0.3, (6, 8))
    reps = [held_poses(keys + rng.normal(0, 0.02, keys.shape), n, dwell=0.3)
            + rng.normal(0, np.deg2rad(2.0), (n, 8)) for n in (150, 152, 149, 151)]
    assert abs(count_holds(reps) - 6) <= 1


@pytest.mark.parametrize("dwell", [0.2, 0.4, 0.6])
def test_hold_share_of_a_dancer_who_holds(dwell):
    # held_poses rests a share ``dwell`` of every key interval, then moves by a smoothstep
    # (synthesis's own timing model), so the moment estimate recovers it.
    rng = np.random.default_rng(2)
    keys = rng.uniform(-0.5, 0.5, (5, 4))
    reps = [held_poses(keys, n, dwell=dwell) + rng.normal(0, 0.002, (n, 4))
            for n in (100, 101, 99)]
    assert abs(hold_share(reps) - dwell) < 0.05


def test_hold_share_of_motion_that_never_stops():
    phase = 2 * np.pi * np.arange(90) / 90
    smooth = np.stack([np.sin(phase) + 0.3 * np.sin(3 * phase), np.cos(2 * phase)], axis=1)
    assert hold_share([smooth, smooth + 0.001]) < 0.1
    assert hold_share([np.zeros((30, 2)), np.zeros((31, 2))]) == 0.0


@pytest.mark.parametrize("k", [4, 7, 12])
def test_count_poses_of_motion_that_never_stops(k):
    # A smooth path through K poses that every repetition misses a little, captured with
    # noise: no stops to count, but the repetitions vary at K poses.
    rng = np.random.default_rng(k)
    keys = rng.uniform(-0.4, 0.4, (k, 6))
    reps = [flowing_poses(keys + rng.normal(0, 0.05, keys.shape), n)
            + rng.normal(0, 0.02, (n, 6)) for n in (96, 98, 97, 99, 96)]
    assert abs(count_poses(reps) - k) <= 1
    if k > 6:
        assert count_holds(reps) < k - STATE_TOL  # the speed minima do not show them


def test_count_poses_edge_cases():
    with pytest.raises(InputError, match="1 repetition has no variation"):
        count_poses([np.zeros((20, 3))])
    still = [np.zeros((20, 3)), np.zeros((21, 3))]
    assert count_poses(still, states=(3, 4)) == 3  # nothing varies: the smallest count
    rng = np.random.default_rng(0)
    short = [rng.normal(size=(8, 2)) for _ in range(3)]
    assert count_poses(short, states=(2, 3, 4, 10)) == 2  # 8 frames resolve at most 2


@pytest.mark.parametrize("k", [3, 6, 11])
def test_count_holds_known_answer(k):
    rng = np.random.default_rng(k)
    keys = rng.uniform(-0.5, 0.5, (k, 4))
    reps = [held_poses(keys + rng.normal(0, 0.02, keys.shape), n)
            + rng.normal(0, 0.01, (n, 4)) for n in (70, 72, 75, 71, 73)]
    assert count_holds(reps) == k


def test_count_holds_edge_cases():
    assert count_holds([np.zeros((20, 3)), np.zeros((22, 3))]) == 0  # a group that never moves
    with pytest.raises(InputError, match="prominence 0 must be > 0"):
        count_holds([np.zeros((20, 3))], prominence=0)
    with pytest.raises(InputError, match="repetition of 1 frame"):
        count_holds([np.zeros((1, 3)), np.zeros((5, 3))])


@pytest.mark.parametrize("genre", ["salsa", "belly"])
def test_holds_find_the_worlds_key_pose_counts(genre):
    # A 20 s training take of the world's dancer (the default bench), captured with noise.
    body = default_body()
    figure = world_figures.default_figure(genre, body)
    bpm = {"salsa": 185.0, "belly": 134.0}[genre]
    angles, segments = dance(figure, body, tempo_curve("constant", bpm, 20.0), n_frames=600,
                             fps=30.0, first_beat_s=0.3, rng=np.random.default_rng(3))
    rng = np.random.default_rng(4)
    noise = np.array([CAPTURE_NOISE_RAD / 10 if d.role == "translation" else CAPTURE_NOISE_RAD
                      for d in body.dofs])
    reps = repetitions(angles + noise * rng.standard_normal(angles.shape), segments)[genre][1]
    for group in GROUPS:
        holds = count_holds([group_features(r, body, group) for r in reps])
        assert abs(holds - figure.n_keys(group)) <= STATE_TOL, group


@pytest.mark.smoke
def test_sweep_recovers_planted_key_pose_count(tmp_path):
    body = default_body()
    angles, segments, _ = make_take(body, figures=("belly_hips",), n_reps=10, noise=0.01)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = range(2, 13)
    # The fixture moves straight between its poses and stops at each without holding
    # it: the speed minima count them (rule holds); the default rule's spline model of
    # the variation overcounts such motion (decision record 0004).
    chosen, curves = select_states(reps, body, states=states, rule="holds")
    planted = FIGURES["belly_hips"][3]
    for group in GROUPS:
        assert abs(chosen["belly_hips", group] - planted[group]) <= STATE_TOL, group
    curve = curves["belly_hips", "upper"]
    assert curve[-1] > curve[0]  # more states never fit the training data worse here
    plot_sweeps(list(states), curves, chosen, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 1000


def test_select_states_keeps_to_the_swept_counts():
    body = default_body()
    angles, segments, _ = make_take(body, figures=("belly_hips",), n_reps=3, noise=0.01)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    chosen, curves = select_states(reps, body, states=(2, 3), rule="holds")  # 5..8 holds
    assert set(chosen.values()) == {3}  # at most 3 swept
    poses, _ = select_states(reps, body, states=(2, 3), curves=False)
    assert set(poses.values()) <= {2, 3}
    saturated, _ = select_states(reps, body, states=(2, 3), rule="saturation")
    assert saturated == {key: saturation_point((2, 3), c) for key, c in curves.items()}
    with pytest.raises(InputError,
                       match="state rule 'bic' is unknown; known: poses, holds, saturation"):
        select_states(reps, body, states=(2, 3), rule="bic")
    short = {"f": ("g", [np.zeros((2, body.n_dof)), np.zeros((3, body.n_dof))])}
    with pytest.raises(InputError, match="repetitions of 2 frames are shorter than every swept"):
        select_states(short, body, states=(3, 4))


def test_sweep_skips_counts_above_the_shortest_repetition():
    rng = np.random.default_rng(0)
    seqs = [rng.normal(size=(4, 2)), rng.normal(size=(6, 2))]
    curve = sweep(seqs, states=(2, 3, 5))
    assert np.isfinite(curve[:2]).all() and np.isnan(curve[2])


def test_bench_config_names_the_state_rules():
    # A bench run without ``state_rule`` uses RULES[0] = poses; a config may name any rule.
    assert RULES[0] == "poses"
    for rule in RULES:
        assert bench_config_from_dict({"motion": {"state_rule": rule}}).motion["state_rule"] == rule
    with pytest.raises(InputError, match="bench.toml \\[motion\\]: state_rule = 'bic', expected"):
        bench_config_from_dict({"motion": {"state_rule": "bic"}}, source="bench.toml")


def test_poses_count_the_worlds_figures_that_never_stop():
    # The world family's figures without holds (hold share 0) of two development seeds:
    # 20 s training takes built in memory, captured with 2 degrees / 5 mm of noise. The
    # speed minima miss most of their poses; the default rule must find nearly all.
    from synth_data import scenarios
    from synth_data.bodies import default_body_spec

    hits, total = 0, 0
    for seed in (5, 10):
        for genre in ("salsa", "belly"):
            perf = scenarios.build(f"{genre}-train", preset="default", seed=seed,
                                   duration_s=20.0)
            truth = perf.keyposes[genre]
            assert truth["hold_share"] == 0.0  # the card these seeds draw
            body = Body(perf.body_spec or default_body_spec(), source="drawn")
            rng = np.random.default_rng(seed)
            noise = np.array([0.005 if d.role == "translation" else np.deg2rad(2.0)
                              for d in body.dofs])
            angles = perf.angles + noise * rng.standard_normal(perf.angles.shape)
            reps = merge_repetitions([(repetitions(angles, perf.segments), genre)])
            chosen, _ = select_states(reps, body, curves=False)
            for group in GROUPS:
                total += 1
                hits += abs(chosen[genre, group] - truth[group]) <= STATE_TOL
    assert hits >= total - 1, f"{hits} of {total} within {STATE_TOL}"


@pytest.mark.parametrize("k", [4, 7, 12])
def test_count_poses_under_noise_that_persists_over_frames(k):
    # A tracker that predicts each frame from the last leaves errors that persist: here
    # first-order autoregressive noise (0.04 rad, correlation 0.9 per frame), whose
    # power falls with frequency. Taken for a white floor it reads as poses.
    rng = np.random.default_rng(k)
    keys = rng.uniform(-0.4, 0.4, (k, 6))

    def persisting(n, rho=0.9):
        white = rng.normal(0, 0.04 * np.sqrt(1 - rho**2), (n + 50, 6))
        return lfilter([1.0], [1.0, -rho], white, axis=0)[50:]

    reps = [flowing_poses(keys + rng.normal(0, 0.05, keys.shape), n) + persisting(n)
            for n in (96, 98, 97, 99, 96)]
    assert abs(count_poses(reps) - k) <= 1
    assert noise_floors(48)[0].tolist() == [1.0] * 48  # the white floor is among them
