from pathlib import Path

import numpy as np
import pytest

from synth_data import dances, family, scenarios, tracks
from synth_data.bodies import default_body_spec
from synth_data.choreography import default_figure
from synth_data.errors import InputError, UnknownNameError
from synth_data.humanoid import Humanoid
from synth_data.scenarios import PRESETS, Preset
from synth_data.skeleton import Skeleton
from synth_data.tempo import tempo_curve

REAL_CLIP = (Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
             / "cmu_60_01_salsa_lead_scaled.bvh")
SHORT = Preset("short", duration_s=8.0)
#: The ankle rest height of the default body (m) and how exactly feet are planted.
ANKLE_REST_M = 0.07
PLANT_TOL_M = 1e-9
#: The basic step stays in place within this travel (m) of the origin.
MAX_TRAVEL_M = 0.3


@pytest.fixture(scope="module")
def body():
    return Skeleton(default_body_spec())


@pytest.fixture(scope="module", params=["salsa-train", "belly-train"])
def take(request):
    return request.param, scenarios.get(request.param).factory(SHORT, np.random.default_rng(3))


def test_segments_span_one_figure_each_and_start_on_beats(take):
    name, perf = take
    beats_per_figure = perf.keyposes[perf.genres[0][2]]["beats"]
    assert beats_per_figure == {"salsa-train": 8, "belly-train": 3}[name]
    beat_frames = perf.beats[:, 0] * perf.fps
    assert len(perf.segments) >= 2
    ends, starts = [s[3] for s in perf.segments[:-1]], [s[2] for s in perf.segments[1:]]
    assert ends == starts  # back to back
    for figure, genre, start, end in perf.segments:
        assert (figure, genre) == (perf.genres[0][2],) * 2
        first = np.argmin(np.abs(beat_frames - start))
        assert abs(beat_frames[first] - start) <= 0.5  # on a beat, within half a frame
        assert abs(beat_frames[first + beats_per_figure] - end) <= 0.5
        assert 0 <= start < end <= perf.n_frames


def test_performance_shapes_limits_feet_and_travel(take, body):
    _, perf = take
    assert perf.angles.shape == (SHORT.n_frames, 22)
    assert perf.audio.shape == (int(SHORT.duration_s * SHORT.sample_rate),)
    assert np.all((perf.angles >= body.lower) & (perf.angles <= body.upper))
    joints, _ = Humanoid(body).positions(perf.angles)  # the world's own (MuJoCo) kinematics
    ankles = joints[:, [body.joint_index("l_ankle"), body.joint_index("r_ankle")]]
    np.testing.assert_allclose(ankles[..., 2].min(axis=1), ANKLE_REST_M, atol=PLANT_TOL_M)
    assert np.abs(perf.angles[:, :2]).max() < MAX_TRAVEL_M
    assert perf.genres == [(0.0, SHORT.duration_s, perf.genres[0][2])]
    assert np.all(np.diff(perf.beats[:, 0]) > 0)


@pytest.mark.parametrize("name", ["salsa-train", "belly-test", "mixed", "tempo-ramp", "unknown",
                                  "belly-music"])
def test_same_seed_same_world_other_seed_differs(name):
    factory = scenarios.get(name).factory
    preset = PRESETS["smoke"]
    a, b = (factory(preset, np.random.default_rng(1)) for _ in range(2))
    c = factory(preset, np.random.default_rng(2))
    np.testing.assert_array_equal(a.audio, b.audio)
    np.testing.assert_array_equal(a.beats, b.beats)
    assert not np.array_equal(a.audio, c.audio)
    if hasattr(a, "angles"):
        np.testing.assert_array_equal(a.angles, b.angles)
        assert not np.array_equal(a.angles, c.angles)


def test_held_out_takes_differ_from_training_takes_of_the_same_seed():
    preset = PRESETS["smoke"]
    train = dances.salsa_train_take(preset, np.random.default_rng(0))
    test = dances.salsa_test_take(preset, np.random.default_rng(0))
    assert not np.array_equal(train.angles, test.angles)
    assert train.config["bpm"] != test.config["bpm"]


