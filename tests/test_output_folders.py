"""The output-folder contract of every command (docs/outputs.md) and Ctrl-C that always wins.

Unit tests of :class:`dancebench.outdir.OutputDir`, then every command through the CLI:
an existing folder is refused without ``--force``, a folder dancebench did not make is
never deleted, ``--force`` replaces whole, an error mid-write keeps the old content,
stale hidden folders of dead runs are removed, config names cannot leave ``--out``; and
signals sent to real processes (capture, train, bench) leave the target as it was.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from dancebench.body import Body
from dancebench.cli import main
from dancebench.errors import OutputError
from dancebench.motion.figures import fit_figures, merge_repetitions, repetitions, save_figures
from dancebench.motion.timing import figure_timing
from dancebench.outdir import MARKER, OutputDir, check_name, raise_if_interrupted, signals_raise
from synth_data import music
from synth_data.bodies import default_body_spec
from synth_data.scenarios import generate
from synth_data.tempo import tempo_curve

ROOT = Path(__file__).resolve().parents[1]
TINY = dict(preset="smoke", workers=1, progress=False, duration_s=0.2, width=64, height=48,
            n_cameras=2)
#: How long a signalled process may take to exit (seconds): the requirement is 10.
EXIT_S = 10.0


def _dead_pid():
    """The pid of a process that has ended (and been reaped)."""
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def _folder(path, *, marked=True, text="old"):
    """A folder holding ``keep.txt`` (and the marker when ``marked``)."""
    path.mkdir(parents=True)
    (path / "keep.txt").write_text(text)
    if marked:
        (path / MARKER).write_text("{}")
    return path


def _snapshot(path):
    return {p.relative_to(path).as_posix(): p.read_bytes()
            for p in sorted(path.rglob("*")) if p.is_file()}


def _hidden(parent):
    return sorted(p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def _env():
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"}


# --------------------------------------------------------------------------- OutputDir
def test_a_new_folder_is_written_whole_with_the_marker(tmp_path):
    with OutputDir(tmp_path / "out", what="test") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".out.tmp-")
        (tmp / "a.txt").write_text("a")
        assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [MARKER, "a.txt"]
    assert json.loads((tmp_path / "out" / MARKER).read_text())["what"] == "test"
    assert _hidden(tmp_path) == []


def test_existing_folders_are_refused_or_replaced_whole(tmp_path):
    out = _folder(tmp_path / "out")
    with pytest.raises(OutputError, match="exists and is not empty; pass --force"):
        OutputDir(out)
    with OutputDir(out, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "new.txt"]  # not merged
    empty = tmp_path / "empty"
    empty.mkdir()
    with OutputDir(empty) as tmp:  # an empty folder holds nothing to lose
        (tmp / "x").write_text("x")
    assert (empty / "x").exists() and _hidden(tmp_path) == []


def test_a_folder_without_the_marker_is_never_deleted(tmp_path):
    thesis = _folder(tmp_path / "thesis", marked=False)
    with pytest.raises(OutputError, match="not made by dancebench .* does not delete it"):
        OutputDir(thesis, force=True)
    assert _snapshot(thesis) == {"keep.txt": b"old"}


@pytest.mark.parametrize("failure", [RuntimeError("boom"), KeyboardInterrupt()])
def test_an_error_mid_write_keeps_the_old_content(tmp_path, failure):
    out = _folder(tmp_path / "out")
    with pytest.raises(type(failure)), OutputDir(out, force=True) as tmp:
        (tmp / "half.txt").write_text("half")
        raise failure
    assert _snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}
    assert _hidden(tmp_path) == []


def test_a_folder_appearing_meanwhile_is_not_overwritten(tmp_path):
    target = OutputDir(tmp_path / "out")
    with pytest.raises(OutputError, match="not empty"), target as tmp:
        (tmp / "a").write_text("a")
        _folder(tmp_path / "out", marked=False, text="someone else's")
    assert _snapshot(tmp_path / "out") == {"keep.txt": b"someone else's"}
    assert _hidden(tmp_path) == []


def test_stale_hidden_folders_of_dead_runs_are_removed(tmp_path):
    dead, alive = _dead_pid(), os.getpid()
    stale = _folder(tmp_path / f".out.tmp-{dead}-deadbeef")
    foreign = _folder(tmp_path / f".out.tmp-{dead}-0badf00d", marked=False)
    running = _folder(tmp_path / f".out.tmp-{alive}-c0ffee00")
    halfway = _folder(tmp_path / f".lost.old-{dead}-facefeed", text="lost")
    with OutputDir(tmp_path / "out") as tmp:
        (tmp / "a").write_text("a")
    assert not stale.exists() and foreign.exists() and running.exists()
    assert not halfway.exists() and (tmp_path / "lost" / "keep.txt").read_text() == "lost"


def test_the_target_may_not_be_or_hold_an_input(tmp_path):
    take = _folder(tmp_path / "take")
    for out in (take, tmp_path):
        with pytest.raises(OutputError, match="holds the input .*would delete it"):
            OutputDir(out, force=True, inputs=[take / "keep.txt"])


def test_files_links_and_dots_are_not_output_folders(tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "link").symlink_to(_folder(tmp_path / "real"))
    for out, message in ((tmp_path / "file", "not a folder"), (tmp_path / "link", "symbolic"),
                         (Path("."), "not a folder name"), (tmp_path / "..", "folder name"),
                         (tmp_path / "file" / "sub" / "out", "cannot write under .*file")):
        with pytest.raises(OutputError, match=message):
            OutputDir(out, force=True)
    assert (tmp_path / "file").read_text() == "x" and (tmp_path / "real" / "keep.txt").exists()


@pytest.mark.parametrize("name", ["..", "../../x", "/abs/path", "a/b", ".hidden", "", 3])
def test_config_names_must_stay_inside_the_folder(name):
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
    assert not (tmp_path / "out").exists() and _hidden(tmp_path) == []


def test_a_kill_9_leaves_only_hidden_leftovers_that_the_next_run_removes(tmp_path):
    out = _folder(tmp_path / "out")
    script = textwrap.dedent(f"""
        import time
        from dancebench.outdir import OutputDir
        with OutputDir({str(out)!r}, force=True) as tmp:
            (tmp / "half.txt").write_text("half")
            print("writing", flush=True)
            time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            env=_env())
    assert proc.stdout.readline().strip() == "writing"
    proc.kill()
    proc.wait()
    assert len(_hidden(tmp_path)) == 1 and _snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}
    with OutputDir(tmp_path / "other") as tmp:
        (tmp / "a").write_text("a")
    assert _hidden(tmp_path) == [] and _snapshot(out)["keep.txt"] == b"old"


