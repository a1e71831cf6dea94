"""Realism levels (issue 13): settings, motion blur's sub-frames and its rendering."""

import json

import cv2
import numpy as np
import pytest
from world_fixtures import rest_humanoid

from synth_data.errors import InputError
from synth_data.realism import MAX_SUBFRAMES, exposure_samples, settings, subframe_angles
from synth_data.render import BACKGROUND_RGB, CameraRenderer
from synth_data.rig import make_rig
from synth_data.scenarios import PRESETS, generate

CENTRE = MAX_SUBFRAMES // 2


def test_levels_set_the_shutter_and_a_field_overrides_its_level():
    smoke = PRESETS["smoke"]
    assert settings(smoke)["shutter_s"] == 0.0  # studio: no blur
    assert settings(smoke.replace(realism="lab"))["shutter_s"] == pytest.approx(1 / 60)
    assert settings(smoke.replace(realism="lab", shutter_s=0.0))["shutter_s"] == 0.0
    assert settings(smoke.replace(shutter_s=0.01)) == {
        "realism": "studio", "shutter_s": 0.01, "full_well_e": 0.0, "read_noise_e": 0.0,
        "bitrate_mbps": 0.0, "lit_markers": 0.0, "key_light_k": 0.0, "light_drop": 0.0,
        "head": 0.0, "lens_distortion": 0.0}
    with pytest.raises(InputError, match="full_well_e=10.0"):
        settings(smoke.replace(full_well_e=10))
    with pytest.raises(InputError, match="realism='office'"):
        smoke.replace(realism="office")
    with pytest.raises(InputError, match="shutter_s=0.05"):
        smoke.replace(shutter_s=0.05)  # longer than a frame at 30 fps


def test_subframes_are_centred_on_the_frame_and_follow_the_motion():
    t = np.arange(12.0)
    angles = np.column_stack([0.1 * t, 0.02 * t**2, np.sin(t)])
    sub = subframe_angles(angles, fps=30.0, shutter_s=1 / 60)
    assert sub.shape == (12, MAX_SUBFRAMES, 3)
    assert np.array_equal(sub[:, CENTRE], angles)  # the frame's own instant, exactly
    offsets = np.linspace(-0.25, 0.25, MAX_SUBFRAMES)  # half a frame of exposure
    inner = slice(1, -1)
    np.testing.assert_allclose(sub[inner, :, 0], 0.1 * (t[inner, None] + offsets), atol=1e-12)
    np.testing.assert_allclose(sub[inner, :, 1], 0.02 * (t[inner, None] + offsets) ** 2,
                               atol=1e-12)  # a spline reproduces a quadratic
    assert np.all(sub[0, :CENTRE] == angles[0])  # held before the first frame


def test_the_number_of_samples_follows_the_fastest_markers_image_path():
    camera = make_rig(width=640, height=480)[0]
    still = np.tile(camera.center + 3.0 * camera.R[2], (MAX_SUBFRAMES, 2, 1))
    assert exposure_samples(camera, still).tolist() == [CENTRE]
    px_per_m = camera.matrix[0, 0] / 3.0
    counts = []
    for path_px in (3.0, 7.0, 30.0):
        moving = still.copy()
        moving[:, 1] += np.linspace(0, path_px / px_per_m, MAX_SUBFRAMES)[:, None] * camera.R[0]
        samples = exposure_samples(camera, moving, step_px=2.0)
        assert CENTRE in samples and np.all(np.diff(samples) == np.diff(samples)[0])
        counts.append(len(samples))
    assert counts == [3, 5, 9]


@pytest.fixture(scope="module")
def world():
    humanoid, pose, marker_geoms = rest_humanoid()
    return humanoid.geoms(), pose, marker_geoms


