"""Realism levels (issue 13): lit markers, the key light, a head and lens distortion."""

import dataclasses

import numpy as np
import pytest
from world_fixtures import rest_humanoid

from synth_data.errors import InputError
from synth_data.lens import LensMap, _corner_radius, check_distortions, draw_distortions
from synth_data.lighting import add_head, brightness, dim, kelvin_rgb
from synth_data.realism import settings
from synth_data.render import CameraRenderer
from synth_data.rig import make_rig
from synth_data.scenarios import PRESETS

LUMA = (0.2126, 0.7152, 0.0722)


def test_a_levels_ranges_are_drawn_from_the_seed_and_a_field_overrides_them():
    field = PRESETS["smoke"].replace(realism="field")
    a, again, other = settings(field, 1), settings(field, 1), settings(field, 2)
    assert a == again and a["key_light_k"] != other["key_light_k"]
    assert 2800 <= a["key_light_k"] <= 4200 and 0.25 <= a["light_drop"] <= 0.35
    assert settings(field, None)["key_light_k"] == [2800.0, 4200.0]  # validation only
    fixed = settings(field.replace(key_light_k=5000, lens_distortion=0), 1)
    assert fixed["key_light_k"] == 5000 and fixed["lens_distortion"] == 0
    assert fixed["light_drop"] == a["light_drop"]  # one override leaves the others' draws
    with pytest.raises(InputError, match="lit_markers=0.5"):
        field.replace(lit_markers=0.5)
    with pytest.raises(InputError, match="key_light_k=900"):
        field.replace(key_light_k=900)


def test_a_black_body_is_warm_at_low_kelvin_and_keeps_its_luminance():
    warm, daylight, cold = kelvin_rgb(3000), kelvin_rgb(6504), kelvin_rgb(12000)
    # near white: D65 lies just off the Planckian locus (above it, towards green)
    np.testing.assert_allclose(daylight, 1.0, atol=0.05)
    assert warm[0] > warm[1] > warm[2] and cold[2] > cold[0]
    for rgb in (warm, daylight, cold):
        assert rgb @ LUMA == pytest.approx(1.0)
    assert np.array_equal(kelvin_rgb(0), np.ones(3))


def test_the_lights_dim_steadily_in_linear_light():
    assert brightness(0, 31, 0.3) == 1.0 and brightness(30, 31, 0.3) == pytest.approx(0.7)
    frame = np.full((2, 2, 3), 200, dtype=np.uint8)
    assert dim(frame, 1.0) is frame
    linear = (dim(frame, 0.5).astype(float) / 255) ** 2.2
    np.testing.assert_allclose(linear, 0.5 * (200 / 255) ** 2.2, rtol=0.02)


@pytest.fixture(scope="module")
def world():
    humanoid, pose, marker_geoms = rest_humanoid()
    return humanoid, pose, marker_geoms


def test_the_head_sits_on_the_neck_under_the_head_marker(world):
    humanoid, pose, _ = world
    names = humanoid.geom_names
    geoms, posed = add_head(humanoid.geoms(), pose, head_marker=names.index("marker_head"),
                            neck_marker=names.index("marker_neck"), marker_radius_m=0.035)
    assert len(geoms) == len(names) + 1 and geoms[-1]["name"] == "head"
    centre, radius = posed[-1, :3, 3], geoms[-1]["size"][0]
    head, neck = pose[names.index("marker_head"), :3, 3], pose[names.index("marker_neck"), :3, 3]
    assert np.linalg.norm(head - centre) == pytest.approx(radius + 0.035)  # touching
    assert np.linalg.norm(neck - centre) == pytest.approx(radius)  # on the neck
    assert centre[2] < head[2]


def _marker_pixels(rgb, colour):
    """Pixels of the image nearest in hue to a saturated marker colour."""
    rgb = rgb.astype(float)
    chroma = rgb - rgb.mean(axis=2, keepdims=True)
    target = np.asarray(colour, float) - np.mean(colour)
    score = chroma @ target / (np.linalg.norm(target) * (np.linalg.norm(chroma, axis=2) + 1e-9))
    return (score > 0.95) & (np.linalg.norm(chroma, axis=2) > 40)


def test_lit_markers_vary_in_colour_across_the_ball_and_unlit_ones_do_not(world):
    humanoid, pose, marker_geoms = world
    geoms = humanoid.geoms()
    camera = make_rig(width=640, height=480)[0]  # a marker's image: about 5 px in radius
    head = humanoid.geom_names.index("marker_head")
    colour = np.round(np.array(geoms[head]["rgba"][:3]) * 255)
    spread = {}
    for lit in (False, True):
        renderer = CameraRenderer(geoms, width=640, height=480, marker_geoms=marker_geoms,
                                  lit_markers=lit, key_rgb=kelvin_rgb(3200) if lit else (1, 1, 1))
        try:
            renderer.set_camera(camera)
            rgb, _ = renderer.render(pose)
        finally:
            renderer.close()
        centre = np.round(camera.project(pose[head, :3, 3][None])[0]).astype(int)
        window = rgb[centre[1] - 1:centre[1] + 2, centre[0] - 1:centre[0] + 2].reshape(-1, 3)
        assert _marker_pixels(window[None], colour).mean() > 0.5  # still the marker's hue
        spread[lit] = window.astype(float).std(axis=0).max()
        if not lit:
            assert np.array_equal(rgb[centre[1], centre[0]], colour)  # flat, exact
    assert spread[False] == 0 and spread[True] > 3