@pytest.mark.parametrize("seed", range(4))
def test_mixed_track_is_salsa_then_belly_then_salsa(seed):
    track = tracks.mixed_track(SHORT, np.random.default_rng(seed))
    assert [g for _, _, g in track.genres] == ["salsa", "belly", "salsa"]
    edges = [track.genres[0][0]] + [e for _, e, _ in track.genres]
    assert edges[0] == 0.0 and edges[-1] == pytest.approx(SHORT.duration_s)
    assert all(track.genres[i][1] == track.genres[i + 1][0] for i in range(2))
    assert len(track.audio) == SHORT.duration_s * SHORT.sample_rate
    assert np.all(np.diff(track.beats[:, 0]) > 0)
    belly = (track.tempo[:, 0] >= track.genres[1][0]) & (track.tempo[:, 0] < track.genres[1][1])
    assert np.all(track.tempo[belly, 1] < 150) and track.tempo[0, 1] > 170
    # a new section starts on a beat
    assert np.min(np.abs(track.beats[:, 0] - track.genres[1][0])) < 1e-9


def test_tempo_ramp_slows_down_then_speeds_up():
    track = tracks.tempo_ramp_track(SHORT, np.random.default_rng(0))
    bpm = 60.0 / np.diff(track.beats[:, 0])
    slow, fast = np.argmin(bpm), np.argmax(bpm)
    assert 0 < slow < fast
    assert bpm[slow] < 0.8 * bpm[0] and bpm[fast] > 1.2 * bpm[0]


def test_unknown_track_is_neither_genre():
    for style in tracks.UNKNOWN_GENRES:
        track = tracks.unknown_track(SHORT, np.random.default_rng(0), style=style)
        assert track.genres == [(0.0, pytest.approx(SHORT.duration_s), "none")]
        assert track.config["style"] == style


@pytest.mark.parametrize("genre", ["salsa", "belly"])
def test_music_tracks_are_one_genre_and_new_music_for_every_index(genre):
    factory = scenarios.get(f"{genre}-music").factory
    first, second = (factory(SHORT, np.random.default_rng(0), index=i) for i in (0, 1))
    assert first.genres == [(0.0, pytest.approx(SHORT.duration_s), genre)]
    assert not np.array_equal(first.audio, second.audio)
    # never the music of a take, or of a test track, of the same seed
    n = len(first.audio) // 3
    mixed = tracks.mixed_track(SHORT, np.random.default_rng(0))
    take = scenarios.get(f"{genre}-train").factory(SHORT, np.random.default_rng(0))
    for other in (mixed.audio[:n], mixed.audio[n:2 * n], take.audio[:n]):
        assert abs(np.corrcoef(first.audio[:n], other[:n])[0, 1]) < 0.5
    with pytest.raises(InputError, match="index"):
        factory(SHORT, np.random.default_rng(0), index=-1)


def test_registry_lists_the_paper_scenarios():
    assert {"salsa-train", "belly-train", "salsa-test", "belly-test", "bvh", "mixed",
            "tempo-ramp", "unknown"} <= set(scenarios.names())
    assert scenarios.get("mixed").kind == "track" and scenarios.get("salsa-test").kind == "take"
    with pytest.raises(UnknownNameError, match="known: belly-music, belly-test, belly-train, bvh"):
        scenarios.get("tango")


def test_options_are_converted_and_checked():
    perf = dances.salsa_train_take(PRESETS["smoke"], np.random.default_rng(0), bpm="180",
                                   variability=0)
    assert perf.config["bpm"] == 180.0 and perf.config["variability"] == 0.0
    with pytest.raises(InputError, match=r"unknown options \['speed'\]"):
        dances.belly_train_take(PRESETS["smoke"], np.random.default_rng(0), speed=2)
    with pytest.raises(InputError, match="option variability='lots': expected a number"):
        dances.belly_train_take(PRESETS["smoke"], np.random.default_rng(0), variability="lots")
    with pytest.raises(InputError, match="outside the supported 40-300 BPM"):
        dances.salsa_train_take(PRESETS["smoke"], np.random.default_rng(0), bpm=500)
    ramp = dances.belly_train_take(PRESETS["smoke"], np.random.default_rng(0), bpm=120,
                                   tempo_kind="ramp")
    np.testing.assert_allclose(ramp.tempo[:, 1], [120.0, 132.0])
    with pytest.raises(InputError, match="unknown tempo curve kind 'jumpy'"):
        dances.belly_train_take(PRESETS["smoke"], np.random.default_rng(0), tempo_kind="jumpy")
    with pytest.raises(InputError, match="style 'polka' not one of"):
        tracks.unknown_track(PRESETS["smoke"], np.random.default_rng(0), style="polka")


