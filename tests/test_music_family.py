"""The family of music styles: meters, harmonic rhythm, swing, timing, drift, unknown styles."""

import hashlib

import numpy as np
import pytest

from synth_data import mix as mixing
from synth_data import music
from synth_data.errors import InputError
from synth_data.tempo import DRIFT_PERIODS_S, phase_to_time, tempo_curve

SR = 16000
#: Hashes of renderings made before styles existed (commit 46621f1), audio rounded to 1e-7
#: and beats to 1e-9 so that last-bit differences of the maths library do not matter.
PAPER_SOUND = [
    ("salsa", "constant", 185.0, 1, "f1d655c15d371064ce99f2b3d84a1479"),
    ("belly", "constant", 134.0, 2, "853d9f34c27f0572533808c41462bce4"),
    ("rock", "constant", 120.0, 3, "105086682e79de58ba1ea61166c8c2a4"),
    ("waltz", "constant", 90.0, 4, "8ca835710bd2688c93dfbd2ef37e17e6"),
    ("salsa", "slow-fast", 180.0, 5, "b12e141fcf4467eed78cdd10336537a2"),
]
#: A truth beat is heard when an onset lies this close (s), as in test_music.py.
ONSET_TOLERANCE_S = 0.05
#: Relative tolerance of a measured timing spread: 4 standard errors of an sd from the
#: few hundred notes of the test.
TIMING_SD_REL_TOL = 0.2
#: An unknown style's clips lie this many times farther from the salsa (belly) MFCC
#: centroid than the farthest salsa (belly) clip.
MFCC_SEPARATION = 2.0


def _hash(audio, beats):
    return hashlib.sha256(np.round(audio, 7).tobytes() + np.round(beats, 9).tobytes()) \
        .hexdigest()[:32]


@pytest.mark.parametrize(("genre", "kind", "bpm", "seed", "digest"), PAPER_SOUND)
def test_no_style_is_the_sound_of_before(genre, kind, bpm, seed, digest):
    curve = tempo_curve(kind, bpm, 3.0)
    got = music.render(genre, curve, duration_s=3.0, first_beat_s=0.25, rng=seed)
    assert _hash(*got) == digest
    for same in ({}, music.default_style(genre), {"swing": None}):
        again = music.render(genre, curve, duration_s=3.0, first_beat_s=0.25, rng=seed,
                             style=same)
        np.testing.assert_array_equal(again[0], got[0])


def _perform(genre, bpm, duration_s, style, rng=0, tempo=None):
    tempo = tempo_curve("constant", bpm, duration_s) if tempo is None else tempo
    return music._perform(genre, tempo, int(duration_s * SR), SR, 0.0,
                          np.random.default_rng(rng), music._style(genre, style))


@pytest.mark.parametrize(("meter", "per_bar"), [("2/4", 2), ("3/4", 3), ("4/4", 4), ("6/8", 2)])
def test_beats_of_every_meter_cycle_through_the_bar(meter, per_bar):
    audio, beats = music.render("rock", tempo_curve("constant", 120.0, 4.0), duration_s=4.0,
                                first_beat_s=0.1, rng=1, style={"meter": meter})
    np.testing.assert_allclose(beats[:, 0], 0.1 + 0.5 * np.arange(len(beats)), atol=1e-12)
    np.testing.assert_array_equal(beats[:, 1], np.arange(len(beats)) % per_bar + 1)
    eighths, _, _ = _perform("rock", 120.0, 4.0, {"meter": meter}).notes("bass")
    np.testing.assert_allclose(np.diff(eighths), 1 / (3 if meter == "6/8" else 2), atol=1e-12)


@pytest.mark.parametrize("meter", sorted(music.METERS))
def test_every_genre_sounds_every_beat_in_every_meter(meter):
    import librosa

    for genre in music.GENRES:
        audio, beats = music.render(genre, tempo_curve("constant", 130.0, 4.0), duration_s=4.0,
                                    first_beat_s=0.2, rng=2,
                                    style={"meter": meter, "chord_every": "irregular",
                                           "timing_sd_s": 0.0})
        onsets = librosa.onset.onset_detect(y=audio.astype(np.float32), sr=SR,
                                            hop_length=128, units="time")
        gaps = np.abs(beats[:, 0][:, None] - onsets[None, :]).min(axis=1)
        assert np.all(gaps < ONSET_TOLERANCE_S), genre


