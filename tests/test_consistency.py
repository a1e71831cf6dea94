"""Consistency checks between a take, its capture and the model (issue 18, requirement 3).

A video replaced by another camera's, an edited ``body.json``, captures swapped between
takes and a track that lost the dancer are errors or loud warnings, not garbage with exit 0.
"""

import json
import shutil

import numpy as np
import pytest
from outdir_fixtures import TINY

from dancebench.capture.quality import LOST_SHARE, track_quality
from dancebench.capture.run import capture_take
from dancebench.cli import main
from dancebench.errors import InputError, TakeError
from dancebench.io import load_take
from dancebench.io.capture import check_capture
from dancebench.io.meta import take_id
from dancebench.motion.pipeline import train_model
from synth_data.scenarios import generate


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """Two tiny takes of different seeds (64x48: too small to see markers, so lost)."""
    root = tmp_path_factory.mktemp("takes")
    return [generate("random", seed=seed, out=root / f"t{seed}", **TINY) for seed in (1, 2)]


@pytest.fixture(scope="module")
def captures(takes, tmp_path_factory):
    root = tmp_path_factory.mktemp("captures")
    return [capture_take(t, root / t.name, tracker="triangulate", progress=False) and
            root / t.name for t in takes]


def _copy(take, tmp_path):
    return shutil.copytree(take, tmp_path / "take")


def test_a_video_replaced_by_another_cameras_is_refused(takes, tmp_path):
    copy = _copy(takes[0], tmp_path)
    shutil.copy(copy / "video" / "cam01.mp4", copy / "video" / "cam00.mp4")
    with pytest.raises(TakeError, match=r"cam00.mp4: sha256 differs from take.json"):
        capture_take(copy, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_a_body_json_with_a_marker_removed_is_refused(takes, tmp_path):
    copy = _copy(takes[0], tmp_path)
    body = json.loads((copy / "body.json").read_text())
    body["markers"] = body["markers"][1:]
    (copy / "body.json").write_text(json.dumps(body))
    with pytest.raises(TakeError, match=r"body.json: sha256 differs from take.json"):
        capture_take(copy, tmp_path / "out", progress=False)


def test_a_capture_records_its_take_and_markers(takes, captures):
    record = json.loads((captures[0] / "capture.json").read_text())
    take = load_take(takes[0])
    assert record["take_id"] == take_id(takes[0]) != take_id(takes[1])
    assert record["markers"] == [m.name for m in take.body.markers]
    assert check_capture(captures[0], take)["take_id"] == record["take_id"]


def test_captures_swapped_between_takes_are_refused_by_train(takes, captures, tmp_path):
    with pytest.raises(InputError, match=r"capture.json: a capture of take .*t2.*, not of "
                                         r".*t1 .*give each --take its own --capture"):
        check_capture(captures[1], load_take(takes[0]))
    with pytest.raises(InputError, match="not of"):
        train_model([(takes[0], captures[1])], tmp_path / "model", progress=None)
    assert not (tmp_path / "model").exists()


@pytest.mark.parametrize("field, value, message", [
    ("status", "partial", "status 'partial', expected 'complete'"),
    ("markers", ["head"], r"tracked the markers \['head'\], but .*body.json has"),
    ("n_frames", 5, "5 frames, the take has 6"),
])
def test_a_capture_record_that_disagrees_with_its_take_is_refused(takes, captures, tmp_path,
                                                                 field, value, message):
    copy = shutil.copytree(captures[0], tmp_path / "capture")
    record = json.loads((copy / "capture.json").read_text())
    record[field] = value
    (copy / "capture.json").write_text(json.dumps(record))
    with pytest.raises(InputError, match=message):
        check_capture(copy, load_take(takes[0]))


def test_a_capture_without_a_record_is_left_to_the_shape_check(takes, tmp_path):
    assert check_capture(tmp_path, load_take(takes[0])) is None


def test_a_lost_track_warns_in_capture_json_and_fails_with_strict(takes, tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["capture", str(takes[0]), "--out", str(out), "--quiet",
                 "--tracker", "triangulate"]) == 0
    quality = json.loads((out / "capture.json").read_text())["quality"]
    assert quality["lost"] and quality["lost_frames"] == 6
    assert "the track is lost: 6 of 6 frames" in quality["warning"]
    assert "WARNING: the track is lost" in capsys.readouterr().err
    assert main(["capture", str(takes[0]), "--out", str(out), "--quiet", "--force",
                 "--tracker", "triangulate", "--strict"]) == 1
    assert (out / "capture.json").exists()


def test_track_quality_counts_held_far_and_undefined_frames():
    held = np.array([False, True, False, False, False, False])
    residual = np.array([1.0, 1.0, 12.5, np.nan, 3.0, 12.0])
    q = track_quality(held, residual, outlier_px=12.0)
    assert q["lost_frames"] == 3 and q["lost_share"] == 0.5
    assert not q["lost"] and q["warning"] is None  # exactly half is not more than half
    q = track_quality(held, residual, outlier_px=2.0)
    assert q["lost_frames"] == 5 and q["lost"] and "5 of 6 frames" in q["warning"]
    assert LOST_SHARE == 0.5
    empty = track_quality(np.zeros(0, bool), np.zeros(0), outlier_px=12.0)
    assert not empty["lost"] and empty["lost_share"] == 0.0


def test_a_clean_capture_is_not_lost(tmp_path):
    take = generate("random", seed=0, out=tmp_path / "t", preset="smoke", workers=1,
                    progress=False, duration_s=0.2, n_cameras=3)
    summary = capture_take(take, tmp_path / "c", tracker="triangulate", progress=False)
    assert summary["quality"]["lost_frames"] == 0 and not summary["quality"]["lost"]


@pytest.mark.parametrize("entry", ["audio.wav", "video", "segments.csv"])
def test_a_link_that_leaves_the_take_is_refused_unless_allowed(takes, tmp_path, capsys, entry):
    copy = _copy(takes[0], tmp_path)
    moved = tmp_path / f"elsewhere-{entry}"
    (copy / entry).rename(moved)
    (copy / entry).symlink_to(moved)
    with pytest.raises(TakeError, match=f"{entry}: leads outside the take folder .* pass "
                                        "--allow-outside"):
        load_take(copy)
    assert load_take(copy, verify=True, allow_outside=True).n_frames == 6
    assert main(["check", str(copy)]) == 1
    assert f"{entry}: leads outside the folder, to {moved}" in capsys.readouterr().out
    assert main(["check", str(copy), "--allow-outside"]) == 0
    argv = ["capture", str(copy), "--out", str(tmp_path / "c"), "--quiet", "--tracker",
            "triangulate"]
    assert main(argv) == 2 and not (tmp_path / "c").exists()
    assert main([*argv, "--allow-outside"]) == 0


def test_a_link_inside_the_take_is_fine(takes, tmp_path):
    copy = _copy(takes[0], tmp_path)
    (copy / "video" / "cam00.mp4").rename(copy / "cam00-real.mp4")
    (copy / "video" / "cam00.mp4").symlink_to(copy / "cam00-real.mp4")
    assert load_take(copy, verify=True).n_frames == 6
