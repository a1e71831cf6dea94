"""A table of broken takes and configs, each run through the command a user would run.

Issue 18, requirement 8: every damage the issue's campaign found, applied to a copy of
one tiny take (module fixture), gives a one-line error naming the file, key or value and
exit 2 before any work, or exit 1 from ``check``, never a traceback and never exit 0.
Broken models (a planted figure model) are refused by their reader, naming the folder.
The readers' property tests are in ``test_fuzz_readers.py``; the signal tests in
``test_output_signals.py``; the gate's in ``test_gate.py``.
"""

import json
import os
import re
import shutil

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from outdir_fixtures import TINY
from test_fuzz_readers import (
    FUZZ,
    _figure_model,
    json_values,
    loads_or_refuses,
    mutated,
    no_hang,
)

from dancebench.audio.genre import GenreClassifier
from dancebench.body import Body
from dancebench.cli import main
from dancebench.errors import ModelError
from dancebench.io import load_take
from dancebench.io.capture import check_capture
from dancebench.motion.figures import load_figures, save_figures
from synth_data.bodies import default_body_spec
from synth_data.scenarios import generate


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    return generate("random", seed=3, out=tmp_path_factory.mktemp("broken") / "take", **TINY)


def _meta(**changes):
    def damage(path):
        meta = json.loads((path / "take.json").read_text())
        meta.update(changes)
        (path / "take.json").write_text(json.dumps(meta))
    return damage


def _write(name, data):
    def damage(path):
        (path / name).write_bytes(data)
    return damage


def _fifo(name):
    def damage(path):
        (path / name).unlink()
        os.mkfifo(path / name)
    return damage


def _link(name, target):
    def damage(path):
        (path / name).unlink()
        (path / name).symlink_to(target)
    return damage


def _swap_video(path):
    shutil.copy(path / "video" / "cam01.mp4", path / "video" / "cam00.mp4")


def _drop_marker(path):
    body = json.loads((path / "body.json").read_text())
    body["markers"] = body["markers"][1:]
    (path / "body.json").write_text(json.dumps(body))


def _camera_value(old, new):
    def damage(path):
        text = (path / "cameras.toml").read_text()
        assert old in text
        (path / "cameras.toml").write_text(text.replace(old, new, 1))
    return damage


def _outside(path):
    (path / "audio.wav").rename(path.parent / "elsewhere.wav")
    (path / "audio.wav").symlink_to(path.parent / "elsewhere.wav")


#: (case id, damage, file the message names, what it says)
TAKE_CASES = [
    ("fps-0", _meta(fps=0), "take.json", "fps = 0, expected a finite number > 0"),
    ("fps-string", _meta(fps="30"), "take.json", "fps = '30', expected a finite number"),
    ("fps-true", _meta(fps=True), "take.json", "fps = True"),
    ("sample-rate-0", _meta(sample_rate=0), "take.json", "sample_rate = 0, expected an "
                                                         "integer >= 1"),
    ("n-frames-negative", _meta(n_frames=-3), "take.json", "n_frames = -3"),
    ("video-parent-path", _meta(videos={"cam00": "../cam00.mp4", "cam01": "video/cam01.mp4"}),
     "take.json", "inside it"),
    ("video-absolute-path", _meta(videos={"cam00": "/etc/passwd", "cam01": "video/cam01.mp4"}),
     "take.json", "inside it"),
    ("listed-file-outside", _meta(files={"../x": "0" * 64}), "take.json", "inside"),
    ("take-json-binary", _write("take.json", bytes(range(256)) * 4), "take.json", ""),
    ("take-json-empty", _write("take.json", b""), "take.json", ""),
    ("take-json-fifo", _fifo("take.json"), "take.json", "named pipe"),
    ("take-json-dev-zero", _link("take.json", "/dev/zero"), "take.json", "to /dev/zero"),
    ("video-swapped", _swap_video, "cam00.mp4", "sha256 differs from take.json"),
    ("body-marker-removed", _drop_marker, "body.json", "sha256 differs from take.json"),
    ("body-json-fifo", _fifo("body.json"), "body.json", "named pipe"),
    ("cameras-nan", _camera_value("rotation = [", "rotation = [nan, "), "cameras.toml", ""),
    ("cameras-string", _camera_value("rotation = [", 'rotation = ["x", '), "cameras.toml", ""),
    ("segments-binary", _write("segments.csv", b"\x00\xff" * 64), "segments.csv", ""),
    ("audio-truncated", _write("audio.wav", b"RIFF\x00\x00"), "audio.wav", ""),
    ("audio-outside", _outside, "audio.wav", "leads outside the take folder"),
]


