"""The output-folder contract of every command (docs/outputs.md).

Unit tests of :class:`dancebench.outdir.OutputDir`, then every command through the CLI:
an existing folder is refused without ``--force``, a folder dancebench did not make is
never deleted, ``--force`` replaces whole, an error mid-write keeps the old content,
stale hidden folders of dead runs are removed, config names cannot leave ``--out``.
Signals sent to running commands: ``tests/test_output_signals.py``.
"""

import json
import os
import signal
import time
from pathlib import Path

import pytest
from outdir_fixtures import TINY, dead_pid, folder, hidden, snapshot, song_and_model

from dancebench.cli import main
from dancebench.errors import OutputError
from dancebench.outdir import MARKER, OutputDir, check_name, raise_if_interrupted, signals_raise
from synth_data.scenarios import generate


# --------------------------------------------------------------------------- OutputDir
def test_a_new_folder_is_written_whole_with_the_marker(tmp_path):
    with OutputDir(tmp_path / "out", what="test") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".out.tmp-")
        (tmp / "a.txt").write_text("a")
        assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [MARKER, "a.txt"]
    assert json.loads((tmp_path / "out" / MARKER).read_text())["what"] == "test"
    assert hidden(tmp_path) == []


def test_existing_folders_are_refused_or_replaced_whole(tmp_path):
    out = folder(tmp_path / "out")
    with pytest.raises(OutputError, match="exists and is not empty; pass --force"):
        OutputDir(out)
    with OutputDir(out, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "new.txt"]  # not merged
    empty = tmp_path / "empty"
    empty.mkdir()
    with OutputDir(empty) as tmp:  # an empty folder holds nothing to lose
        (tmp / "x").write_text("x")
    assert (empty / "x").exists() and hidden(tmp_path) == []


def test_a_folder_without_the_marker_is_never_deleted(tmp_path):
    thesis = folder(tmp_path / "thesis", marked=False)
    with pytest.raises(OutputError, match="not made by dancebench .* does not delete it"):
        OutputDir(thesis, force=True)
    assert snapshot(thesis) == {"keep.txt": b"old"}


@pytest.mark.parametrize("failure", [RuntimeError("boom"), KeyboardInterrupt()])
def test_an_error_mid_write_keeps_the_old_content(tmp_path, failure):
    out = folder(tmp_path / "out")
    with pytest.raises(type(failure)), OutputDir(out, force=True) as tmp:
        (tmp / "half.txt").write_text("half")
        raise failure
    assert snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}
    assert hidden(tmp_path) == []


def test_a_folder_appearing_meanwhile_is_not_overwritten(tmp_path):
    target = OutputDir(tmp_path / "out")
    with pytest.raises(OutputError, match="not empty"), target as tmp:
        (tmp / "a").write_text("a")
        folder(tmp_path / "out", marked=False, text="someone else's")
    assert snapshot(tmp_path / "out") == {"keep.txt": b"someone else's"}
    assert hidden(tmp_path) == []


def test_stale_hidden_folders_of_dead_runs_are_removed(tmp_path):
    dead, alive = dead_pid(), os.getpid()
    stale = folder(tmp_path / f".out.tmp-{dead}-deadbeef")
    foreign = folder(tmp_path / f".out.tmp-{dead}-0badf00d", marked=False)
    running = folder(tmp_path / f".out.tmp-{alive}-c0ffee00")
    halfway = folder(tmp_path / f".lost.old-{dead}-facefeed", text="lost")
    with OutputDir(tmp_path / "out") as tmp:
        (tmp / "a").write_text("a")
    assert not stale.exists() and foreign.exists() and running.exists()
    assert not halfway.exists() and (tmp_path / "lost" / "keep.txt").read_text() == "lost"


def test_the_target_may_not_be_or_hold_an_input(tmp_path):
    take = folder(tmp_path / "take")
    for out in (take, tmp_path):
        with pytest.raises(OutputError, match="holds the input .*would delete it"):
            OutputDir(out, force=True, inputs=[take / "keep.txt"])


def test_files_links_and_dots_are_not_output_folders(tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "link").symlink_to(folder(tmp_path / "real"))
    for out, message in ((tmp_path / "file", "not a folder"), (tmp_path / "link", "symbolic"),
                         (Path("."), "not a folder name"), (tmp_path / "..", "folder name"),
                         (tmp_path / "file" / "sub" / "out", "cannot write under .*file")):
        with pytest.raises(OutputError, match=message):
            OutputDir(out, force=True)
    assert (tmp_path / "file").read_text() == "x" and (tmp_path / "real" / "keep.txt").exists()


@pytest.mark.parametrize("name", ["..", "../../x", "/abs/path", "a/b", ".hidden", "", 3])
def test_config_names_must_stay_inside_thefolder(name):
    with pytest.raises(OutputError, match="expected a plain folder name"):
        check_name(name, "x.toml: name")


def test_check_name_accepts_a_plain_name():
    assert check_name("apf-400", "x.toml: name") == "apf-400"


def test_a_swallowed_ctrl_c_still_stops_the_commit(tmp_path):
    with signals_raise():
        with pytest.raises(KeyboardInterrupt), OutputDir(tmp_path / "out") as tmp:
            (tmp / "a").write_text("a")
            try:  # as a ctypes callback of llvmlite swallows it
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1)
            except KeyboardInterrupt:
                pass
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
    assert not (tmp_path / "out").exists() and hidden(tmp_path) == []


