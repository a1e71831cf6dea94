"""Plugins: registry, the subprocess runner's timeout and output checks, config commands."""

import sys
from pathlib import Path

import numpy as np
import pytest

from dancebench.bench.config import bench_config_from_dict
from dancebench.errors import InputError
from dancebench.plugins import Beats, PluginError
from dancebench.plugins.base import check_angles, check_beats
from dancebench.plugins.registry import PluginSpec, command_specs, discover, find, instantiate
from dancebench.plugins.run import run_beat_trackers, run_trackers

PY = sys.executable


def _tracker_cmd(name, code, timeout=30.0):
    return PluginSpec(name, "tracker", "command", f"{PY} -c '{code}' {{take}} {{out}}", timeout)


WRITE = ("import sys, numpy as np; np.save(sys.argv[2] + \"/angles.npy\", np.full(({n}, 22), "
         "{v}))")


def _jobs(tmp_path, n=2, frames=5):
    return [{"take": str(tmp_path), "out": str(tmp_path / f"out{i}"), "detections": "",
             "n_frames": frames, "n_dof": 22} for i in range(n)]


def test_good_command_tracker_passes_checks(tmp_path):
    [a, b] = run_trackers(_tracker_cmd("good", WRITE.format(n=5, v=0.1)), _jobs(tmp_path))
    assert a.ok and b.ok and a.data["n_frames"] == 5 and a.cpu_s >= 0
    assert np.load(tmp_path / "out0" / "angles.npy").shape == (5, 22)


@pytest.mark.parametrize("code, expected", [
    ("import time; time.sleep(30)", "timed out after 1 s"),
    ("import sys; sys.exit(3)", "exited with code 3"),
    ("import sys; print(\"boom\", file=sys.stderr); sys.exit(1)", "boom"),
    ("pass", "wrote no angles.npy"),
    (WRITE.format(n=4, v=0.1), "shape (4, 22), expected (5, 22)"),
    (WRITE.format(n=5, v="np.nan"), "NaN or infinite"),
    ("import sys; open(sys.argv[2] + \"/angles.npy\", \"w\").write(\"garbage\")", "not a .npy"),
])
def test_bad_command_tracker_gets_an_error_naming_it(tmp_path, code, expected):
    [outcome] = run_trackers(_tracker_cmd("bad", code, timeout=1.0), _jobs(tmp_path, n=1))
    assert not outcome.ok
    assert outcome.error.startswith("plugin 'bad': ") and expected in outcome.error


def test_command_not_found_names_the_plugin(tmp_path):
    spec = PluginSpec("ghost", "tracker", "command", "no-such-tracker-xyz {take} {out}")
    [outcome] = run_trackers(spec, _jobs(tmp_path, n=1))
    assert not outcome.ok and "plugin 'ghost'" in outcome.error and "not found" in outcome.error


def _clip(tmp_path, seconds=3.0, sr=16000):
    import soundfile

    t = np.arange(int(seconds * sr)) / sr
    audio = 0.1 * np.sin(2 * np.pi * 440 * t) * (np.mod(t, 0.5) < 0.05)
    path = tmp_path / "clip.wav"
    soundfile.write(path, audio.astype(np.float32), sr)
    return path


def test_command_beat_tracker_reads_and_checks_beats(tmp_path):
    audio = _clip(tmp_path)
    good = PluginSpec("beats", "beat_tracker", "command", f"{PY} -c 'import sys; "
                      "open(sys.argv[2] + \"/beats.txt\", \"w\").write(\"0.5\\n1.0\\n1.5\\n\")' "
                      "{audio} {out}")
    bad = PluginSpec("back", "beat_tracker", "command", f"{PY} -c 'import sys; "
                     "open(sys.argv[2] + \"/beats.txt\", \"w\").write(\"1.0\\n0.5\\n\")' "
                     "{audio} {out}")
    job = {"audio": str(audio), "out": str(tmp_path / "b"), "duration_s": 3.0}
    [ok] = run_beat_trackers(good, [job])
    assert ok.ok and ok.data["beats"] == [0.5, 1.0, 1.5] and ok.data["tempo_bpm"] is None
    [no] = run_beat_trackers(bad, [dict(job, out=str(tmp_path / "c"))])
    assert not no.ok and "plugin 'back'" in no.error and "increase" in no.error


