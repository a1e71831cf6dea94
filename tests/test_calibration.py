"""Calibration from a ChArUco session: the world films it, the system recovers the rig."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from dancebench.capture.calibrate import _check_seen, calibrate
from dancebench.errors import InputError
from dancebench.metrics.calibration import umeyama
from synth_data.calibration import board_path, write_calibration
from synth_data.rig import make_rig


def _session(tmp_path, *, n_frames=40, n_cameras=4):
    rig = make_rig(n_cameras=n_cameras, width=320, height=240, radius_m=2.3,
                   heights_m=(2.6, 2.9))
    (tmp_path / "take.json").write_text(json.dumps({"cameras": rig.names}))
    write_calibration(tmp_path, rig, np.random.default_rng(3), n_frames=n_frames, fps=30.0,
                      lossless=True)
    return rig


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calib")
    return folder, _session(folder)


def test_board_path_is_seeded_and_starts_on_the_floor():
    R1, t1 = board_path(np.random.default_rng(5), 20)
    R2, t2 = board_path(np.random.default_rng(5), 20)
    R3, _ = board_path(np.random.default_rng(6), 20)
    assert np.array_equal(R1, R2) and np.array_equal(t1, t2)
    assert not np.allclose(R1[10:], R3[10:])
    assert np.allclose(R1[0] @ [0, 0, 1], [0, 0, -1]) and np.allclose(t1[0], 0)
    assert np.allclose(np.einsum("nij,nkj->nik", R1, R1), np.eye(3))


def test_calibration_recovers_the_rig(session):
    folder, rig = session
    cameras, report = calibrate(folder)
    assert cameras.names == rig.names
    assert report["reprojection_px"] < 0.5
    true_c = np.array([c.center for c in rig])
    est_c = np.array([c.center for c in cameras])
    assert np.max(np.linalg.norm(est_c - true_c, axis=1)) < 0.25
    focal = np.array([c.matrix[0, 0] for c in cameras]) / rig[0].matrix[0, 0]
    assert np.all(np.abs(focal - 1) < 0.1)


def test_a_camera_that_never_sees_the_board_is_named(session, tmp_path):
    folder, rig = session
    (tmp_path / "calib").mkdir()
    (tmp_path / "take.json").write_text((folder / "take.json").read_text())
    for f in (folder / "calib").iterdir():
        (tmp_path / "calib" / f.name).write_bytes(f.read_bytes())
    blank = tmp_path / "calib" / "cam02.mkv"
    writer = cv2.VideoWriter(str(blank), cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (320, 240))
    for _ in range(5):
        writer.write(np.full((240, 320, 3), 118, np.uint8))
    writer.release()
    with pytest.raises(InputError, match="cam02"):
        calibrate(tmp_path)


def test_cameras_never_seeing_the_board_together_are_named():
    views = {"a": {0: None, 1: None}, "b": {1: None}, "c": {5: None}, "d": {5: None}}
    with pytest.raises(InputError, match=r"\['c', 'd'\]"):
        _check_seen(views)
    _check_seen({"a": {0: None}, "b": {0: None, 3: None}, "c": {3: None}})


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(6, 3))
    R = cv2.Rodrigues(np.array([0.3, -0.2, 1.0]))[0]
    s, A, t = umeyama(points, 1.7 * points @ R.T + [1.0, 2.0, 3.0])
    assert s == pytest.approx(1.7) and np.allclose(A, R) and np.allclose(t, [1, 2, 3])


def test_capture_cameras_must_cover_the_take(tmp_path):
    from types import SimpleNamespace

    from dancebench.capture.cameras import Camera, CameraGroup
    from dancebench.capture.run import _other_cameras

    def group(names, width=320):
        return CameraGroup([Camera(n, (width, 240), np.diag([300.0, 300.0, 1.0]), np.zeros(3),
                                   [0.0, 0.0, 3.0]) for n in names])

    take = SimpleNamespace(cameras=group(["cam00", "cam01"]), path=tmp_path)
    path = tmp_path / "cameras.toml"
    group(["cam01", "cam00", "cam02"]).dump(path)
    assert _other_cameras(path, take).names == ["cam00", "cam01"]
    group(["cam00"]).dump(path)
    with pytest.raises(InputError, match="cam01"):
        _other_cameras(path, take)
    group(["cam00", "cam01"], width=640).dump(path)
    with pytest.raises(InputError, match="image size"):
        _other_cameras(path, take)