def test_patterns_are_carried_bar_by_bar_to_another_meter():
    def positions(meter, pattern, cycle):
        mix = _perform("salsa", 120.0, 8.0, {"meter": meter})
        return mix.positions(pattern, cycle)[:4]

    np.testing.assert_array_equal(positions("4/4", [1, 3], 4), [1, 3, 5, 7])
    np.testing.assert_array_equal(positions("3/4", [1, 3], 4), [1, 2, 4, 5])  # backbeats
    np.testing.assert_array_equal(positions("2/4", [1, 3], 4), [1, 3, 5, 7])  # beat 4 -> 2
    np.testing.assert_allclose(positions("6/8", [0, 0.5], 4), [0, 2 / 3, 2, 2 + 2 / 3])
    np.testing.assert_array_equal(positions("3/4", [0, 5], 8), [0, 4, 6, 10])  # two bars


@pytest.mark.parametrize("swing", [0.1, 0.33])
def test_swing_delays_the_off_beat_eighths_by_its_share(swing):
    tempo = tempo_curve("ramp", 100.0, 6.0, end_bpm=140.0)
    mix = _perform("rock", 100.0, 6.0, {"swing": swing, "timing_sd_s": 0.0}, tempo=tempo)
    phases, times, _ = mix.notes("bass")
    on = np.isclose(phases % 1, 0)
    np.testing.assert_allclose(times[on], phase_to_time(tempo, phases[on]), atol=1e-9)
    np.testing.assert_allclose(times[~on], phase_to_time(tempo, phases[~on] + swing / 2),
                               atol=1e-9)
    # 6/8: the eighths stay, their off-beat sixteenths (the 4/4 pattern's 0.75) move
    mix = _perform("techno", 120.0, 4.0, {"meter": "6/8", "swing": swing, "timing_sd_s": 0.0})
    phases, times, _ = mix.notes("bass")
    sixteenth = np.isclose(phases % 1, 5 / 6)
    assert sixteenth.any() and (~sixteenth).any()
    np.testing.assert_allclose(times[sixteenth], (phases[sixteenth] + swing / 6) * 0.5,
                               atol=1e-9)
    np.testing.assert_allclose(times[~sixteenth], phases[~sixteenth] * 0.5, atol=1e-9)


def test_expressive_timing_has_the_stated_spread_and_does_not_accumulate():
    sd = 0.015
    mix = _perform("rock", 120.0, 80.0, {"timing_sd_s": sd}, rng=3)
    phases, times, _ = mix.notes("bass")
    deviation = (times - phases * 0.5)[phases >= 1]  # hits before t = 0 are held at 0
    assert len(deviation) > 300
    assert np.std(deviation) == pytest.approx(sd, rel=TIMING_SD_REL_TOL)
    half = len(deviation) // 2  # no drift: the late notes are no farther off than the early
    assert abs(np.mean(deviation[half:])) < 4 * sd / np.sqrt(half)
    default = _perform("rock", 120.0, 1.0, None, rng=3).timing_sd
    assert mixing.TIMING_SD_RANGE_S[0] <= default <= mixing.TIMING_SD_RANGE_S[1]


@pytest.mark.parametrize("every", [1, 2, 4, 8])
def test_chords_change_every_stated_number_of_beats(every):
    phases, _, notes = _perform("rock", 120.0, 20.0, {"chord_every": every}).notes("bass")
    changed = phases[1:][np.diff(notes) != 0]  # I-IV-V-IV: every change moves the root
    np.testing.assert_array_equal(changed, np.arange(every, phases[-1] + 0.5, every))


def test_irregular_chords_last_drawn_numbers_of_beats():
    mix = _perform("rock", 120.0, 30.0, {"chord_every": "irregular"})
    phases, _, notes = mix.notes("bass")
    changed = phases[1:][np.diff(notes) != 0]
    np.testing.assert_array_equal(changed, mix.changes[(mix.changes > 0)
                                                       & (mix.changes <= phases[-1])])
    lengths = np.diff(np.r_[0, changed])
    assert set(lengths) <= set(mixing.IRREGULAR_CHORD_BEATS) and len(set(lengths)) >= 3
    # a 6/8 bar is two beats, so the genre's once-a-bar harmony changes every two beats
    phases, _, notes = _perform("rock", 120.0, 8.0, {"meter": "6/8"}).notes("bass")
    np.testing.assert_array_equal(phases[1:][np.diff(notes) != 0], np.arange(2, 16, 2))


def test_a_family_style_is_deterministic_in_the_seed():
    style = music.draw_style("salsa", 5) | {"chord_every": "irregular"}
    curve = tempo_curve("drift", 170.0, 3.0, depth=0.05, rng=1)
    a, beats_a = music.render("salsa", curve, duration_s=3.0, rng=8, style=style)
    b, beats_b = music.render("salsa", curve, duration_s=3.0, rng=8, style=style)
    c, _ = music.render("salsa", curve, duration_s=3.0, rng=9, style=style)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(beats_a, beats_b)
    assert np.abs(a - c).max() > 0.05


