import numpy as np
import pytest

from dancebench.errors import InputError
from dancebench.metrics.beat_alignment import (
    beat_align,
    beat_align_aist,
    beat_align_score,
    kinematic_beats_aist,
)
from dancebench.metrics.synthesis import (
    boundary_offsets_ms,
    dtw_rms_deg,
    evaluate,
    figure_accuracy,
    figure_reproduction,
    reproduction_table,
    tempo_following,
)
from dancebench.motion.schedule import Entry
from dancebench.studies.synthesis import measure_beat_alignment

FPS = 30.0
#: The state-mean trajectory of the test figure (fast moves between random key poses,
#: which state means flatten) must cut the error of standing still by 40 % (measured: 47 %).
FIDELITY_GAIN = 0.6


def _timeline(spec):
    """[(start, end, figure, genre, bpm)] -> entries."""
    return [Entry(*row) for row in spec]


def test_figure_accuracy_known_answer():
    truth = [(0.0, 10.0, "salsa"), (10.0, 20.0, "belly")]
    timeline = _timeline([(0, 12, "s", "salsa", 120), (12, 20, "b", "belly", 120)])
    # 40 windows; the 4 centred in [10, 12) dance salsa to belly music
    assert figure_accuracy(truth, timeline, known_genres={"salsa", "belly"}) == 0.9
    idle = _timeline([(0, 20, "idle", "unknown", 0)])
    assert figure_accuracy([(0.0, 20.0, "rock")], idle, known_genres={"salsa"}) == 1.0
    assert figure_accuracy(truth, idle, known_genres={"salsa", "belly"}) == 0.0
    assert np.isnan(figure_accuracy([(30.0, 40.0, "salsa")], timeline, known_genres={"salsa"}))
    with pytest.raises(InputError, match="the timeline is empty"):
        figure_accuracy(truth, [], known_genres={"salsa"})
    with pytest.raises(InputError, match="ends before it starts"):
        figure_accuracy(truth, _timeline([(3, 2, "s", "salsa", 1)]), known_genres={"salsa"})


def test_boundary_offsets():
    off = boundary_offsets_ms([1.01, 2.0, 2.97], np.arange(0, 5, 0.5))
    assert np.allclose(off, [10.0, 0.0, 30.0])
    with pytest.raises(InputError, match="no reference beats"):
        boundary_offsets_ms([1.0], [])
    with pytest.raises(InputError, match="figure boundaries contains NaN"):
        boundary_offsets_ms([np.nan], [1.0])


def test_beat_align_score_known_answers():
    beats = np.arange(0, 10, 0.5)
    assert beat_align_score(beats, beats) == 1.0
    assert np.isclose(beat_align_score(beats + 0.05, beats), np.exp(-0.5))
    assert np.isnan(beat_align_score([], beats)) and beat_align_score(beats, []) == 0.0
    # motion beats on every other music beat: FACT direction 1, Bailando direction ~0.5
    both = beat_align(beats, beats[::2])
    assert both["motion_to_music"] == 1.0
    assert np.isclose(both["music_to_motion"], 0.5, atol=1e-3)
    assert np.isclose(both["harmonic_mean"], 2 * 0.5 / 1.5, atol=1e-3)


def test_tempo_following():
    beats = np.arange(0, 20.01, 0.5)  # 120 BPM
    timeline = _timeline([(0, 4, "s", "salsa", 120), (4, 8, "s", "salsa", 126),
                          (8, 12, "s", "salsa", 130), (12, 20, "idle", "unknown", 0)])
    ratios, covered = tempo_following(beats, timeline)
    assert np.allclose(ratios, [1.0, 120 / 126, 120 / 130])
    assert np.isclose(covered, 8 / 20)
    with pytest.raises(InputError, match="at least 2 reference beats"):
        tempo_following([1.0], timeline)


