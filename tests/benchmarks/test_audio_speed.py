"""Speed of the audio analysis on 20 s of synthetic salsa (setup outside the timed call).

Targets (issue 5): tempo and beats faster than 200x real time, genre classification
faster than 100x, on one core; librosa's beat tracker beside for comparison. Real-time
factor = 20 s / the mean time reported by pytest-benchmark.

``audio-startup`` (issue 14): the whole ``dancebench analyze-audio`` process on a 30 s
file, pinned to one core, start-up included; target under 1.5 s wall. ``audio-long``:
the same command on 1 and 20 minutes, for the peak RSS (memory must not grow with the
file's own rate and channel count). ``extra_info`` has the process's ``cpu_s`` (which
stays meaningful on a loaded machine), ``max_rss_mb`` and ``load_1min``.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from dancebench.audio import analyze
from dancebench.audio.genre import GenreClassifier
from dancebench.plugins.beats import librosa_beats
from synth_data import music
from synth_data.tempo import tempo_curve

SECONDS = 20.0
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def salsa():
    return music.render("salsa", tempo_curve("constant", 185.0, SECONDS), duration_s=SECONDS,
                        rng=0)[0].astype(np.float32)


@pytest.mark.benchmark(group="audio-rhythm")
def test_tempo_and_beats(benchmark, salsa):
    result = benchmark(analyze, salsa, 16000)
    assert result.tempo_bpm is not None


@pytest.mark.benchmark(group="audio-rhythm")
def test_librosa_beat_track(benchmark, salsa):
    librosa_beats(salsa, 16000)  # numba compilation outside the timing
    times, _, _ = benchmark(librosa_beats, salsa, 16000)
    assert len(times) > 0


@pytest.mark.benchmark(group="audio-genre")
def test_genre_windows(benchmark, salsa):
    belly = music.render("belly", tempo_curve("constant", 134.0, SECONDS), duration_s=SECONDS,
                         rng=1)[0]
    classifier = GenreClassifier(n_iter=5).fit([salsa, belly], ["salsa", "belly"])
    windows = benchmark(classifier.predict_windows, salsa, 16000)
    assert len(windows) > 0


def _run_cli(args):
    """Run ``python -m dancebench.cli ARGS`` on one core; (exit code, stdout, rusage)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH",
                                                                                   "")]))
    one_core = {min(os.sched_getaffinity(0))}
    proc = subprocess.Popen([sys.executable, "-m", "dancebench.cli", *map(str, args)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: os.sched_setaffinity(0, one_core))
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, out, usage


def _record(benchmark, usage):
    benchmark.extra_info["cpu_s"] = round(usage.ru_utime + usage.ru_stime, 3)
    benchmark.extra_info["max_rss_mb"] = round(usage.ru_maxrss / 1024, 1)
    benchmark.extra_info["load_1min"] = round(os.getloadavg()[0], 1)


@pytest.mark.benchmark(group="audio-startup")
def test_analyze_audio_command_on_30s(benchmark, tmp_path):
    """The whole ``analyze-audio`` process on 30 s of 44.1 kHz stereo (issue 14: < 1.5 s)."""
    audio = music.render("salsa", tempo_curve("constant", 185.0, 30.0), duration_s=30.0,
                         sample_rate=44100, rng=0)[0]
    sf.write(tmp_path / "song.wav", np.stack([audio, audio], axis=1), 44100, subtype="PCM_16")
    args = ["analyze-audio", tmp_path / "song.wav", "--out", tmp_path / "o", "--force"]
    code, out, usage = benchmark.pedantic(_run_cli, args=(args,), rounds=3, iterations=1)
    _record(benchmark, usage)
    assert code == 0 and "BPM" in out, out


@pytest.mark.benchmark(group="audio-long")
@pytest.mark.parametrize("minutes", [1, 20])
def test_analyze_audio_memory_on_long_files(benchmark, tmp_path, minutes):
    """Peak RSS of ``analyze-audio`` on 1 and 20 minutes of 44.1 kHz stereo (in extra_info)."""
    if benchmark.disabled:
        pytest.skip("heavy benchmark: run with `make benchmarks`")
    piece = music.render("salsa", tempo_curve("constant", 185.0, 30.0), duration_s=30.0,
                         sample_rate=44100, rng=0)[0]
    pcm = (np.clip(piece, -1, 1) * 32767).astype(np.int16)
    with sf.SoundFile(tmp_path / "long.wav", "w", 44100, 2, "PCM_16") as f:
        for _ in range(2 * minutes):
            f.write(np.stack([pcm, pcm // 2], axis=1))
    args = ["analyze-audio", tmp_path / "long.wav", "--out", tmp_path / "o", "--force"]
    code, out, usage = benchmark.pedantic(_run_cli, args=(args,), rounds=1, iterations=1)
    _record(benchmark, usage)
    assert code == 0 and "BPM" in out, out
