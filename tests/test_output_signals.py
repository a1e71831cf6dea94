"""Signals to running commands: Ctrl-C, SIGTERM and kill -9 never cost the old output.

Each test runs a real ``dancebench`` process (a few with a step slowed down, so the signal
lands mid-write), signals it and checks the exit code, the time it took to exit and that
the target folder holds what it held before.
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
from outdir_fixtures import TINY, env, folder, hidden, snapshot, song_and_model

from dancebench.outdir import MARKER, OutputDir
from synth_data.scenarios import generate

#: How long a signalled process may take to exit (seconds): the requirement is 10.
EXIT_S = 10.0


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    return generate("random", seed=4, out=tmp_path_factory.mktemp("sig") / "take", **TINY)


def test_a_kill_9_leaves_only_hidden_leftovers_that_the_next_run_removes(tmp_path):
    out = folder(tmp_path / "out")
    script = textwrap.dedent(f"""
        import time
        from dancebench.outdir import OutputDir
        with OutputDir({str(out)!r}, force=True) as tmp:
            (tmp / "half.txt").write_text("half")
            print("writing", flush=True)
            time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            env=env())
    assert proc.stdout.readline().strip() == "writing"
    proc.kill()
    proc.wait()
    assert len(hidden(tmp_path)) == 1 and snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}
    with OutputDir(tmp_path / "other") as tmp:
        (tmp / "a").write_text("a")
    assert hidden(tmp_path) == [] and snapshot(out)["keep.txt"] == b"old"


def _run_until(argv, marker, *, preamble="", timeout_s=120.0):
    """Start ``dancebench ARGV`` (after ``preamble``) and return once ``marker`` is printed."""
    script = (preamble + "\nimport sys\nfrom dancebench.cli import main\n"
              "sys.exit(main(sys.argv[1:]))\n")
    proc = subprocess.Popen([sys.executable, "-c", script, *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env(),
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


#: Preambles that hold a capture mid-run: while tracking (the third detection) or while
#: writing into the hidden folder (after markers2d.npz).
SLOW = {"tracking": """
import time
import dancebench.capture.run as run
real, calls = run.MarkerDetector.detect, []
def slow(self, frame):
    calls.append(frame)
    if len(calls) == 3:
        print("HELD", flush=True)
        time.sleep(60)
    return real(self, frame)
run.MarkerDetector.detect = slow
""", "writing": """
import time
import dancebench.capture.run as run
real = run.MarkerDetections.save
def slow(self, path):
    real(self, path)
    print("HELD", flush=True)
    time.sleep(60)
run.MarkerDetections.save = slow
"""}


@pytest.mark.parametrize("where, signum, code", [("tracking", signal.SIGINT, 130),
                                                 ("writing", signal.SIGINT, 130),
                                                 ("writing", signal.SIGTERM, 143)])
def test_a_signal_mid_capture_keeps_the_previous_capture(where, signum, code, take, tmp_path):
    out = folder(tmp_path / "capture")
    argv = ["capture", str(take), "--tracker", "triangulate", "--quiet",
            "--out", str(out), "--force"]
    proc = _run_until(argv, "HELD", preamble=SLOW[where])
    got, seconds = _stop(proc, signum)
    assert got == code and seconds < EXIT_S
    assert snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"} and hidden(tmp_path) == []


FAKE_TAKES = """
import json, sys
from types import SimpleNamespace
import dancebench.io
import dancebench.motion.pipeline as pipeline
from dancebench.body import Body
from synth_data.bodies import default_body_spec
body = Body(default_body_spec())
with open(sys.argv.pop(1)) as f:
    takes = json.load(f)
def load_take(path, **options):
    t = takes[path]
    return SimpleNamespace(body=body, segments=[tuple(s) for s in t["segments"]],
                           n_frames=t["n_frames"], fps=t["fps"], audio_path=t["audio"])
dancebench.io.load_take = load_take
"""


def _hold_after(module, name):
    """A preamble that prints WRITING once ``module.name`` has returned, then holds 60 s."""
    return f"""
import time
import {module} as _held
_real = _held.{name}
def _slow(*args, **kwargs):
    out = _real(*args, **kwargs)
    print("WRITING", flush=True)
    time.sleep(60)
    return out
_held.{name} = _slow
"""


def fake_train(root):
    """Arguments of a ``train`` on two 12 s performances of the world, run with FAKE_TAKES.

    The takes are stand-ins (their true angles as the capture, their music as a WAV), so
    train runs in seconds; the argument list ends before ``--out``.
    """
    from synth_data.scenarios import get, get_preset

    preset = get_preset("smoke").replace(duration_s=12.0)
    takes, argv = {}, ["train"]
    for genre in ("salsa", "belly"):
        perf = get(f"{genre}-train").factory(preset, np.random.default_rng(0))
        sf.write(root / f"{genre}.wav", perf.audio, perf.sample_rate, subtype="PCM_16")
        (root / f"{genre}-capture").mkdir()
        np.save(root / f"{genre}-capture" / "angles.npy", perf.angles)
        takes[genre] = {"segments": [[f, g, int(a), int(b)] for f, g, a, b in perf.segments],
                        "n_frames": len(perf.angles), "fps": perf.fps,
                        "audio": str(root / f"{genre}.wav")}
        argv += ["--take", genre, "--capture", str(root / f"{genre}-capture")]
    (root / "takes.json").write_text(json.dumps(takes))
    return [str(root / "takes.json"), *argv, "--max-states", "3"]


@pytest.mark.smoke
def test_sigterm_mid_train_keeps_the_previous_model(tmp_path):
    model = folder(tmp_path / "model")
    argv = [*fake_train(tmp_path), "--out", str(model), "--force"]
    proc = _run_until(argv, "WRITING", preamble=FAKE_TAKES + _hold_after(
        "dancebench.motion.pipeline", "plot_sweeps"))
    got, seconds = _stop(proc, signal.SIGTERM)
    assert got == 143 and seconds < EXIT_S
    assert snapshot(model) == {MARKER: b"{}", "keep.txt": b"old"} and hidden(tmp_path) == []


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_synthesis_keeps_the_previous_motion(signum, code, tmp_path):
    wav, model = song_and_model(tmp_path)
    out = folder(tmp_path / "motion")
    argv = ["synthesize", str(wav), "--model", str(model), "--no-video", "--quiet",
            "--out", str(out), "--force"]
    proc = _run_until(argv, "WRITING",
                      preamble=_hold_after("dancebench.animate.bvh", "write_bvh"))
    got, seconds = _stop(proc, signum)
    assert got == code and seconds < EXIT_S
    assert snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"} and hidden(tmp_path) == []


@pytest.mark.smoke
def test_ctrl_c_stops_a_running_bench_at_once(tmp_path):
    out = folder(tmp_path / "report")
    config = tmp_path / "tiny.toml"
    config.write_text('name = "tiny"\n[world]\nwidth = 64\nheight = 48\nn_cameras = 2\n')
    argv = ["bench", "--preset", "smoke", "--worlds", "1", "--workers", "1", "--config",
            str(config), "--cache", str(tmp_path / "cache"), "--out", str(out), "--force"]
    proc = _run_until(argv, "1/7 generating")
    time.sleep(3.0)  # the worker is busy rendering a take
    got, seconds = _stop(proc, signal.SIGINT)
    assert got == 130 and seconds < EXIT_S
    assert snapshot(out) == {MARKER: b"{}", "keep.txt": b"old"}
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
