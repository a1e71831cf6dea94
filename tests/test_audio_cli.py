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


@pytest.mark.parametrize("kind, reason", [("silence", "silent"),
                                          ("noise", "no periodicity"),
                                          ("short", "shorter than two beats")])
def test_no_beat_is_reported_not_crashed(tmp_path, capsys, kind, reason):
    rng = np.random.default_rng(0)
    audio = {"silence": np.zeros(16000 * 4), "noise": 0.3 * rng.standard_normal(16000 * 6),
             "short": _music(seconds=0.5)[0]}[kind]
    sf.write(tmp_path / "a.wav", audio, 16000)
    assert main(["analyze-audio", str(tmp_path / "a.wav"), "--out", str(tmp_path / "o")]) == 0
    assert reason in capsys.readouterr().out
    assert _rows(tmp_path / "o" / "beats.csv") == [["time_s"]]
    assert json.loads((tmp_path / "o" / "analysis.json").read_text())["tempo_bpm"] is None


def test_bad_files_give_one_clear_error(tmp_path, capsys):
    audio, _ = _music(seconds=2.0)
    sf.write(tmp_path / "good.wav", audio, 16000, subtype="PCM_16")
    data = (tmp_path / "good.wav").read_bytes()
    (tmp_path / "truncated.wav").write_bytes(data[:len(data) // 2])
    (tmp_path / "corrupt.wav").write_bytes(b"RIFF" + bytes(range(256)) * 20)
    (tmp_path / "song.mp3").write_bytes(data)
    nan = audio.astype(np.float32).copy()
    nan[1000:1010] = np.nan
    sf.write(tmp_path / "nan.wav", nan, 16000, subtype="FLOAT")
    cases = {"truncated.wav": "truncated", "corrupt.wav": "cannot decode audio",
             "song.mp3": "unsupported audio format '.mp3'", "nan.wav": "NaN",
             "missing.wav": "not found"}
    for name, message in cases.items():
        out = tmp_path / f"out-{name}"
        assert main(["analyze-audio", str(tmp_path / name), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert message in err and name in err, (name, err)
        assert not out.exists()
    assert main(["analyze-audio", str(tmp_path / "good.wav"), "--out", str(tmp_path / "o"),
                 "--model", str(tmp_path / "nomodel")]) == 2
    assert "cannot read a genre model" in capsys.readouterr().err
