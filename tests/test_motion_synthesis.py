import numpy as np
import pytest
from motion_fixtures import default_body, make_take

from dancebench.errors import InputError
from dancebench.motion.figures import fit_figures
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.schedule import IDLE, schedule
from dancebench.motion.synthesis import synthesize
from dancebench.motion.timing import figure_timing

FPS = 30.0
#: Largest frame-to-frame change of any DoF (rad or m) allowed for "no jumps": the
#: world's dancers move up to 0.48 rad per frame at their own tempo (salsa-train seeds
#: 0-2, holding each key pose for half its interval), the test below dances the belly
#: figure 19 % faster than it was learnt (160 vs 134 BPM), and beat alignment may play a
#: stretch up to MAX_RATE (1.5) times faster: 0.48 * 1.19 * 1.5 = 0.86. (Measured here:
#: 0.64 unaligned, 0.73 aligned; the fixture's random key poses ask for faster moves than
#: the world's choreographies, whose synthesis stays within 0.35.)
MAX_STEP = 0.86


@pytest.fixture(scope="module")
def body():
    return default_body()


@pytest.fixture(scope="module")
def figures(body):
    angles, segments, beats = make_take(body, n_reps=4)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = {("salsa_basic", "torso"): 14, ("salsa_basic", "upper"): 12,
              ("salsa_basic", "lower"): 13, ("belly_hips", "torso"): 5,
              ("belly_hips", "upper"): 8, ("belly_hips", "lower"): 6}
    return fit_figures(reps, body, states, figure_timing(beats, segments, FPS))


def _windows(changes, duration, hop=0.5, length=2.0):
    """Genre windows from [(time_s, genre), ...] change points."""
    out = []
    for s in np.arange(0.0, duration - length + 1e-9, hop):
        centre = s + length / 2
        genre = [g for t, g in changes if t <= centre][-1]
        out.append((s, s + length, genre))
    return out


def test_figures_start_on_beats_and_span_their_beats(figures):
    period = 60 / 160  # the salsa figure was learnt at 185 BPM
    beats = np.arange(0.3, 30.0, period)
    plan = schedule(figures, beats, _windows([(0, "salsa")], 30.0), 30.0)
    for entry, fig, _times in plan:
        assert entry.figure == "salsa_basic" and fig.beats == 8
        assert np.isclose(entry.end_s - entry.start_s, 8 * period)
        assert np.min(np.abs(beats - entry.start_s)) < 1e-9
        assert np.isclose(entry.bpm, 160.0)
    starts = [e.start_s for e, _, _ in plan]
    assert np.allclose(np.diff(starts), 8 * period)


def test_figures_dance_at_the_metrical_level_of_their_tempo(figures):
    windows = _windows([(0, "salsa")], 30.0)
    half = schedule(figures, np.arange(0.0, 30.0, 60 / 92.5), windows, 30.0)  # half of 185
    assert np.isclose(half[0][0].bpm, 185.0) and np.isclose(half[1][0].start_s, 8 * 30 / 92.5)
    double = schedule(figures, np.arange(0.0, 30.0, 60 / 370), windows, 30.0)
    assert np.isclose(double[0][0].bpm, 185.0)
    slowed = schedule(figures, np.arange(0.0, 30.0, 60 / 140), windows, 30.0)  # 24 % slower
    assert np.isclose(slowed[0][0].bpm, 140.0)


def test_genre_change_switches_at_the_next_boundary_or_beat(figures):
    beats = np.arange(0.0, 40.0, 0.35)  # 171 BPM: salsa figures of 2.8 s
    windows = _windows([(0, "salsa"), (10.2, "belly")], 40.0)
    boundary = schedule(figures, beats, windows, 40.0, switch="boundary")
    first_belly = next(e for e, _, _ in boundary if e.genre == "belly")
    assert np.isclose(first_belly.start_s, 11.2)  # salsa figures end at 2.8, 5.6, 8.4, 11.2 s
    cut = schedule(figures, beats, windows, 40.0, switch="beat")
    first_belly = next(e for e, _, _ in cut if e.genre == "belly")
    assert np.isclose(first_belly.start_s, 10.5)  # the first beat after the change
    with pytest.raises(InputError, match="switch='soon' is not one of"):
        schedule(figures, beats, windows, 40.0, switch="soon")


