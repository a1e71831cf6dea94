"""Signals at random moments (issue 18, requirement 8): the target folder stays whole.

A capture, a training and a synthesis is sent SIGINT or SIGTERM after a seeded random delay from
its start, wherever it then is (importing, loading the take or the model, detecting,
tracking, analysing the music, writing). Whatever the
moment, it exits 130/143 within the limit, or 0 when it finished first (or is killed by
the signal while exiting after it finished), and the target folder holds either its
previous content or the whole new capture, never a mix, and no hidden work folder is
left. The signals at chosen moments (mid-tracking, mid-write, mid
train, a running bench) are in ``test_output_signals.py``.
"""

import json
import signal
import time

import numpy as np
import pytest
from outdir_fixtures import TINY, folder, hidden, snapshot, song_and_model
from test_output_signals import EXIT_S, FAKE_TAKES, _run_until, _stop, fake_train

from dancebench.cli import main
from dancebench.outdir import MARKER
from synth_data.scenarios import generate

#: Seeds of the random moments; each draws a delay of 0-4 s after the command started.
MOMENTS = [(0, signal.SIGINT), (1, signal.SIGTERM), (2, signal.SIGINT)]
STARTED = "print('STARTED', flush=True)"


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    return generate("random", seed=5, out=tmp_path_factory.mktemp("sig") / "take", **TINY)


@pytest.fixture(scope="module")
def training(tmp_path_factory):
    """Stand-in takes to train on and the files a finished training writes."""
    root = tmp_path_factory.mktemp("train")
    argv = fake_train(root)
    proc = _run_until([*argv, "--quiet", "--out", str(root / "whole")], "STARTED",
                      preamble=FAKE_TAKES + STARTED)
    assert proc.wait(timeout=600) == 0
    return argv, set(snapshot(root / "whole"))


@pytest.fixture(scope="module")
def song(tmp_path_factory):
    """A song, a model and the files a finished synthesis of it writes."""
    root = tmp_path_factory.mktemp("song")
    wav, model = song_and_model(root)
    assert main(["synthesize", str(wav), "--model", str(model), "--quiet",
                 "--out", str(root / "whole")]) == 0
    return wav, model, set(snapshot(root / "whole"))


def _signal_lands(argv, out, signum, delay_s, whole, *, preamble=STARTED):
    """Signal the command ``delay_s`` after it started; check ``out`` is old or whole.

    Returns the folder's snapshot. A finished command left every file of ``whole`` and
    exited 0, or the signal landed while the finished process was exiting (its handlers
    already restored): killed by it, or the exit code of a late Ctrl-C. An interrupted
    one left the previous content, and no hidden work folder is left beside it.
    """
    proc = _run_until(argv, "STARTED", preamble=preamble)
    time.sleep(delay_s)
    code, seconds = _stop(proc, signum)
    assert seconds < EXIT_S
    after = snapshot(out)
    interrupted = {signal.SIGINT: 130, signal.SIGTERM: 143}[signum]
    if "keep.txt" not in after:  # finished before the signal
        assert set(after) == whole
        assert code in (0, -signum, interrupted)
    else:
        assert code == interrupted
        assert after == {MARKER: b"{}", "keep.txt": b"old"}
    assert hidden(out.parent) == []
    return after


@pytest.mark.parametrize("seed, signum", MOMENTS)
def test_a_signal_at_a_random_moment_of_capture_keeps_the_folder_whole(take, tmp_path, seed,
                                                                       signum):
    out = folder(tmp_path / "capture")
    argv = ["capture", str(take), "--tracker", "triangulate", "--quiet", "--out", str(out),
            "--force"]
    after = _signal_lands(argv, out, signum, np.random.default_rng(seed).uniform(0.0, 4.0),
                          {MARKER, "angles.npy", "markers2d.npz", "capture.json"})
    if "capture.json" in after:
        assert json.loads(after["capture.json"])["status"] == "complete"


@pytest.mark.parametrize("seed, signum", MOMENTS)
def test_a_signal_at_a_random_moment_of_synthesis_keeps_the_folder_whole(song, tmp_path, seed,
                                                                         signum):
    wav, model, whole = song
    out = folder(tmp_path / "motion")
    argv = ["synthesize", str(wav), "--model", str(model), "--quiet", "--out", str(out),
            "--force"]
    _signal_lands(argv, out, signum, np.random.default_rng([seed, 1]).uniform(0.0, 6.0), whole)


@pytest.mark.smoke
@pytest.mark.parametrize("seed, signum", MOMENTS)
def test_a_signal_at_a_random_moment_of_training_keeps_the_folder_whole(training, tmp_path,
                                                                        seed, signum):
    argv, whole = training
    out = folder(tmp_path / "model")
    _signal_lands([*argv, "--quiet", "--out", str(out), "--force"], out, signum,
                  np.random.default_rng([seed, 2]).uniform(0.0, 8.0), whole,
                  preamble=FAKE_TAKES + STARTED)
