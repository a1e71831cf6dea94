"""Plugins in the harness: leaderboards, compare columns, gate rules, an external package."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dancebench.bench import compare
from dancebench.bench.gate_rules import gate_rule, ungated_reason
from dancebench.bench.leaderboard import board_values, leaderboard_section
from dancebench.bench.stats import summarise

ROOT = Path(__file__).resolve().parents[1]


def _world(apf, plugin, beats_ours, beats_peer):
    m = {"tracking.salsa-test.apf.mpjpe_mm": apf, "tracking.belly-test.apf.mpjpe_mm": apf,
         "tracking.salsa-train.apf.mpjpe_mm": 999.0,
         "audio.mixed.f_measure": beats_ours, "audio.mixed.essentia.f_measure": beats_peer}
    if plugin is not None:
        m["tracking.salsa-test.mine.mpjpe_mm"] = plugin
        m["tracking.belly-test.mine.mpjpe_mm"] = plugin
    return m


def test_leaderboard_ranks_over_worlds_and_counts_failures():
    worlds = {"10000": _world(3.0, 20.0, 0.9, 0.8), "10001": _world(4.0, None, 0.8, 0.9),
              "10002": _world(5.0, 30.0, 0.7, 0.7)}
    values = board_values(worlds, "tracking", "mpjpe_mm")
    assert values["apf"] == [3.0, 4.0, 5.0]  # training takes left out
    assert values["mine"][0] == 20.0 and np.isnan(values["mine"][1])
    section = leaderboard_section({"worlds": worlds})
    mpjpe = section.tables[0]
    assert [r[1] for r in mpjpe.rows] == ["apf", "mine"]
    assert mpjpe.rows[1][2] == "2/3" and mpjpe.rows[1][4] == "30.0"
    lo, hi = summarise([3.0, 4.0, 5.0], "lower")["lo"], summarise([3.0, 4.0, 5.0], "lower")["hi"]
    assert f"[{lo:.1f}, {hi:.1f}]" in mpjpe.rows[0][3]
    beats = next(t for t in section.tables if "F-measure" in t.caption)
    assert {r[1] for r in beats.rows} == {"ours", "essentia"}


def test_plugin_metrics_are_ungated_with_a_reason():
    for name in ("tracking.salsa-test.aniposelib.mpjpe_mm", "tracking.salsa-test.mine.mpjpe_mm",
                 "audio.mixed.essentia.f_measure", "audio.mixed.fixed-tempo.acc1"):
        assert ungated_reason(name) and gate_rule(name) is None, name
    assert gate_rule("tracking.salsa-test.apf.mpjpe_mm") is not None
    assert gate_rule("audio.mixed.f_measure") is not None


def test_plugin_view_puts_a_plugin_in_our_place():
    m = {"audio.mixed.f_measure": 0.9, "audio.mixed.essentia.f_measure": 0.7,
         "tracking.salsa-test.apf.mpjpe_mm": 3.0, "tracking.salsa-test.mine.mpjpe_mm": 9.0}
    assert compare.plugin_view(m, "essentia", "beat_tracker") == {"audio.mixed.f_measure": 0.7}
    assert compare.plugin_view(m, "mine", "tracker") == {"tracking.salsa-test.apf.mpjpe_mm": 9.0}


def _install_example(tmp_path):
    """pip-install a copy of the example (its build files stay out of the tree)."""
    source, target = tmp_path / "fixed-tempo", tmp_path / "site"
    shutil.copytree(ROOT / "examples" / "plugins" / "fixed-tempo", source)
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(target), str(source)], check=True, capture_output=True)
    return target


def test_external_package_runs_through_compare(tmp_path, monkeypatch):
    """pip-install the example into a temporary target; compare finds and scores it."""
    import soundfile

    from dancebench.bench.executor import Executor
    from dancebench.metrics.beats import evaluate
    from dancebench.plugins.registry import find
    from dancebench.plugins.run import run_beat_trackers

    target = _install_example(tmp_path)
    monkeypatch.syspath_prepend(str(target))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(target), str(ROOT),
                                                      os.environ.get("PYTHONPATH", "")]))
    spec = find("fixed-tempo")
    assert spec.stage == "beat_tracker" and "dancebench-fixed-tempo 0.1.0" in spec.source
    sr, truth = 16000, np.arange(0.0, 6.0, 0.5)
    wav = tmp_path / "clicks.wav"
    audio = np.zeros(6 * sr, dtype=np.float32)
    for t in truth:
        audio[int(t * sr):int(t * sr) + 200] = 0.5
    soundfile.write(wav, audio, sr)
    ran = []

    def tiny_bench(preset, seeds, out, *, plugins=None, **kwargs):
        """The plugin stage and beat scores of a bench, on one click track (seconds)."""
        ran.append(plugins)
        [outcome] = run_beat_trackers(spec, [{"audio": str(wav), "out": f"{out}/p",
                                              "duration_s": 6.0}])
        assert outcome.ok, outcome.error
        peer = evaluate(truth, np.array(outcome.data["beats"]), np.c_[truth, 120 + 0 * truth],
                        estimated_bpm=outcome.data["tempo_bpm"])
        ours = evaluate(truth, truth + 0.2, np.c_[truth, 120 + 0 * truth], estimated_bpm=120.0)
        return {"audio.clicks.f_measure": ours["f_measure"],
                "audio.clicks.fixed-tempo.f_measure": peer["f_measure"]}

    monkeypatch.setattr(compare, "run_bench", tiny_bench)
    from dancebench.bench.config import BenchConfig

    with Executor("serial", progress=False) as ex:
        table = compare.run_compare([BenchConfig(name="reference")], seeds=[10000, 10001],
                                    preset="smoke", out=tmp_path / "cmp", executor=ex,
                                    plugins=["fixed-tempo"])
    assert ran == [{"fixed-tempo"}, {"fixed-tempo"}]
    row = next(line for line in table.splitlines() if "audio.clicks.f_measure" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1].startswith("0 ") and cells[2].startswith("1 ") and cells[3].startswith("1")
    assert "fixed-tempo" in (tmp_path / "cmp" / "compare.md").read_text()


def test_compare_refuses_an_unknown_plugin_before_running(tmp_path):
    from dancebench.bench.config import BenchConfig
    from dancebench.plugins import PluginError

    with pytest.raises(PluginError, match="plugin 'nope': not installed"):
        compare.run_compare([BenchConfig()], seeds=[10000], preset="smoke", out=tmp_path / "c",
                            executor=None, plugins=["nope"])


PID_BEATS = '''import os
from pathlib import Path
from dancebench.plugins import BeatTracker, Beats
class PidBeats(BeatTracker):
    def warm_up(self):
        Path(os.environ["WARM_DIR"], f"warm-{os.getpid()}").touch()
    def beats(self, samples, sr):
        return Beats([0.5, 1.0], float(1 + os.getpid() % 900))
'''


def test_a_plugin_unit_runs_its_worlds_in_one_warm_child_into_their_own_entries(
        tmp_path, monkeypatch):
    import json

    import soundfile

    from dancebench.bench.plugin_units import plugin_unit
    from dancebench.plugins.registry import PluginSpec

    (tmp_path / "pid_beats.py").write_text(PID_BEATS)
    monkeypatch.setenv("PYTHONPATH", f"{tmp_path}:{ROOT}")
    monkeypatch.setenv("WARM_DIR", str(tmp_path))
    spec = PluginSpec("pids", "beat_tracker", "entry point (test)", "pid_beats:PidBeats")
    soundfile.write(tmp_path / "clip.wav", np.zeros(16000 * 2, dtype=np.float32), 16000)
    job = {"audio": str(tmp_path / "clip.wav"), "duration_s": 2.0}
    worlds = [(key, [dict(job, subject=s) for s in subjects])
              for key, subjects in (("k1", ["mixed", "unknown"]), ("k2", ["mixed"]))]
    args = (str(tmp_path / "cache"), False, spec.to_dict(), worlds)

    def tempos(entry):
        return {s: o["data"]["tempo_bpm"]
                for s, o in json.loads((entry / "outcomes.json").read_text()).items()}

    (e1, r1), (e2, r2) = plugin_unit(args)
    assert e1 != e2 and not r1 and not r2
    assert set(tempos(e1)) == {"mixed", "unknown"} and set(tempos(e2)) == {"mixed"}
    assert len({*tempos(e1).values(), *tempos(e2).values()}) == 1  # one child for both
    assert (e1 / "unknown" / "result.json").is_file() and (e2 / "mixed" / "result.json").is_file()
    assert len(list(tmp_path.glob("warm-*"))) == 1  # warmed once, before the jobs
    assert [r for _, r in plugin_unit(args)] == [True, True]  # both reused, no child
    assert len(list(tmp_path.glob("warm-*"))) == 1
    shutil.rmtree(e2)
    (f1, r1), (f2, r2) = plugin_unit(args)
    assert (f1, f2) == (e1, e2) and r1 and not r2  # only the missing world reruns