def test_a_moving_body_draws_a_streak_over_its_exposure(world):
    """Sideways motion over the exposure widens the body's image by the motion's length."""
    geoms, pose, marker_geoms = world
    camera = make_rig(width=320, height=240)[0]
    shift_m = 0.15
    exposure = np.repeat(pose[None], MAX_SUBFRAMES, axis=0)
    exposure[:, :, :3, 3] += np.linspace(-0.5, 0.5, MAX_SUBFRAMES)[:, None, None] * (
        shift_m * camera.R[0])
    renderer = CameraRenderer(geoms, width=320, height=240, marker_geoms=marker_geoms)
    try:
        renderer.set_camera(camera)
        still_rgb, still_depth = renderer.render(pose)
        same_rgb, _ = renderer.render(np.repeat(pose[None], 3, axis=0))
        blur_rgb, blur_depth = renderer.render(exposure)
    finally:
        renderer.close()
    assert np.array_equal(same_rgb, still_rgb)  # a still exposure is the instant
    # the depth is the frame's own instant's, up to the rounding of a wider crop's
    # projection (a few steps of the 24-bit depth buffer, as in test_rig_render)
    assert np.array_equal(blur_depth > 0, still_depth > 0)
    assert np.abs(blur_depth - still_depth).max() < 1e-3
    background = np.array(BACKGROUND_RGB) * 255

    def columns(rgb):
        drawn = np.abs(rgb[:120].astype(float) - background).max(axis=2) > 8  # above floor
        return np.flatnonzero(drawn.any(axis=0))

    still_cols, blur_cols = columns(still_rgb), columns(blur_rgb)
    depth_m = (pose[:, :3, 3] @ camera.R[2] + camera.tvec[2]).mean()
    streak_px = camera.matrix[0, 0] * shift_m / depth_m
    widening = (blur_cols[-1] - blur_cols[0]) - (still_cols[-1] - still_cols[0])
    assert abs(widening - streak_px) <= 3, (widening, streak_px)
    # the streak's ends are faint: a ninth of the exposure at its outermost columns
    edge = np.abs(blur_rgb[:120, blur_cols[0]].astype(float) - background).max()
    core = np.abs(still_rgb[:120, still_cols].astype(float) - background).max()
    assert edge < 0.5 * core


def test_a_lab_take_is_blurred_and_records_its_realism(tmp_path):
    # the random motion is slow: a whole frame of exposure at 320x240 blurs it by pixels
    options = {"duration_s": 0.5, "n_cameras": 1, "lossless": True, "progress": False,
               "workers": 1}
    studio = generate("random", preset="smoke", seed=4, out=tmp_path / "studio", **options)
    lab, again = (generate("random", preset="smoke", seed=4, out=tmp_path / name, realism="lab",
                           shutter_s=1 / 30, full_well_e=0, **options)
                  for name in ("lab", "again"))  # the blur alone: no sensor noise
    world = json.loads((lab / "truth" / "world.json").read_text())
    assert world["realism"]["shutter_s"] == pytest.approx(1 / 30)
    assert json.loads((studio / "truth" / "world.json").read_text())["realism"]["shutter_s"] == 0

    def frames(take):
        capture = cv2.VideoCapture(str(take / "video" / "cam00.mkv"))
        out = []
        while (read := capture.read())[0]:
            out.append(read[1])
        return np.stack(out)

    assert not np.array_equal(frames(studio), frames(lab))
    assert np.array_equal(frames(lab), frames(again))
    assert np.array_equal(np.load(lab / "truth" / "markers3d.npy"),
                          np.load(studio / "truth" / "markers3d.npy"))  # truth at the instant


def test_sensor_noise_follows_the_photon_transfer_model_and_its_seed():
    from synth_data.realism import sensor_noise

    grey = np.full((200, 200, 3), 128, dtype=np.uint8)
    noisy = sensor_noise(grey, np.random.default_rng(1), full_well_e=6000.0, read_noise_e=8.0)
    again = sensor_noise(grey, np.random.default_rng(1), full_well_e=6000.0, read_noise_e=8.0)
    assert np.array_equal(noisy, again)
    charge = 6000.0 * (128 / 255) ** 2.2
    expected_e = np.sqrt(charge + 8.0**2)  # shot + read, electrons
    # through the gamma's slope at 128: d code / d charge
    slope = 255 / 2.2 * (charge / 6000.0) ** (1 / 2.2 - 1) / 6000.0
    assert np.std(noisy.astype(float)) == pytest.approx(expected_e * slope, rel=0.08)
    assert abs(np.mean(noisy.astype(float)) - 128) < 0.3
    dark = sensor_noise(np.zeros_like(grey), np.random.default_rng(2), full_well_e=6000.0,
                        read_noise_e=8.0)
    assert dark.min() == 0 and dark.max() > 0  # read noise lifts black, clipped at 0


def test_a_lab_take_is_h264_at_its_bitrate(tmp_path):
    take = generate("random", preset="smoke", seed=5, out=tmp_path / "lab", realism="lab",
                    duration_s=0.5, width=96, height=72, n_cameras=1, progress=False,
                    workers=1)
    capture = cv2.VideoCapture(str(take / "video" / "cam00.mp4"))
    fourcc = int(capture.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode().lower()
    assert fourcc in ("avc1", "h264"), fourcc
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == 15
    world = json.loads((take / "truth" / "world.json").read_text())
    assert world["realism"]["bitrate_mbps"] == 4.0 and world["realism"]["full_well_e"] == 6000.0