# --------------------------------------------------------------------------- commands
@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A tiny take, a short WAV, a model to synthesize with and two bench configs."""
    root = tmp_path_factory.mktemp("inputs")
    take = generate("random", seed=4, out=root / "take", **TINY)
    wav, model = song_and_model(root)
    for name in ("a", "b"):
        (root / f"{name}.toml").write_text(f'name = "{name}"\n')
    return {"take": take, "wav": wav, "model": model, "root": root}


def _argv(command, inputs, out, tmp_path):
    take, wav, model, root = (str(inputs[k]) for k in ("take", "wav", "model", "root"))
    cache = str(tmp_path / "cache")
    return {
        "generate": ["generate", "random", "--preset", "smoke", "--seed", "5", "--workers", "1",
                     "--set", "duration_s=0.2", "--set", "width=64", "--set", "height=48",
                     "--set", "n_cameras=2"],
        "capture": ["capture", take, "--tracker", "triangulate", "--quiet"],
        "analyze-audio": ["analyze-audio", wav],
        "train": ["train", "--take", take, "--capture", str(tmp_path / "cap"), "--quiet"],
        "synthesize": ["synthesize", wav, "--model", model, "--no-video", "--quiet"],
        "bench": ["bench", "--preset", "smoke", "--scheduler", "serial", "--cache", cache],
        "compare": ["compare", f"{root}/a.toml", f"{root}/b.toml", "--seeds", "1",
                    "--preset", "smoke", "--scheduler", "serial", "--cache", cache],
    }[command] + ["--out", str(out)]


COMMANDS = ["generate", "capture", "analyze-audio", "train", "synthesize", "bench", "compare"]


def _one_line_error(capsys, *fragments):
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for fragment in fragments:
        assert fragment in err, err


@pytest.mark.parametrize("command", COMMANDS)
def test_an_existing_folder_needs_force(command, inputs, tmp_path, capsys):
    out = folder(tmp_path / "out")
    assert main(_argv(command, inputs, out, tmp_path)) == 2
    _one_line_error(capsys, str(out), "pass --force")
    assert snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}


@pytest.mark.parametrize("command", COMMANDS)
def test_force_never_deletes_a_folder_dancebench_did_not_make(command, inputs, tmp_path,
                                                              capsys):
    out = folder(tmp_path / "thesis", marked=False)
    assert main(_argv(command, inputs, out, tmp_path) + ["--force"]) == 2
    _one_line_error(capsys, "not made by dancebench")
    assert snapshot(out) == {"keep.txt": b"old"}


@pytest.mark.parametrize("command, files", [
    ("generate", {"take.json", "cameras.toml"}),
    ("capture", {"angles.npy", "capture.json", "markers2d.npz"}),
    ("analyze-audio", {"beats.csv", "tempo.csv", "onsets.npy", "analysis.json"}),
    ("synthesize", {"motion.npy", "motion.bvh", "timeline.csv"})])
def test_force_replaces_the_folder_whole(command, files, inputs, tmp_path):
    out = folder(tmp_path / "out")
    stale = folder(tmp_path / f".out.tmp-{dead_pid()}-deadbeef")
    assert main(_argv(command, inputs, out, tmp_path) + ["--force"]) == 0
    names = {p.name for p in out.iterdir()}
    assert files <= names and "keep.txt" not in names and MARKER in names
    assert not stale.exists() and hidden(tmp_path) == []


def test_an_input_is_never_the_output(inputs, tmp_path, capsys):
    take = str(inputs["take"])  # made by the world, so it carries the marker
    assert main(["train", "--take", take, "--capture", str(tmp_path), "--out", take,
                 "--force"]) == 2
    _one_line_error(capsys, "holds the input")
    assert main(["capture", take, "--out", take, "--force"]) == 2
    _one_line_error(capsys, "holds the input")
    assert (inputs["take"] / "take.json").is_file()


@pytest.mark.parametrize("command, module, name", [
    ("analyze-audio", "dancebench.audio.figure", "plot_figure3"),
    ("synthesize", "dancebench.animate.bvh", "write_bvh")])
def test_an_error_mid_write_keeps_the_previousfolder(command, module, name, inputs, tmp_path,
                                                      monkeypatch, capsys):
    import importlib

    out = folder(tmp_path / "out")

    def broken(*args, **kwargs):
        raise OutputError("disk full (simulated)")

    monkeypatch.setattr(importlib.import_module(module), name, broken)
    figure = ["--figure"] if command == "analyze-audio" else []
    assert main(_argv(command, inputs, out, tmp_path) + ["--force", *figure]) == 2
    _one_line_error(capsys, "disk full")
    assert snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"} and hidden(tmp_path) == []


@pytest.mark.parametrize("name", ["../escaped", "/tmp/escaped-abs"])
def test_a_compare_config_name_cannot_leave_out(name, inputs, tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text(f"name = {json.dumps(name)}\n")
    argv = _argv("compare", inputs, tmp_path / "cmp", tmp_path)
    argv[1] = str(config)
    assert main(argv) == 2
    _one_line_error(capsys, "c.toml: name", "plain folder name")
    assert not (tmp_path / "escaped").exists() and not (tmp_path / "cmp").exists()