def test_dtw_rms_and_figure_reproduction():
    t = np.linspace(0, 1, 60)
    ref = np.column_stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)])
    warped = np.column_stack([np.sin(2 * np.pi * t ** 1.3), np.cos(2 * np.pi * t ** 1.3)])
    assert dtw_rms_deg(ref, ref) == 0.0
    assert dtw_rms_deg(ref, warped) < 2.0  # time warping is forgiven
    assert np.isclose(dtw_rms_deg(ref, ref + np.radians(1.0)), 1.0)
    out = figure_reproduction(ref, [ref + np.radians(1.0), ref - np.radians(1.0)])
    assert np.isclose(out["model_rms_deg"], 1.0) and np.isclose(out["spread_rms_deg"], 2.0)
    with pytest.raises(InputError, match="the spread needs at least 2"):
        figure_reproduction(ref, [ref])
    with pytest.raises(InputError, match="not \\(T, D\\) with the same D"):
        dtw_rms_deg(ref, ref[:, :1])


def test_evaluate_names_every_score():
    beats = np.arange(0, 10.01, 0.5)
    truth = {"beats": np.column_stack([beats, np.ones_like(beats)]),
             "genres": [(0.0, 10.0, "salsa")]}
    timeline = _timeline([(0, 4, "s", "salsa", 120), (4, 8, "s", "salsa", 120)])
    t = np.arange(300) / FPS
    positions = np.zeros((300, 1, 3))
    positions[:, 0, 0] = np.cos(2 * np.pi * t)  # turning points on the beats
    scores = evaluate(truth, timeline, known_genres={"salsa"}, positions=positions)
    assert list(scores) == ["figure_accuracy", "boundary_offset_median_ms",
                            "boundary_offset_p95_ms", "tempo_ratio_median",
                            "tempo_following_share", "beat_align_motion_to_music",
                            "beat_align_music_to_motion", "beat_align_harmonic_mean",
                            "beat_align_aist"]
    assert scores["figure_accuracy"] == 1.0 and scores["boundary_offset_median_ms"] == 0.0
    assert scores["tempo_ratio_median"] == 1.0
    assert scores["beat_align_harmonic_mean"] > 0.8  # the first and last beat have no minimum
    assert scores["beat_align_aist"] > 0.8


def test_reproduction_table():
    summary = {"figures": {"salsa": {"genre": "salsa", "beats": 8, "bpm": 186.0,
                                     "states": {"torso": 14, "upper": 9, "lower": 12}}}}
    keyposes = {"salsa": {"beats": 8, "torso": 14, "upper": 12, "lower": 13}}
    rows = reproduction_table(summary, keyposes, {"salsa": 185.0})
    table = {r["quantity"]: (r["paper"], r["truth"], r["model"], r["ok"]) for r in rows}
    assert table == {"lower states": (13, 13, 12, True), "upper states": (12, 12, 9, False),
                     "torso states": (14, 14, 14, True), "beats": (8, 8, 8, True),
                     "bpm": (185.0, 185.0, 186.0, True)}
    assert reproduction_table(summary, {})[0]["ok"] is None


def test_figure_fidelity_against_held_out_repetitions():
    from motion_fixtures import default_body, make_take

    from dancebench.metrics.synthesis import figure_fidelity
    from dancebench.motion.features import group_features
    from dancebench.motion.figures import fit_figures
    from dancebench.motion.repetitions import merge_repetitions, repetitions
    from dancebench.motion.timing import figure_timing

    body = default_body()
    angles, segments, beats = make_take(body, figures=("belly_hips",), n_reps=6, seed=0)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = {("belly_hips", g): n for g, n in (("torso", 5), ("upper", 8), ("lower", 6))}
    fig = fit_figures(reps, body, states, figure_timing(beats, segments, FPS))[0]
    held, held_segments, _ = make_take(body, figures=("belly_hips",), n_reps=4, seed=1)
    scores = figure_fidelity(fig, body, held, held_segments)
    # baseline: standing still in the mean pose of the held-out repetitions
    reals = [np.hstack([group_features(held[a:b], body, "torso")[:, 3:], held[a:b, 6:]])
             for _, _, a, b in held_segments]
    still = np.repeat(np.mean(np.vstack(reals), axis=0)[None], len(reals[0]), axis=0)
    baseline = figure_reproduction(still, reals)
    assert scores["spread_rms_deg"] == pytest.approx(baseline["spread_rms_deg"])
    assert scores["model_rms_deg"] < FIDELITY_GAIN * baseline["model_rms_deg"]
    with pytest.raises(InputError, match="no repetition of figure 'belly_hips'"):
        figure_fidelity(fig, body, held, [])