def test_drawn_styles_cover_the_family_ranges():
    styles = [music.draw_style("belly", rng) for rng in np.random.default_rng(0).spawn(400)]
    assert {s["meter"] for s in styles} == set(music.METERS)
    assert {s["chord_every"] for s in styles} == set(music.CHORD_EVERY)
    swing = np.array([s["swing"] for s in styles])
    assert np.all((swing >= 0) & (swing <= music.SWING_RANGE[1]))
    assert np.mean(swing == 0) == pytest.approx(music.STRAIGHT_SHARE, abs=0.08)
    assert swing.max() > 0.3
    timing = np.array([s["timing_sd_s"] for s in styles])
    assert np.all((timing >= 0.005) & (timing <= 0.02)) and np.ptp(timing) > 0.01
    assert styles[0] == music.draw_style("belly", np.random.default_rng(0).spawn(1)[0])
    assert all(music._style("belly", s) == s for s in styles[:20])
    assert music._style("belly", {"chord_every": np.int64(8)})["chord_every"] == 8


def test_drift_stays_within_its_depth_and_turns_slowly():
    bpm, depth = 150.0, 0.06
    curve = tempo_curve("drift", bpm, 300.0, depth=depth, rng=4)
    rel = curve[:, 1] / bpm - 1
    assert np.all(np.abs(rel) <= depth) and np.ptp(rel) > depth / 2
    # a sum of sinusoids of periods >= 15 s changes at most 2 pi depth / 15 s per second
    slope = np.abs(np.diff(rel) / np.diff(curve[:, 0]))
    assert slope.max() <= 2 * np.pi * depth / DRIFT_PERIODS_S[0]
    np.testing.assert_array_equal(curve, tempo_curve("drift", bpm, 300.0, depth=depth, rng=4))
    assert np.abs(curve - tempo_curve("drift", bpm, 300.0, depth=depth, rng=5)).max() > 0.1
    with pytest.raises(InputError, match=r"drift depth must be in \[0, 1\), got 1.2"):
        tempo_curve("drift", bpm, 10.0, depth=1.2, rng=0)
    with pytest.raises(InputError, match="'drift' tempo curve needs rng"):
        tempo_curve("drift", bpm, 10.0)


def test_tempi_of_the_family_are_supported():
    for bpm in (60.0, 200.0):
        audio, beats = music.render("jazz", tempo_curve("drift", bpm, 4.0, depth=0.1, rng=0),
                                    duration_s=4.0, rng=0, style={"meter": "6/8"})
        assert len(beats) >= 4 * bpm / 60 * 0.9 - 1


def test_unknown_styles_are_genres_that_sound_unlike_salsa_and_belly():
    import librosa

    assert set(music.UNKNOWN_STYLES) <= set(music.GENRES)
    assert {"salsa", "belly", "rock", "waltz"} <= set(music.GENRES)

    def mfcc(genre, seed):
        audio, _ = music.render(genre, tempo_curve("constant", music.GENRES[genre]["bpm"], 4.0),
                                duration_s=4.0, rng=seed)
        m = librosa.feature.mfcc(y=audio.astype(np.float32), sr=SR, n_mfcc=13)
        return np.r_[m.mean(axis=1), m.std(axis=1)]

    known = {g: np.array([mfcc(g, s) for s in range(3)]) for g in ("salsa", "belly")}
    scale = np.concatenate(list(known.values())).std(axis=0)
    for feats in known.values():
        centre = (feats / scale).mean(axis=0)
        radius = np.linalg.norm(feats / scale - centre, axis=1).max()
        for style in music.UNKNOWN_STYLES:
            for seed in (5, 6):
                distance = np.linalg.norm(mfcc(style, seed) / scale - centre)
                assert distance > MFCC_SEPARATION * radius, style


@pytest.mark.parametrize(("style", "message"), [
    ({"meter": "5/4"}, "meter '5/4' not one of 2/4, 3/4, 4/4, 6/8"),
    ({"chord_every": 3}, "chord_every 3 not one of 1, 2, 4, 8, irregular"),
    ({"swing": 0.5}, "swing 0.5 outside 0-0.33"),
    ({"timing_sd_s": 0.05}, "timing_sd_s 0.05 outside 0-0.02 s"),
    ({"timing_sd_s": "fast"}, "timing_sd_s 'fast' is not a number"),
    ({"tempo": 3}, r"unknown keys \['tempo'\]; known: meter"),
    ("swing", "expected a dict"),
])
def test_bad_styles_are_rejected_with_the_allowed_values(style, message):
    with pytest.raises(InputError, match=message):
        music.render("salsa", tempo_curve("constant", 120.0, 1.0), duration_s=1.0, style=style)
    with pytest.raises(InputError, match="unknown music genre 'polka'"):
        music.draw_style("polka", 0)
