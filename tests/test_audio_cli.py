"""`dancebench analyze-audio`: files written, any rate and channel count, every bad input."""

import csv
import json

import numpy as np
import pytest
import soundfile as sf

from dancebench.audio.genre import GenreClassifier
from dancebench.cli import main
from synth_data import music
from synth_data.tempo import tempo_curve


def _music(genre="salsa", seconds=8.0, seed=0, sr=16000):
    bpm = music.GENRES[genre]["bpm"]
    return music.render(genre, tempo_curve("constant", bpm, seconds), duration_s=seconds,
                        sample_rate=sr, rng=seed)


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_stereo_flac_at_44k(tmp_path, capsys):
    audio, beats = _music(sr=44100)
    sf.write(tmp_path / "song.flac", np.stack([audio, 0.5 * audio], axis=1), 44100)
    assert main(["analyze-audio", str(tmp_path / "song.flac"), "--out", str(tmp_path / "o"),
                 "--figure"]) == 0
    assert "BPM" in capsys.readouterr().out
    rows = _rows(tmp_path / "o" / "beats.csv")
    assert rows[0] == ["time_s"] and len(rows) > 10
    detected = np.array([float(r[0]) for r in rows[1:]])
    assert np.mean(np.min(np.abs(detected[:, None] - beats[None, :, 0]), axis=1) < 0.07) > 0.9
    tempo = _rows(tmp_path / "o" / "tempo.csv")
    assert tempo[0] == ["time_s", "bpm"] and abs(float(tempo[5][1]) / 185 - 1) < 0.04
    meta = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert meta["sample_rate"] == 16000 and abs(meta["tempo_bpm"] / 185 - 1) < 0.04
    assert np.load(tmp_path / "o" / "onsets.npy").ndim == 1
    assert (tmp_path / "o" / "figure3.png").stat().st_size > 10000
    assert not (tmp_path / "o" / "genre.csv").exists()


def test_genre_table_with_a_model(tmp_path):
    tracks = [_music(g, 6.0, s)[0] for g in ("salsa", "belly") for s in (0, 1)]
    GenreClassifier(n_iter=5).fit(tracks, ["salsa", "salsa", "belly", "belly"]).save(
        tmp_path / "model" / "genre")
    audio, _ = _music("belly", 6.0, seed=4)
    sf.write(tmp_path / "b.wav", audio, 16000, subtype="PCM_16")
    assert main(["analyze-audio", str(tmp_path / "b.wav"), "--out", str(tmp_path / "o"),
                 "--model", str(tmp_path / "model")]) == 0
    rows = _rows(tmp_path / "o" / "genre.csv")
    assert rows[0] == ["start_s", "end_s", "genre", "loglik_belly", "loglik_salsa"]
    assert [r[2] for r in rows[1:]].count("belly") >= 0.9 * (len(rows) - 1)


def _one_beat():
    """4 s of silence but for one decaying 1 kHz click at 1 s."""
    audio, t = np.zeros(16000 * 4), np.arange(800) / 16000
    audio[16000:16800] = np.sin(2 * np.pi * 1000 * t) * np.exp(-40 * t)
    return audio


@pytest.mark.parametrize("kind, reason", [("silence", "silent"),
                                          ("noise", "no periodicity"),
                                          ("short", "shorter than two beats"),
                                          ("one beat", "no periodicity")])
def test_no_beat_is_reported_not_crashed(tmp_path, capsys, kind, reason):
    rng = np.random.default_rng(0)
    audio = {"silence": np.zeros(16000 * 4), "noise": 0.3 * rng.standard_normal(16000 * 6),
             "short": _music(seconds=0.5)[0], "one beat": _one_beat()}[kind]
    sf.write(tmp_path / "a.wav", audio, 16000)
    assert main(["analyze-audio", str(tmp_path / "a.wav"), "--out", str(tmp_path / "o")]) == 0
    assert reason in capsys.readouterr().out
    assert _rows(tmp_path / "o" / "beats.csv") == [["time_s"]]
    assert json.loads((tmp_path / "o" / "analysis.json").read_text())["tempo_bpm"] is None


def _bad_file(tmp_path, name):
    """Write the bad input ``name`` into tmp_path (``missing.wav`` is not written)."""
    audio, _ = _music(seconds=2.0)
    sf.write(tmp_path / "good.wav", audio, 16000, subtype="PCM_16")
    data = (tmp_path / "good.wav").read_bytes()
    if name == "truncated.wav":
        (tmp_path / name).write_bytes(data[:len(data) // 2])
    elif name == "corrupt.wav":
        (tmp_path / name).write_bytes(b"RIFF" + bytes(range(256)) * 20)
    elif name == "notes.wav":
        (tmp_path / name).write_text("this is a text file, renamed\n" * 30)
    elif name in ("nan.wav", "inf.wav"):
        bad = audio.astype(np.float32).copy()
        bad[1000:1010] = np.nan if name == "nan.wav" else np.inf
        sf.write(tmp_path / name, bad, 16000, subtype="FLOAT")
    elif name == "tiny.wav":
        sf.write(tmp_path / name, audio[:200], 16000)


@pytest.mark.parametrize("name, message", [
    ("truncated.wav", "truncated"), ("corrupt.wav", "cannot decode audio"),
    ("notes.wav", "not audio, the file holds text"), ("nan.wav", "NaN or infinite samples"),
    ("inf.wav", "NaN or infinite samples"), ("missing.wav", "not found"),
    ("tiny.wav", "shorter than one STFT window")])
def test_bad_files_give_one_clear_error(tmp_path, capsys, name, message):
    _bad_file(tmp_path, name)
    out = tmp_path / "out"
    assert main(["analyze-audio", str(tmp_path / name), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and name in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_a_missing_model_is_one_clear_error(tmp_path, capsys):
    _bad_file(tmp_path, "good.wav")
    assert main(["analyze-audio", str(tmp_path / "good.wav"), "--out", str(tmp_path / "o"),
                 "--model", str(tmp_path / "nomodel")]) == 2
    assert "cannot read a genre model" in capsys.readouterr().err


def test_mp3_is_analysed_whatever_its_name(tmp_path, capsys):
    audio, _ = _music(seconds=6.0, sr=44100)
    sf.write(tmp_path / "song.mp3", np.stack([audio, audio], axis=1), 44100, format="MP3")
    assert main(["analyze-audio", str(tmp_path / "song.mp3"), "--out", str(tmp_path / "o")]) == 0
    meta = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert abs(meta["tempo_bpm"] / 185 - 1) < 0.04, meta