def test_unknown_music_holds_still_one_beat_at_a_time(figures, body):
    beats = np.arange(0.0, 10.0, 0.5)
    windows = _windows([(0, "salsa"), (4.0, "unknown")], 10.0)
    syn = synthesize(figures, body, beats, windows, 10.0, fps=FPS)
    idle = [e for e in syn.timeline if e.figure == IDLE]
    assert idle and all(np.isclose(e.end_s - e.start_s, 0.5) for e in idle)
    late = syn.motion[int(6 * FPS):]
    assert np.allclose(late, late[0])  # holds its last posture
    no_beats = synthesize(figures, body, [], windows, 10.0)
    assert [e.figure for e in no_beats.timeline] == [IDLE]


def test_motion_is_smooth_beat_scaled_and_in_limits(figures, body):
    beats = np.arange(0.2, 30.0, 60 / 160)
    windows = _windows([(0, "salsa"), (15, "belly")], 30.0)
    syn = synthesize(figures, body, beats, windows, 30.0, fps=FPS)
    assert syn.motion.shape == (900, 22)
    assert np.all(body.within_limits(syn.motion))
    assert np.abs(np.diff(syn.motion, axis=0)).max() < MAX_STEP
    # the same figure 20 % faster lasts 20 % less
    fast = schedule(figures, np.arange(0.2, 30.0, 50 / 160), windows, 30.0)
    assert np.isclose(fast[0][0].end_s - fast[0][0].start_s, 8 * 50 / 160)


def test_clock_offsets_and_idle_holds_keep_the_dance_in_time_order(figures, body):
    import copy

    shifted = copy.deepcopy(figures)
    for fig, offsets in zip(shifted, [(-0.3, 0.2, -0.1), (0.3, -0.25, 0.1)], strict=True):
        for hmm, offset in zip(fig.groups.values(), offsets, strict=True):
            hmm.offset_ = offset
    beats = np.arange(0.2, 30.0, 60 / 160)
    windows = _windows([(0, "salsa"), (6, "unknown"), (9, "belly"), (14, "salsa"),
                        (15, "unknown"), (17, "belly")], 30.0)
    syn = synthesize(shifted, body, beats, windows, 30.0, fps=FPS)
    assert {e.figure for e in syn.timeline} >= {IDLE, "salsa_basic", "belly_hips"}
    assert np.all(np.isfinite(syn.motion))
    assert np.abs(np.diff(syn.motion, axis=0)).max() < MAX_STEP


def test_same_seed_same_dance(figures, body):
    beats = np.arange(0.0, 12.0, 0.4)
    windows = _windows([(0, "belly")], 12.0)
    a = synthesize(figures, body, beats, windows, 12.0, variability=0.5, rng=3)
    b = synthesize(figures, body, beats, windows, 12.0, variability=0.5, rng=3)
    c = synthesize(figures, body, beats, windows, 12.0, variability=0.5, rng=4)
    assert np.array_equal(a.motion, b.motion) and not np.array_equal(a.motion, c.motion)


def test_synthesis_errors(figures, body):
    with pytest.raises(InputError, match="no trained figures"):
        synthesize([], body, [0, 1], [], 2.0)
    with pytest.raises(InputError, match="duration_s=0 and fps=30.0 must be positive"):
        synthesize(figures, body, [0, 1], [], 0)
    with pytest.raises(InputError, match="variability must be >= 0"):
        synthesize(figures, body, [0, 1], [], 2.0, variability=-1)


def test_a_track_of_two_frames_is_danced_without_beat_alignment(figures, body):
    syn = synthesize(figures, body, [0.0, 0.03, 0.06], _windows([(0, "salsa")], 2.0), 0.05)
    assert syn.motion.shape == (2, 22) and np.all(np.isfinite(syn.motion))


def test_poses_passed_through_keep_the_paths_pace():
    # Key frames without holds (one per pose): the motion is the spline through them,
    # travelled at the pace of time (it does not stop at each pose).
    from scipy.interpolate import CubicSpline

    from dancebench.motion.path import eased_spline

    times = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    values = np.array([[0.0], [0.1], [0.3], [0.35], [0.4]])  # gentle: the spline is kept
    t = np.linspace(0.0, 4.0, 81)
    np.testing.assert_allclose(eased_spline(times, values, t), CubicSpline(times, values)(t),
                               atol=1e-9)
    held = eased_spline(np.repeat(times, 2) + np.tile([-0.2, 0.2], 5), np.repeat(values, 2, 0),
                         t)
    assert np.all(held[(t > 0.8) & (t < 1.2)] == values[1])  # a held pose stays still