def test_beat_alignment_raises_the_beat_align_score_on_world_takes():
    aligned = measure_beat_alignment(seeds=[0])
    free = measure_beat_alignment(seeds=[0], align=False)
    assert [r["genre"] for r in aligned] == ["salsa", "belly"]
    for a, f in zip(aligned, free, strict=True):
        assert a["truth"] == f["truth"] and 0.2 < a["truth"] < 0.7
        assert a["synthesis"] > f["synthesis"] + 0.02
        assert a["max_step"] < 0.48  # the world's dancers' largest step between frames


def _stop_and_go(fps, *, duration_s=4.0, first_stop_s=0.25, period_s=0.5, joints=3):
    """Joints moving forward that stop (speed exactly 0) at first_stop_s + k period_s."""
    t = np.arange(int(round(duration_s * fps)) + 1) / fps
    phase = 2 * np.pi * (t - first_stop_s) / period_s
    x = (t - first_stop_s) - np.sin(phase) * period_s / (2 * np.pi)   # speed 1 - cos(phase)
    pos = np.zeros((len(t), joints, 3))
    pos[:, :, 0] = x[:, None] + np.arange(joints)
    return pos, first_stop_s + period_s * np.arange(int(duration_s / period_s))


def test_aist_beat_align_known_answers():
    # at 30 frames/s the stops fall on the midpoints of frame pairs: found exactly
    pos, stops = _stop_and_go(FPS)
    assert np.allclose(kinematic_beats_aist(pos, fps=FPS), stops)
    assert np.isclose(beat_align_aist(stops, pos, fps=FPS), 1.0)
    # music 50 ms (one sigma) after every stop: exp(-1/2)
    assert np.isclose(beat_align_aist(stops + 0.05, pos, fps=FPS), np.exp(-0.5))
    # beats beyond the motion are not scored; none within it gives NaN
    assert np.isclose(beat_align_aist(np.r_[stops, 9.0, 12.0], pos, fps=FPS), 1.0)
    assert np.isnan(beat_align_aist([9.0], pos, fps=FPS))


def test_aist_beat_align_is_fps_independent():
    # stops off the sample grid are found within half a frame at any rate (a stop exactly
    # on a frame gives two equal speed samples, no strict minimum, as in the reference)
    for fps in (30.0, 60.0, 120.0):
        pos, stops = _stop_and_go(fps, first_stop_s=0.31)
        found = kinematic_beats_aist(pos, fps=fps)
        assert len(found) == len(stops) and np.abs(found - stops).max() <= 0.5 / fps + 1e-9
        assert beat_align_aist(stops, pos, fps=fps) > np.exp(-0.5 * (0.5 / fps / 0.05) ** 2)


def test_aist_beat_align_degenerate_motion():
    # constant velocity (steps exact in binary): no speed minimum, so no kinematic beat
    steady = np.zeros((90, 2, 3))
    steady[:, :, 0] = 0.125 * np.arange(90)[:, None]
    assert len(kinematic_beats_aist(steady, fps=FPS)) == 0
    assert beat_align_aist([0.5, 1.0, 1.5], steady, fps=FPS) == 0.0
    assert len(kinematic_beats_aist(steady[:3], fps=FPS)) == 0   # too short for a minimum
    with pytest.raises(InputError, match=r"expected \(T, J, 3\) with T >= 1"):
        kinematic_beats_aist(np.zeros((0, 2, 3)), fps=FPS)
    bad = steady.copy()
    bad[7, 1, 2] = np.inf
    with pytest.raises(InputError, match="non-finite values \\(first at frame 7\\)"):
        beat_align_aist([0.5], bad, fps=FPS)
    with pytest.raises(InputError, match="sigma_s=0 must be positive"):
        beat_align_aist([0.5], steady, fps=FPS, sigma_s=0)