def test_coefficients_that_fold_the_image_are_refused_naming_the_coefficient():
    camera = make_rig(width=640, height=480)[0]
    rc = _corner_radius(camera)
    camera.distortions = np.array([-0.6 / rc**2, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="cam00: distortion k1=.* folds the image"):
        check_distortions(camera)
    camera.distortions = np.array([0.0, 0.0, 0.0, 0.0, -0.5 / rc**6])
    with pytest.raises(InputError, match="distortion k3="):
        check_distortions(camera)
    camera.distortions = draw_distortions(camera, 0.05, np.random.default_rng(0))
    check_distortions(camera)
    k1, k2, _, _, k3 = camera.distortions
    assert k1 < 0 and k3 == 0  # barrel, no k3
    assert -(k1 * rc**2 + k2 * rc**4) == pytest.approx(0.05)  # the corner's displacement


def test_a_distorted_camera_draws_each_marker_where_its_projection_puts_it(world):
    humanoid, pose, marker_geoms = world
    geoms = humanoid.geoms()
    camera = make_rig(width=320, height=240)[0]
    camera.distortions = draw_distortions(camera, 0.08, np.random.default_rng(1))
    lens = LensMap(camera)
    assert lens.pinhole.size[0] > 320 and not np.any(lens.pinhole.distortions)
    renderer = CameraRenderer(geoms, width=320, height=240, marker_geoms=marker_geoms)
    try:
        renderer.set_camera(camera)
        rgb, depth = renderer.render(pose)
    finally:
        renderer.close()
    assert rgb.shape == (240, 320, 3) and depth.shape == (240, 320)
    errors = []
    for g in marker_geoms:
        colour = np.round(np.array(geoms[g]["rgba"][:3]) * 255)
        if sum(np.array_equal(colour, np.round(np.array(geoms[h]["rgba"][:3]) * 255))
               for h in marker_geoms) > 1:
            continue  # a left-right pair shares its colour
        uv = camera.project(pose[g, :3, 3][None])[0]
        ys, xs = np.nonzero(_marker_pixels(rgb, colour))
        if len(xs) > 5:
            errors.append(np.hypot(xs.mean() - uv[0], ys.mean() - uv[1]))
    assert len(errors) >= 3 and max(errors) < 0.75, errors


#: SHA-256 of the rest pose's frames at 160x120 in the first two cameras of the default
#: rig, rendered by the renderer as it was before lit markers, heads and lenses (main
#: at acea536, Mesa llvmpipe of this machine's image): studio must not change.
STUDIO_FRAMES_SHA256 = ["23ae4fac6758bf97c4bee18b02da51419ad03656f0a1c96155e9be4b4c236d5b",
                        "eece3cf4da0f61ad238cb0fbcef33eac5a35cb7576801bc189bdbdbd878484b7"]


def test_studio_frames_are_those_of_the_renderer_before_these_effects(world):
    import hashlib

    humanoid, pose, marker_geoms = world
    effects = settings(PRESETS["smoke"], 7)
    assert not any(effects[k] for k in ("lit_markers", "key_light_k", "light_drop", "head",
                                        "lens_distortion"))
    renderer = CameraRenderer(humanoid.geoms(), width=160, height=120, marker_geoms=marker_geoms,
                              lit_markers=False, key_rgb=kelvin_rgb(effects["key_light_k"]))
    try:
        digests = []
        for camera in make_rig(width=160, height=120, n_cameras=2):
            renderer.set_camera(camera)
            digests.append(hashlib.sha256(renderer.render(pose)[0].tobytes()).hexdigest())
    finally:
        renderer.close()
    assert digests == STUDIO_FRAMES_SHA256


def test_a_distorted_takes_cameras_toml_reads_back_and_undistorts_its_truth(tmp_path):
    from dancebench.capture.cameras import CameraGroup
    from synth_data.scenarios import generate

    take = generate("random", preset="smoke", seed=4, out=tmp_path / "take", duration_s=0.2,
                    n_cameras=2, lossless=True, lens_distortion=0.04, workers=1, progress=False)
    cameras = CameraGroup.load(take / "cameras.toml")
    assert cameras.has_distortion and cameras[0].distortions[0] < 0
    truth = np.load(take / "truth" / "markers2d.npz")["uv"]
    markers = np.load(take / "truth" / "markers3d.npy")
    np.testing.assert_allclose(cameras.project(markers), truth, atol=1e-6)  # distorted pixels
    ideal = CameraGroup([dataclasses.replace(c, distortions=np.zeros(5)) for c in cameras])
    undistorted = np.stack([c.undistort(uv) for c, uv in zip(cameras, truth, strict=True)])
    np.testing.assert_allclose(undistorted, ideal.project(markers), atol=1e-3)
    # the lens moved them (little: the dancer is near the image centre)
    assert np.abs(truth - ideal.project(markers)).max() > 0.2