def test_more_key_poses_than_frames_per_repetition_is_rejected(body):
    figure = default_figure("salsa", body, torso=30)
    with pytest.raises(InputError, match=r"30 key poses per repetition but a repetition of 8 "
                                         r"beats at 300 BPM spans only 16.0 frames at 10 fps"):
        dances.dance(figure, body, tempo_curve("constant", 300.0, 4.0), n_frames=40, fps=10.0,
                     first_beat_s=0.0)


def test_bvh_take_needs_a_file_and_drives_the_body(body):
    with pytest.raises(InputError, match="needs a motion-capture file: --set bvh=FILE"):
        dances.bvh_take(PRESETS["smoke"], np.random.default_rng(0))
    if not REAL_CLIP.exists():
        pytest.skip(f"{REAL_CLIP} not present")
    perf = dances.bvh_take(PRESETS["smoke"], np.random.default_rng(0), bvh=str(REAL_CLIP))
    assert perf.angles.shape == (PRESETS["smoke"].n_frames, 22)
    assert np.all((perf.angles >= body.lower) & (perf.angles <= body.upper))
    assert perf.segments == [("bvh", "salsa", 0, PRESETS["smoke"].n_frames)]
    assert np.ptp(perf.angles[:, body.dof_names.index("l_elbow")]) > 0.1  # it moves


def test_an_empty_dance_is_rejected(body):
    with pytest.raises(InputError, match="a dance needs n_frames >= 1 and fps > 0, got 0"):
        dances.dance(default_figure("belly", body), body, tempo_curve("constant", 134.0, 1.0),
                     n_frames=0, fps=30.0, first_beat_s=0.0)


@pytest.mark.parametrize("seed", [10000, 10001, 10002])
def test_family_takes_repeat_the_cards_figure_on_its_beats(seed):
    card = family.world_card(seed)
    for genre in ("salsa", "belly"):
        perf = scenarios.get(f"{genre}-train").factory(SHORT, np.random.default_rng(seed),
                                                       card=card)
        beats = card["genres"][genre]["beats"]
        assert perf.keyposes[genre]["beats"] == beats
        beat_frames = perf.beats[:, 0] * perf.fps
        for _, _, start, end in perf.segments:
            first = np.argmin(np.abs(beat_frames - start))
            assert abs(beat_frames[first] - start) <= 0.5
            if first + beats < len(beat_frames):
                assert abs(beat_frames[first + beats] - end) <= 0.5
        assert [s[3] for s in perf.segments[:-1]] == [s[2] for s in perf.segments[1:]]
        skeleton = Skeleton(perf.body_spec)
        assert np.all(perf.angles >= skeleton.lower) and np.all(perf.angles <= skeleton.upper)
        assert np.abs(perf.angles[:, :2]).max() < MAX_TRAVEL_M


def test_a_take_of_a_figure_without_holds_has_no_held_frames():
    card = family.world_card(10000)
    card["genres"]["belly"]["hold_share"] = 0.0
    perf = scenarios.get("belly-train").factory(SHORT, np.random.default_rng(0), card=card)
    skeleton = Skeleton(perf.body_spec)
    assert perf.keyposes["belly"]["hold_share"] == 0.0
    for group in ("torso", "upper", "lower"):
        angles = perf.angles[:, skeleton.group_indices(group)]
        speed = np.linalg.norm(np.diff(angles, axis=0), axis=1)
        assert speed.min() > 0.05 * np.median(speed), group  # never still, not for a frame
    held = dict(card, genres={**card["genres"], "belly": {**card["genres"]["belly"],
                                                          "hold_share": 0.5}})
    perf = scenarios.get("belly-train").factory(SHORT, np.random.default_rng(0), card=held)
    upper = perf.angles[:, Skeleton(perf.body_spec).group_indices("upper")]
    speed = np.linalg.norm(np.diff(upper, axis=0), axis=1)
    assert speed.min() < 0.05 * np.median(speed)  # the same figure held does stop