# --------------------------------------------------------------------------- commands
@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A tiny take, a short WAV, a model to synthesize with and two bench configs."""
    root = tmp_path_factory.mktemp("inputs")
    take = generate("random", seed=4, out=root / "take", **TINY)
    songs = {g: music.render(g, tempo_curve("constant", music.GENRES[g]["bpm"], 3.0),
                             duration_s=3.0, sample_rate=16000, rng=0)[0]
             for g in ("salsa", "belly")}
    sf.write(root / "song.wav", songs["salsa"], 16000, subtype="PCM_16")
    body = Body(default_body_spec())
    from motion_fixtures import make_take

    angles, segments, beats = make_take(body, n_reps=2)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = {(f, g): 2 for f in reps for g in ("torso", "upper", "lower")}
    model = root / "model"
    save_figures(fit_figures(reps, body, states, figure_timing(beats, segments, 30)), body, model)
    (model / "body.json").write_text(json.dumps(body.to_dict()))
    from dancebench.audio.genre import GenreClassifier

    GenreClassifier(n_states=2, n_iter=2, transpose_semitones=[]).fit(
        list(songs.values()), list(songs)).save(model / "genre")
    for name in ("a", "b"):
        (root / f"{name}.toml").write_text(f'name = "{name}"\n')
    return {"take": take, "wav": root / "song.wav", "model": model, "root": root}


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
    out = _folder(tmp_path / "out")
    assert main(_argv(command, inputs, out, tmp_path)) == 2
    _one_line_error(capsys, str(out), "pass --force")
    assert _snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}


@pytest.mark.parametrize("command", COMMANDS)
def test_force_never_deletes_a_folder_dancebench_did_not_make(command, inputs, tmp_path,
                                                              capsys):
    out = _folder(tmp_path / "thesis", marked=False)
    assert main(_argv(command, inputs, out, tmp_path) + ["--force"]) == 2
    _one_line_error(capsys, "not made by dancebench")
    assert _snapshot(out) == {"keep.txt": b"old"}


@pytest.mark.parametrize("command, files", [
    ("generate", {"take.json", "cameras.toml"}),
    ("capture", {"angles.npy", "capture.json", "markers2d.npz"}),
    ("analyze-audio", {"beats.csv", "tempo.csv", "onsets.npy", "analysis.json"}),
    ("synthesize", {"motion.npy", "motion.bvh", "timeline.csv"})])
def test_force_replaces_the_folder_whole(command, files, inputs, tmp_path):
    out = _folder(tmp_path / "out")
    stale = _folder(tmp_path / f".out.tmp-{_dead_pid()}-deadbeef")
    assert main(_argv(command, inputs, out, tmp_path) + ["--force"]) == 0
    names = {p.name for p in out.iterdir()}
    assert files <= names and "keep.txt" not in names and MARKER in names
    assert not stale.exists() and _hidden(tmp_path) == []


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
def test_an_error_mid_write_keeps_the_previous_folder(command, module, name, inputs, tmp_path,
                                                      monkeypatch, capsys):
    import importlib

    out = _folder(tmp_path / "out")

    def broken(*args, **kwargs):
        raise OutputError("disk full (simulated)")

    monkeypatch.setattr(importlib.import_module(module), name, broken)
    figure = ["--figure"] if command == "analyze-audio" else []
    assert main(_argv(command, inputs, out, tmp_path) + ["--force", *figure]) == 2
    _one_line_error(capsys, "disk full")
    assert _snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"} and _hidden(tmp_path) == []


@pytest.mark.parametrize("name", ["../escaped", "/tmp/escaped-abs"])
def test_a_compare_config_name_cannot_leave_out(name, inputs, tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text(f"name = {json.dumps(name)}\n")
    argv = _argv("compare", inputs, tmp_path / "cmp", tmp_path)
    argv[1] = str(config)
    assert main(argv) == 2
    _one_line_error(capsys, "c.toml: name", "plain folder name")
    assert not (tmp_path / "escaped").exists() and not (tmp_path / "cmp").exists()


# --------------------------------------------------------------------------- signals
def _run_until(argv, marker, *, preamble="", timeout_s=120.0):
    """Start ``dancebench ARGV`` (after ``preamble``) and return once ``marker`` is printed."""
    script = (preamble + "\nimport sys\nfrom dancebench.cli import main\n"
              "sys.exit(main(sys.argv[1:]))\n")
    proc = subprocess.Popen([sys.executable, "-c", script, *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=_env(),
                            start_new_session=True)
    seen, began = [], time.monotonic()
    for line in proc.stdout:
        seen.append(line)
        if marker in line:
            return proc
        if time.monotonic() - began > timeout_s:
            break
    proc.kill()
    raise AssertionError(f"{marker!r} never printed: {''.join(seen)[-2000:]}")


def _stop(proc, signum):
    """Send ``signum``; returns (exit code, seconds to exit)."""
    began = time.monotonic()
    os.kill(proc.pid, signum)
    try:
        code = proc.wait(timeout=EXIT_S + 5)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError(f"still running {EXIT_S + 5} s after signal {signum}") from None
    return code, time.monotonic() - began


SLOW_SAVE = """
import time
import dancebench.capture.run as run
real = run.MarkerDetections.save
def slow(self, path):
    real(self, path)
    print("WRITING", flush=True)
    time.sleep(60)