def test_python_plugin_job_errors_are_kept_apart(tmp_path, monkeypatch):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "flaky_beats.py").write_text(
        "import time\nfrom dancebench.plugins import BeatTracker, Beats\n"
        "class Flaky(BeatTracker):\n"
        "    def beats(self, samples, sr):\n"
        "        n = len(samples) / sr\n"
        "        if n < 2: raise RuntimeError('too short for me')\n"
        "        if n > 3.5: time.sleep(60)\n"
        "        return Beats([0.5, 1.0], 120.0)\n")
    monkeypatch.setenv("PYTHONPATH", f"{pkg}:{Path(__file__).resolve().parents[1]}")
    spec = PluginSpec("flaky", "beat_tracker", "entry point (test)", "flaky_beats:Flaky", 2.5)
    for d in "abc":
        (tmp_path / d).mkdir(exist_ok=True)
    jobs = [{"audio": str(_clip(tmp_path / d, s)), "out": str(tmp_path / "o" / d),
             "duration_s": s} for d, s in (("a", 3.0), ("b", 1.0), ("c", 4.0))]
    a, b, c = run_beat_trackers(spec, jobs)
    assert a.ok and a.data["beats"] == [0.5, 1.0] and a.data["tempo_bpm"] == 120.0
    assert not b.ok and "plugin 'flaky'" in b.error and "too short for me" in b.error
    assert not c.ok and "timed out" in c.error


def test_unknown_plugin_and_failing_entry_point_name_it():
    with pytest.raises(PluginError, match="plugin 'nope': not installed.*librosa"):
        find("nope")
    with pytest.raises(PluginError, match="plugin 'broken': entry point .*failed to load"):
        instantiate(PluginSpec("broken", "beat_tracker", "entry point (x)", "no_such_mod:X"))
    with pytest.raises(PluginError, match="expected a subclass of .*BeatTracker"):
        instantiate(PluginSpec("wrong", "beat_tracker", "entry point (x)",
                               "dancebench.plugins.anipose:AniposeDLT"))


def test_shipped_peers_are_discovered():
    names = {(s.stage, s.name) for s in discover()}
    assert {("tracker", "aniposelib"), ("beat_tracker", "librosa"),
            ("beat_tracker", "essentia")} <= names


def test_config_command_plugins_are_parsed_and_checked():
    cfg = bench_config_from_dict({"capture": {"plugins": {"mine": {
        "command": "mytracker {take} {out}", "timeout_s": 5}}}})
    assert cfg.plugins == (PluginSpec("mine", "tracker", "command", "mytracker {take} {out}",
                                      5.0),)
    assert "plugins" in cfg.to_dict() and "plugins" not in bench_config_from_dict({}).to_dict()
    with pytest.raises(InputError, match=r"\[audio.plugins.x\].*\['take'\]"):
        command_specs({"audio": {"x": {"command": "b {take} {out}"}}})
    with pytest.raises(InputError, match="timeout_s"):
        command_specs({"capture": {"x": {"command": "b {take}", "timeout_s": -1}}})


def test_output_checks():
    with pytest.raises(PluginError, match="shape"):
        check_angles("p", np.zeros((3, 21)), n_frames=3, n_dof=22)
    assert check_beats("p", Beats([], None), duration_s=1.0).times.size == 0
    with pytest.raises(PluginError, match="tempo"):
        check_beats("p", Beats([0.1], float("nan")), duration_s=1.0)
    with pytest.raises(PluginError, match="expected dancebench.plugins.Beats"):
        check_beats("p", [0.1], duration_s=1.0)


def test_plugins_command_lists_shipped(capsys):
    from dancebench.cli import main

    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "aniposelib" in out and "librosa" in out and "essentia" in out


def test_system_may_not_import_plugins_or_peer_libraries():
    import tomllib

    root = Path(__file__).resolve().parents[1]
    config = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["importlinter"]
    system = next(c for c in config["contracts"] if "dancebench.audio" in c["source_modules"])
    assert {"dancebench.plugins", "essentia", "aniposelib", "madmom"} <= set(
        system["forbidden_modules"])
