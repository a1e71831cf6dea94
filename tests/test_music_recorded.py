"""Recorded-sounding music (lab and field realism): note lists, FluidSynth, the master chain."""

import mido
import numpy as np
import pytest

from synth_data import arrangement, instruments, music, scenarios
from synth_data.arrangement import DRUMS, NOTE_DTYPE
from synth_data.errors import InputError
from synth_data.tempo import beat_times, tempo_curve

SR = 16000


def _notes(genre, meter, bpm=120.0, duration=8.0, first=0.3, seed=0, timing=0.0):
    style = {**music.default_style(genre), "meter": meter, "timing_sd_s": timing}
    curve = tempo_curve("constant", bpm, duration)
    notes = arrangement.arrange(genre, curve, duration_s=duration, first_beat_s=first,
                                rng=np.random.default_rng(seed),
                                style=music._style(genre, style),
                                native=music.GENRES[genre]["meter"])
    beats = beat_times(curve, duration_s=duration, first_beat_s=first,
                       beats_per_bar=music.METERS[meter][0])
    return notes, beats


@pytest.mark.parametrize("genre", sorted(arrangement.ARRANGERS))
@pytest.mark.parametrize("meter", ["3/4", "4/4", "6/8"])
def test_every_beat_of_every_style_and_meter_is_played(genre, meter):
    notes, beats = _notes(genre, meter)
    onsets = notes["onset_s"]
    gaps = np.abs(beats[:, 0][:, None] - onsets[None, :]).min(axis=1)
    assert gaps.max() < 1e-9  # no timing noise: a note exactly on every beat
    assert np.all(np.diff(onsets) >= 0) and onsets.max() < 8.0
    assert notes["velocity"].min() >= 1 and notes["velocity"].max() <= 127


def test_downbeats_are_accented_within_a_part():
    notes, beats = _notes("salsa", "4/4", duration=20.0)
    bell = notes[(notes["program"] == DRUMS) & (notes["pitch"] == arrangement.COWBELL)]
    down = np.isin(np.round(bell["onset_s"], 9), np.round(beats[beats[:, 1] == 1, 0], 9))
    ratio = bell["velocity"][down].mean() / bell["velocity"][~down].mean()
    assert ratio == pytest.approx(arrangement.ACCENTS[0] / arrangement.ACCENTS[1], rel=0.08)


def test_timing_noise_moves_notes_off_the_grid():
    notes, beats = _notes("rock", "4/4", timing=0.01)
    gaps = np.abs(beats[:, 0][:, None] - notes["onset_s"][None, :]).min(axis=1)
    assert 0 < np.median(gaps) < 0.02


def test_rubato_has_no_steady_pulse():
    notes = arrangement.rubato(30.0, 60, np.random.default_rng(4))
    chord_onsets = np.unique(np.round(notes["onset_s"], 3))
    ioi = np.diff(chord_onsets)
    assert len(notes) > 20 and np.std(ioi) / np.mean(ioi) > 0.4


def test_midi_file_keeps_onsets_programs_and_the_drum_channel():
    notes = np.array([(0.25, 0.5, 60, 100, 0), (0.50012, 0.1, 36, 90, DRUMS),
                      (1.0, 0.5, 40, 80, 32)], NOTE_DTYPE)
    midi = instruments.to_midi(notes)
    seconds, ons = 0.0, []
    for msg in midi.tracks[0]:
        seconds += msg.time / instruments.TICKS_PER_S  # one beat per second
        if msg.type == "note_on" and msg.velocity > 0:
            ons.append((round(seconds, 4), msg.note, msg.channel))
    assert ons == [(0.25, 60, 0), (0.5001, 36, 9), (1.0, 40, 1)]
    programs = {m.channel: m.program for m in midi.tracks[0] if m.type == "program_change"}
    assert programs == {0: 0, 1: 32}
    assert isinstance(midi, mido.MidiFile)