run.MarkerDetections.save = slow
"""


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_capture_keeps_the_previous_capture(signum, code, inputs, tmp_path):
    out = _folder(tmp_path / "capture")
    argv = ["capture", str(inputs["take"]), "--tracker", "triangulate", "--quiet",
            "--out", str(out), "--force"]
    proc = _run_until(argv, "WRITING", preamble=SLOW_SAVE)
    got, seconds = _stop(proc, signum)
    assert got == code and seconds < EXIT_S
    assert _snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"} and _hidden(tmp_path) == []


FAKE_TAKES = """
import json, sys, time
from types import SimpleNamespace
import dancebench.io
import dancebench.motion.pipeline as pipeline
from dancebench.body import Body
from synth_data.bodies import default_body_spec
body = Body(default_body_spec())
with open(sys.argv.pop(1)) as f:
    takes = json.load(f)
def load_take(path):
    t = takes[path]
    return SimpleNamespace(body=body, segments=[tuple(s) for s in t["segments"]],
                           n_frames=t["n_frames"], fps=t["fps"], audio_path=t["audio"])
dancebench.io.load_take = load_take
real = pipeline.plot_sweeps
def slow(*args, **kwargs):
    real(*args, **kwargs)
    print("WRITING", flush=True)
    time.sleep(60)
