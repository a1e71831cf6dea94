"""End-to-end capture on tiny rendered smoke takes (each rendered once per module)."""

import json
import shutil

import cv2
import numpy as np
import pytest

from dancebench.capture.config import CaptureConfig, load_config
from dancebench.capture.markers import DetectorSettings, MarkerDetections, marker_radius_px
from dancebench.capture.run import capture_take
from dancebench.cli import main
from dancebench.errors import InputError, TakeError
from dancebench.io import load_take
from dancebench.metrics.tracking import evaluate
from dancebench.metrics.truth import load_truth
from synth_data.scenarios import generate

pytestmark = pytest.mark.smoke

# 320x240 smoke renders: markers are 3-5 px wide, so errors are larger than at 640x480.
CLEAN_MPJPE_MM = 20.0
DEGRADED_MPJPE_MM = 35.0
# A clean take's visible markers are found, few detections are spurious.
DETECTION_RECALL = 0.8
DETECTION_PRECISION = 0.9
SMOKE = dict(preset="smoke", workers=1, progress=False, duration_s=0.4)


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    root = tmp_path_factory.mktemp("takes")
    return {
        "clean": generate("random", seed=0, out=root / "clean", **SMOKE),
        "dropout": generate("random", seed=0, out=root / "dropout", marker_dropout=0.3, **SMOKE),
        "noise": generate("random", seed=0, out=root / "noise", noise_sigma=6.0, **SMOKE),
    }


def _score(take, out):
    body, truth = load_take(take).body, load_truth(take)
    return evaluate(truth["angles"], np.load(out / "angles.npy"), body,
                    reference_markers=truth["markers3d"])