@pytest.mark.parametrize("case, damage, named, says", TAKE_CASES, ids=[c[0] for c in TAKE_CASES])
def test_a_broken_take_is_one_clear_error(take, tmp_path, capsys, case, damage, named, says):
    copy = shutil.copytree(take, tmp_path / "take", symlinks=True)
    damage(copy)
    out = tmp_path / "capture"
    assert main(["capture", str(copy), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("dancebench capture: error: ") and named in err and says in err, err
    assert not out.exists()
    assert main(["check", str(copy)]) == 1
    assert "found a problem" in capsys.readouterr().out


#: (case id, TOML text of a bench config, what the message says)
CONFIG_CASES = [
    ("n-states-string", '[audio]\nn_states = "six"\n', "[audio]: n_states = 'six'"),
    ("n-states-negative", "[audio]\nn_states = -1\n", "[audio]: n_states = -1"),
    ("window-zero", "[audio]\nwindow_s = 0\n", "[audio]: window_s = 0"),
    ("n-cameras-fraction", "[world]\nn_cameras = 4.5\n", "[world]: n_cameras = 4.5"),
    ("saturation-seven", "[motion]\nsaturation_fraction = 7\n",
     "[motion]: saturation_fraction = 7"),
    ("velocity-huge", "[capture.apf]\nvelocity = 1e308\n", "velocity = 1e+308 out of range"),
    ("sigma-infinite", "[capture.apf]\nsigma_torso_rad = inf\n", "sigma_torso_rad = inf"),
    ("name-parent", 'name = "../../x"\n', "name"),
    ("name-absolute", 'name = "/some/abs/path"\n', "name"),
    ("unknown-table", "[wrold]\nn_cameras = 2\n", "unknown tables or keys ['wrold']"),
    ("not-toml", "this is = = not toml\n", "bad.toml"),
]


@pytest.mark.parametrize("case, text, says", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_a_broken_bench_config_is_refused_before_any_work(tmp_path, capsys, case, text, says):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    argv = ["bench", "--preset", "smoke", "--worlds", "1", "--config", str(config), "--cache",
            str(tmp_path / "cache"), "--out", str(tmp_path / "report")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(config) in err and says in err, err
    assert not (tmp_path / "cache").exists() and not (tmp_path / "report").exists()


@pytest.fixture(scope="module")
def capture(take, tmp_path_factory):
    out = tmp_path_factory.mktemp("broken") / "capture"
    assert main(["capture", str(take), "--out", str(out), "--quiet", "--tracker",
                 "triangulate"]) == 0
    return out


@FUZZ
@given(data=st.data())
def test_fuzz_capture_json(take, capture, tmp_path_factory, data):
    """``capture.json`` as ``train`` reads it: the record loads or is refused, named."""
    folder = tmp_path_factory.mktemp("fz")
    shutil.copy(capture / "capture.json", folder / "capture.json")
    doc = json.loads((folder / "capture.json").read_text())
    (folder / "capture.json").write_text(json.dumps(data.draw(mutated(doc, json_values))))
    loads_or_refuses(lambda p: check_capture(p, load_take(take)), folder,
                     named=folder / "capture.json")


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A stored figure model with planted (not fitted) parameters."""
    body = Body(default_body_spec())
    folder = tmp_path_factory.mktemp("broken") / "figures"
    save_figures([_figure_model(body, np.random.default_rng(0))], body, folder)
    return folder


def _arrays_file(name):
    def damage(path):
        doc = json.loads((path / "figures.json").read_text())
        doc["arrays"]["file"] = name
        (path / "figures.json").write_text(json.dumps(doc))
    return damage


#: (case id, damage of the model folder, what the message says)
MODEL_CASES = [
    ("arrays-dev-zero", _link("figures.npz", "/dev/zero"), "leads outside the model folder"),
    ("arrays-elsewhere", _link("figures.npz", "/etc/hostname"), "copy it whole"),
    ("arrays-fifo", _fifo("figures.npz"), "named pipe"),
    ("arrays-parent-path", _arrays_file("../figures.npz"), "must be a file name inside"),
    ("arrays-absolute-path", _arrays_file("/etc/passwd"), "must be a file name inside"),
    ("arrays-truncated", lambda p: (p / "figures.npz").write_bytes(
        (p / "figures.npz").read_bytes()[:100]), "sha256 differs"),
    ("meta-binary", _write("figures.json", bytes(range(256))), "figures.json"),
    ("meta-fifo", _fifo("figures.json"), "named pipe"),
]


@pytest.mark.parametrize("case, damage, says", MODEL_CASES, ids=[c[0] for c in MODEL_CASES])
def test_a_broken_model_is_one_clear_error(model, tmp_path, case, damage, says):
    copy = shutil.copytree(model, tmp_path / "figures", symlinks=True)
    damage(copy)
    with no_hang():
        with pytest.raises(ModelError, match=re.escape(says)) as err:
            load_figures(copy)
    assert str(copy) in str(err.value)


def test_a_genre_model_with_a_link_out_of_its_folder_is_refused(tmp_path):
    folder = tmp_path / "genre"
    folder.mkdir()
    (folder / "genre.npz").symlink_to("/dev/zero")
    with pytest.raises(ModelError, match="genre.npz: leads outside the model folder"):
        GenreClassifier.load(folder)