def test_fluidsynth_sounds_a_note_where_it_was_written():
    notes = np.array([(0.5, 0.3, 38, 120, DRUMS)], NOTE_DTYPE)
    audio = instruments.render(notes, 1.0)
    rate = instruments.RENDER_RATE
    assert audio.shape == (rate,)
    before, after = np.abs(audio[:int(0.49 * rate)]).max(), np.abs(audio[int(0.5 * rate):]).max()
    assert before < 1e-6 < after
    first = np.argmax(np.abs(audio) > 0.05 * after) / rate
    assert 0.5 <= first < 0.51


@pytest.mark.parametrize("realism", ["lab", "field"])
def test_recorded_music_is_deterministic_and_depends_on_the_seed(realism):
    curve = tempo_curve("constant", 130.0, 3.0)
    a, beats = music.render("belly", curve, duration_s=3.0, rng=5, realism=realism)
    b, _ = music.render("belly", curve, duration_s=3.0, rng=5, realism=realism)
    c, _ = music.render("belly", curve, duration_s=3.0, rng=6, realism=realism)
    assert a.shape == (3 * SR,) and np.abs(a).max() <= music.PEAK + 1e-12
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    np.testing.assert_array_equal(beats, beat_times(curve, duration_s=3.0, beats_per_bar=4))


def test_rubato_has_no_beats_and_no_studio_rendering():
    curve = tempo_curve("constant", 100.0, 2.0)
    audio, beats = music.render("rubato", curve, duration_s=2.0, rng=1, realism="lab")
    assert beats.shape == (0, 2) and np.abs(audio).max() > 0
    with pytest.raises(InputError, match="rubato"):
        music.render("rubato", curve, duration_s=2.0, rng=1)
    with pytest.raises(InputError, match="realism 'live'"):
        music.render("salsa", curve, duration_s=2.0, rng=1, realism="live")


def test_a_lab_track_keeps_the_studio_truth():
    studio = scenarios.build("unknown", preset="smoke", seed=3, duration_s=3)
    lab = scenarios.build("unknown", preset="smoke", seed=3, duration_s=3, music_realism="lab")
    np.testing.assert_array_equal(studio.beats, lab.beats)
    np.testing.assert_array_equal(studio.tempo, lab.tempo)
    assert studio.audio.shape == lab.audio.shape and not np.allclose(studio.audio, lab.audio)
    with pytest.raises(InputError, match="music_realism"):
        scenarios.get_preset("smoke").replace(music_realism="concert")


def test_a_missing_soundfont_is_named(monkeypatch, tmp_path):
    monkeypatch.setenv("DANCEBENCH_SOUNDFONT", str(tmp_path / "none.sf2"))
    with pytest.raises(instruments.MissingSynthError, match="none.sf2"):
        instruments.render(np.zeros(0, NOTE_DTYPE), 1.0)


def test_an_unknown_rubato_track_has_no_truth_beats_and_needs_recorded_music():
    track = scenarios.build("unknown", preset="smoke", seed=2, duration_s=2,
                            music_realism="lab", style="rubato")
    assert track.beats.shape == (0, 2) and track.genres[0][2] == "none"
    assert np.abs(track.audio).max() > 0
    with pytest.raises(InputError, match="rubato"):
        scenarios.build("unknown", preset="smoke", seed=2, duration_s=2, style="rubato")


def test_parts_other_than_the_anchor_rest_in_whole_phrases():
    notes, beats = _notes("rock", "4/4", bpm=180.0, duration=60.0, seed=1)
    bar = 4 * arrangement.PHRASE_BARS
    phrase = np.floor((notes["onset_s"] - 0.3) * 180.0 / 60.0 / bar + 1e-9)  # no timing noise
    n_phrases = int(np.ceil(len(beats) / bar))
    plays = {(int(p), int(pr)) for p, pr in zip(notes["program"], phrase, strict=True)}
    guitar = [(arrangement.DIST_GUITAR, k) in plays for k in range(n_phrases)]
    hat = [(DRUMS, k) in plays for k in range(n_phrases)]
    assert all(hat) and not all(guitar) and any(guitar)