def test_cli_capture_and_score(takes, tmp_path, capsys):
    out = tmp_path / "apf"
    assert main(["capture", str(takes["clean"]), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "capture.json").read_text())
    T = load_take(takes["clean"]).n_frames
    assert summary["status"] == "complete" and summary["frames_tracked"] == T
    assert np.load(out / "angles.npy").shape == (T, 22)
    assert len(summary["per_frame"]["score"]) == T
    assert summary["timing"]["track_fps_cpu"] > 0
    # each camera's least blob area: a quarter of the marker's disc at the rig centre
    take = load_take(takes["clean"])
    radius_px = marker_radius_px(take.cameras, take.body.spec["marker_radius_m"])
    assert summary["min_blob_area_px"] == pytest.approx(
        [max(1.0, 0.25 * np.pi * r**2) for r in radius_px])
    with np.load(out / "markers2d.npz") as z:
        assert z["uv"].shape == (6, T, 15, 2)
    assert main(["score", "capture", str(takes["clean"]), str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["capture"]["mpjpe_mm"] < CLEAN_MPJPE_MM
    assert metrics["detection"]["recall"] > DETECTION_RECALL
    assert metrics["detection"]["precision"] > DETECTION_PRECISION
    assert "capture.mpjpe_mm" in capsys.readouterr().out


@pytest.mark.parametrize("tracker", ["apf", "triangulate"])
def test_both_trackers_on_a_clean_take(takes, tmp_path, tracker):
    capture_take(takes["clean"], tmp_path, tracker=tracker, progress=False)
    assert _score(takes["clean"], tmp_path)["mpjpe_mm"] < CLEAN_MPJPE_MM


@pytest.mark.parametrize("cameras", [["cam00", "cam01", "cam03", "cam04"], ["cam00", "cam02"]])
def test_fewer_cameras(takes, tmp_path, cameras):
    config = CaptureConfig(cameras=tuple(cameras))
    summary = capture_take(takes["clean"], tmp_path, config=config, progress=False)
    assert summary["cameras"] == cameras
    assert _score(takes["clean"], tmp_path)["mpjpe_mm"] < DEGRADED_MPJPE_MM


@pytest.mark.parametrize("world", ["dropout", "noise"])
def test_marker_dropout_and_image_noise(takes, tmp_path, world):
    capture_take(takes[world], tmp_path, progress=False)
    assert _score(takes[world], tmp_path)["mpjpe_mm"] < DEGRADED_MPJPE_MM


def test_same_seed_same_angles(takes, tmp_path):
    a = capture_take(takes["clean"], tmp_path / "a", progress=False)
    b = capture_take(takes["clean"], tmp_path / "b", progress=False)
    assert np.array_equal(np.load(tmp_path / "a" / "angles.npy"),
                          np.load(tmp_path / "b" / "angles.npy"))
    assert a["per_frame"]["score"] == b["per_frame"]["score"]


def _copy(take, tmp_path):
    copy = tmp_path / "take"
    shutil.copytree(take, copy)
    return copy


def test_camera_without_video_is_refused(takes, tmp_path):
    copy = _copy(takes["clean"], tmp_path)
    (copy / "video" / "cam01.mp4").unlink()
    with pytest.raises(TakeError, match="video of camera cam01 missing"):
        capture_take(copy, tmp_path / "out", progress=False)


def test_unequal_video_lengths_are_refused(takes, tmp_path):
    copy = _copy(takes["clean"], tmp_path)
    take = load_take(copy)
    frames = list(take.frames("cam02"))[:5]
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(copy / "video" / "cam02.mp4"),
                             cv2.VideoWriter_fourcc(*"mp4v"), take.fps, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()
    with pytest.raises(TakeError, match="cam02.mp4: 5 frames, take.json says"):
        capture_take(copy, tmp_path / "out", progress=False)


def test_undecodable_video_is_refused(takes, tmp_path):
    copy = _copy(takes["clean"], tmp_path)
    (copy / "video" / "cam03.mp4").write_bytes(b"not a video" * 100)
    with pytest.raises(TakeError, match="cam03.mp4"):
        capture_take(copy, tmp_path / "out", progress=False)


def test_failure_mid_take_keeps_the_previous_capture(takes, tmp_path):
    out = tmp_path / "capture"
    capture_take(takes["clean"], out, tracker="triangulate", progress=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    take = load_take(takes["clean"])
    frames = take.frames

    def broken(name):
        for k, f in enumerate(frames(name)):
            if k == 5:
                raise TakeError(f"{name}: decoding stopped after 5 frames")
            yield f

    take.frames = broken
    with pytest.raises(TakeError, match="decoding stopped after 5 frames"):
        capture_take(take, out, tracker="triangulate", progress=False, force=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["capture"]


def test_unknown_camera_in_config_is_named(takes, tmp_path):
    with pytest.raises(InputError, match=r"cameras \[.cam09.\] not in the rig"):
        capture_take(takes["clean"], tmp_path, config=CaptureConfig(cameras=("cam09",)),
                     progress=False)
    assert load_config().cameras == ()


def test_second_tracker_reuses_the_first_ones_detections(takes, tmp_path, capsys):
    first = capture_take(takes["clean"], tmp_path / "a", tracker="triangulate", progress=False)
    assert first["detections"]["source"] == "videos"
    assert first["timing"]["detections_reused"] is False
    detections = tmp_path / "a" / "markers2d.npz"
    assert main(["capture", str(takes["clean"]), "--out", str(tmp_path / "b"), "--tracker",
                 "triangulate", "--detections", str(detections), "--quiet"]) == 0
    assert "detections reused from" in capsys.readouterr().out
    summary = json.loads((tmp_path / "b" / "capture.json").read_text())
    assert summary["detections"] == {"source": str(detections),
                                     "detector_hash": first["detections"]["detector_hash"]}
    assert summary["timing"]["detections_reused"] is True
    assert summary["timing"]["detect_fps_cpu"] is None
    assert np.array_equal(np.load(tmp_path / "a" / "angles.npy"),
                          np.load(tmp_path / "b" / "angles.npy"))
    with np.load(tmp_path / "a" / "markers2d.npz") as a, \
            np.load(tmp_path / "b" / "markers2d.npz") as b:
        assert np.array_equal(a["uv"], b["uv"], equal_nan=True)


def test_detections_of_other_settings_or_another_take_are_refused(takes, tmp_path):
    capture_take(takes["clean"], tmp_path / "a", tracker="triangulate", progress=False)
    path = tmp_path / "a" / "markers2d.npz"
    other = CaptureConfig(detector=DetectorSettings(min_chroma=45.0))
    with pytest.raises(InputError, match="detector settings .* hash to"):
        capture_take(takes["clean"], tmp_path / "b", config=other, detections=path,
                     progress=False)
    short = MarkerDetections.load(path).frames(3)
    short.save(tmp_path / "short.npz")
    with pytest.raises(InputError, match="3 frames of detections, the take has"):
        capture_take(takes["clean"], tmp_path / "c", detections=tmp_path / "short.npz",
                     progress=False)
    fewer = MarkerDetections.load(path).subset(["cam00", "cam01"])
    fewer.save(tmp_path / "fewer.npz")
    with pytest.raises(InputError, match=r"cameras \['cam02'.* have no detections"):
        capture_take(takes["clean"], tmp_path / "d", detections=tmp_path / "fewer.npz",
                     progress=False)
    assert not (tmp_path / "b").exists()               # refused before any work
