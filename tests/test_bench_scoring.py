import json
import shutil

import numpy as np
import pytest

from dancebench.bench import scoring
from dancebench.capture.markers import MarkerDetections, marker_colour_groups
from dancebench.errors import InputError
from dancebench.io import load_take
from dancebench.metrics.truth import load_truth
from synth_data.scenarios import generate

#: The system's FK of the true angles meets MuJoCo's markers to round-off (mm).
FK_AGREEMENT_MM = 1e-6


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    return generate("random", preset="smoke", seed=4, out=tmp_path_factory.mktemp("sc") / "t",
                    workers=1, progress=False, duration_s=0.5, width=96, height=72,
                    n_cameras=2)


def _fake_capture(take, out, *, cameras, keep=1.0, rng=0):
    """A capture that found the true angles and the visible true projections."""
    out.mkdir()
    truth, body = load_truth(take), load_take(take).body
    np.save(out / "angles.npy", truth["angles"])
    (out / "capture.json").write_text(json.dumps({"timing": {"track_fps_cpu": 1.0},
                                                  "held_frames": []}))
    names = json.loads((take / "take.json").read_text())["cameras"]
    idx = [names.index(c) for c in cameras]
    uv = truth["uv"][idx].copy()
    found = truth["visible"][idx] & (np.random.default_rng(rng).random(uv.shape[:3]) < keep)
    uv[~found] = np.nan
    MarkerDetections(uv, found.astype(float), marker_colour_groups(body)[0], list(cameras),
                     [m.name for m in body.markers]).save(out / "markers2d.npz")
    return out


def test_tracking_and_detection_of_a_perfect_capture(take, tmp_path):
    cap = _fake_capture(take, tmp_path / "cap", cameras=["cam01", "cam00"])
    metrics, speed, section = scoring.score_tracking({"random": take}, {("random", "apf"): cap},
                                                     tmp_path)
    assert metrics["tracking.random.apf.mpjpe_mm"] < FK_AGREEMENT_MM
    assert metrics["tracking.random.apf.angle_error_deg"] == 0.0
    assert metrics["detection.random.recall"] == 1.0
    assert metrics["detection.random.precision"] == 1.0
    assert metrics["detection.random.px_error_median"] == 0.0
    assert speed == {"tracking.random.apf.fps_cpu": 1.0}
    assert [t.caption for t in section.tables] == ["tracking", "marker detection"]


def test_detection_of_half_the_markers_in_one_camera(take, tmp_path):
    cap = _fake_capture(take, tmp_path / "cap", cameras=["cam01"], keep=0.5)
    visible = load_truth(take)["visible"][1]
    found = scoring.detection_scores(take, cap)
    assert found["n_visible"] == visible.sum()
    assert found["precision"] == 1.0 and 0.3 < found["recall"] < 0.7


def test_detections_of_unknown_cameras_are_refused(take, tmp_path):
    cap = _fake_capture(take, tmp_path / "cap", cameras=["cam01"])
    z = dict(np.load(cap / "markers2d.npz"))
    z["cameras"] = json.dumps(["cam07"])
    np.savez(cap / "markers2d.npz", **z)
    with pytest.raises(InputError, match=r"cameras \['cam07'\] are not cameras of"):
        scoring.detection_scores(take, cap)


def test_true_tempo_is_the_average_of_the_true_beats(take, tmp_path):
    copy = shutil.copytree(take, tmp_path / "take")
    (copy / "truth" / "keyposes.json").write_text(json.dumps(
        {"fig": {"beats": 4, "torso": 5, "upper": 6, "lower": 7}}))
    # beats 0.4 s apart, then 0.5 s apart: a drifting tempo averages to 60 / 0.45 BPM
    times = [0.0, 0.4, 0.8, 1.3, 1.8]
    (copy / "truth" / "beats.csv").write_text(
        "time_s,bar_position\n" + "".join(f"{t},1\n" for t in times))
    keyposes, bpm = scoring.motion.true_keyposes({"salsa-train": copy})
    assert keyposes["fig"]["upper"] == 6 and bpm == {"fig": pytest.approx(60 / 0.45)}


def test_truth_beat_align_reference_rows(take):
    ref = scoring.motion.truth_beat_align({"random-train": take, "random-test": take})
    assert sorted(ref) == sorted(f"synthesis.random-train-truth.beat_align_{k}" for k in (
        "motion_to_music", "music_to_motion", "harmonic_mean", "aist"))
    assert 0.0 <= ref["synthesis.random-train-truth.beat_align_aist"] <= 1.0


def test_tracker_plugins_are_scored_beside_ours_and_failures_listed(take, tmp_path):
    import sys

    from dancebench.bench.cache import stage_key
    from dancebench.bench.plugin_units import plugin_unit
    from dancebench.plugins.registry import PluginSpec

    cap = _fake_capture(take, tmp_path / "cap", cameras=["cam01", "cam00"])
    np.save(tmp_path / "true.npy", load_truth(take)["angles"])
    copy = f"import shutil, sys; shutil.copy(\"{tmp_path / 'true.npy'}\", sys.argv[2])"
    specs = [PluginSpec("copycat", "tracker", "command", f"{sys.executable} -c '{copy}' "
                        "{take} {out}/angles.npy"),
             PluginSpec("sleepy", "tracker", "command", f"{sys.executable} -c 'import time; "
                        "time.sleep(30)' {take} {out}", 1.0)]
    job = {"subject": "random", "take": str(take), "detections": str(cap / "markers2d.npz"),
           "n_frames": json.loads((take / "take.json").read_text())["n_frames"], "n_dof": 22}
    plugins = {}
    for spec in specs:
        key = stage_key("plugins", plugin=spec.to_dict(), inputs=[str(take)])
        [(entry, _)] = plugin_unit((str(tmp_path / "cache"), False, spec.to_dict(),
                                    [(key, [job])]))
        plugins[spec.name] = ("tracker", entry)
    metrics, speed, section = scoring.score_tracking(
        {"random": take}, {("random", "apf"): cap}, tmp_path, plugins=plugins)
    assert metrics["tracking.random.copycat.mpjpe_mm"] < FK_AGREEMENT_MM
    assert metrics["tracking.random.apf.mpjpe_mm"] < FK_AGREEMENT_MM  # ours kept
    assert not any(".sleepy." in k for k in metrics)
    assert speed["tracking.random.copycat.fps_cpu"] > 0
    [error] = section.tables[-1].rows
    assert error[:2] == ["sleepy", "random"] and "plugin 'sleepy': timed out" in error[2]