pipeline.plot_sweeps = slow
"""


def test_sigterm_mid_train_keeps_the_previous_model(tmp_path):
    from synth_data.scenarios import get, get_preset

    preset = get_preset("smoke").replace(duration_s=12.0)
    takes, argv = {}, ["train"]
    for genre in ("salsa", "belly"):
        perf = get(f"{genre}-train").factory(preset, np.random.default_rng(0))
        sf.write(tmp_path / f"{genre}.wav", perf.audio, perf.sample_rate, subtype="PCM_16")
        (tmp_path / f"{genre}-capture").mkdir()
        np.save(tmp_path / f"{genre}-capture" / "angles.npy", perf.angles)
        takes[genre] = {"segments": [[f, g, int(a), int(b)] for f, g, a, b in perf.segments],
                        "n_frames": len(perf.angles), "fps": perf.fps,
                        "audio": str(tmp_path / f"{genre}.wav")}
        argv += ["--take", genre, "--capture", str(tmp_path / f"{genre}-capture")]
    (tmp_path / "takes.json").write_text(json.dumps(takes))
    model = _folder(tmp_path / "model")
    argv = [str(tmp_path / "takes.json"), *argv, "--max-states", "3", "--out", str(model),
            "--force"]
    proc = _run_until(argv, "WRITING", preamble=FAKE_TAKES)
    got, seconds = _stop(proc, signal.SIGTERM)
    assert got == 143 and seconds < EXIT_S
    assert _snapshot(model) == {MARKER: b"{}", "keep.txt": b"old"} and _hidden(tmp_path) == []


@pytest.mark.smoke
def test_ctrl_c_stops_a_running_bench_at_once(tmp_path):
    out = _folder(tmp_path / "report")
    config = tmp_path / "tiny.toml"
    config.write_text('name = "tiny"\n[world]\nwidth = 64\nheight = 48\nn_cameras = 2\n')
    argv = ["bench", "--preset", "smoke", "--worlds", "1", "--workers", "1", "--config",
            str(config), "--cache", str(tmp_path / "cache"), "--out", str(out), "--force"]
    proc = _run_until(argv, "1/6 generating")
    time.sleep(3.0)  # the worker is busy rendering a take
    got, seconds = _stop(proc, signal.SIGINT)
    assert got == 130 and seconds < EXIT_S
    assert _snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}
    deadline = time.monotonic() + 3.0  # the pool's workers were stopped too
    while _running_in_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _running_in_group(proc.pid) == []


def _running_in_group(pgid):
    """Pids of the processes of group ``pgid`` that still run (not zombies)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(stat.parent.name))
    return pids
