import cv2
import numpy as np
import pytest
from capture_world import default_body

from dancebench.capture.markers import (
    DetectorSettings,
    MarkerDetections,
    MarkerDetector,
    detector_hash,
    marker_colour_groups,
)
from dancebench.errors import InputError

CENTROID_TOL_PX = 0.15   # antialiased 4 px discs, shaded, no compression
SHIFT = 4                # cv2 fixed-point bits for sub-pixel drawing


@pytest.fixture(scope="module")
def body():
    return default_body()


@pytest.fixture(scope="module")
def detector(body):
    return MarkerDetector(body)


def _draw(centres, rgbs, *, shade=1.0, size=(240, 320)):
    img = np.full(size + (3,), 150, np.uint8)
    img[size[0] // 2:] = (90, 95, 100)                       # floor
    for (u, v), rgb in zip(centres, rgbs, strict=True):
        bgr = tuple(int(c * shade) for c in rgb[::-1])
        cv2.circle(img, (int(round(u * 2**SHIFT)), int(round(v * 2**SHIFT))), 4 * 2**SHIFT, bgr,
                   -1, cv2.LINE_AA, SHIFT)
    return img


def test_subpixel_centroids_and_shared_colours(body, detector):
    rng = np.random.default_rng(0)
    centres = np.stack([rng.uniform(10, 310, 15), rng.uniform(10, 230, 15)], axis=1)
    centres[:, 0] = 15 + 20 * np.arange(15) + rng.uniform(0, 0.9, 15)  # keep discs apart
    rgbs = [m.rgb for m in body.markers]
    uv, conf = detector.detect(_draw(centres, rgbs, shade=0.6))
    colour, _ = marker_colour_groups(body)
    for m in range(15):
        slots = np.flatnonzero(colour == colour[m])
        d = np.linalg.norm(uv[slots] - centres[m], axis=1)
        assert np.nanmin(d) < CENTROID_TOL_PX, body.markers[m].name
    assert np.all(conf > 0.5)


def test_nothing_found_is_nan(detector):
    uv, conf = detector.detect(_draw([], []))
    assert np.all(np.isnan(uv)) and np.all(conf == 0)


def test_thin_streak_is_rejected_by_shape(body, detector):
    img = _draw([], [])
    cv2.line(img, (20, 20), (200, 25), body.markers[0].rgb[::-1], 3)
    uv, _ = detector.detect(img)
    assert np.all(np.isnan(uv))


def test_detect_survives_lossy_compression(body, detector, tmp_path):
    centres = np.stack([20 + 20 * np.arange(15), np.full(15, 60.3)], axis=1)
    img = _draw(centres, [m.rgb for m in body.markers])
    ok, jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 75])
    uv, _ = detector.detect(cv2.imdecode(jpg, cv2.IMREAD_COLOR))
    assert np.count_nonzero(np.isfinite(uv[:, 0])) == 15
    colour, _ = marker_colour_groups(body)
    for m in range(15):
        slots = np.flatnonzero(colour == colour[m])
        assert np.nanmin(np.linalg.norm(uv[slots] - centres[m], axis=1)) < 0.5


def test_bad_image_is_named(detector):
    with pytest.raises(InputError, match="expected a BGR uint8 image"):
        detector.detect(np.zeros((10, 10), np.uint8))


def test_grey_marker_colour_is_refused():
    from dancebench.body import Body
    from synth_data.bodies import default_body_spec

    spec = default_body_spec()
    spec["markers"][0]["rgb"] = [120, 120, 130]
    with pytest.raises(InputError, match="too grey for CbCr detection"):
        MarkerDetector(Body(spec))


def test_detections_round_trip_and_candidates(body, tmp_path):
    colour, _ = marker_colour_groups(body)
    uv = np.random.default_rng(1).normal(size=(2, 3, 15, 2))
    det = MarkerDetections(uv, np.ones((2, 3, 15)), colour, ["a", "b"],
                           [m.name for m in body.markers])
    det.save(tmp_path / "markers2d.npz")
    back = MarkerDetections.load(tmp_path / "markers2d.npz")
    assert np.array_equal(back.uv, uv) and back.cameras == ["a", "b"]
    cand = det.candidates()
    assert cand.shape == (15, 2)
    names = [m.name for m in body.markers]
    assert set(cand[names.index("l_wrist")]) == {names.index("l_wrist"), names.index("r_wrist")}
    assert set(cand[names.index("head")]) == {names.index("head")}
    assert back.subset(["b"]).uv.shape == (1, 3, 15, 2)


def test_detections_bad_shape_and_missing_file(body, tmp_path):
    colour, _ = marker_colour_groups(body)
    with pytest.raises(InputError, match="expected \\(2, T, 15, 2\\)"):
        MarkerDetections(np.zeros((2, 3, 14, 2)), np.zeros((2, 3, 14)), colour, ["a", "b"],
                         [m.name for m in body.markers])
    with pytest.raises(InputError, match="detections file not found"):
        MarkerDetections.load(tmp_path / "nope.npz")


def test_settings_are_used(body):
    strict = MarkerDetector(body, DetectorSettings(min_area_px=500))
    centres = np.stack([20 + 20 * np.arange(15), np.full(15, 60.0)], axis=1)
    uv, _ = strict.detect(_draw(centres, [m.rgb for m in body.markers]))
    assert np.all(np.isnan(uv))   # 4 px discs are far below 500 px


def _disc_image(body, radius_px, *, size=(240, 320)):
    """Every marker colour as a disc of ``radius_px`` pixels, 20 px apart."""
    img = np.full(size + (3,), 150, np.uint8)
    for m, mk in enumerate(body.markers):
        centre = (int((15 + 20 * m) * 2**SHIFT), int(60 * 2**SHIFT))
        cv2.circle(img, centre, int(radius_px * 2**SHIFT), mk.rgb[::-1], -1, cv2.LINE_AA, SHIFT)
    return img


def test_least_area_follows_the_expected_marker_size(body):
    # 0.9 px discs (about 4 px of area, antialiased) fall under the fixed 6 px floor but not
    # under a quarter of their own expected area; 6 px discs are kept either way.
    small = _disc_image(body, 0.9)
    fixed = MarkerDetector(body)
    adaptive = MarkerDetector(body, marker_radius_px=0.9)
    assert adaptive.min_area == pytest.approx(max(1.0, 0.25 * np.pi * 0.9**2))
    assert np.count_nonzero(np.isfinite(fixed.detect(small)[0][:, 0])) == 0
    assert np.count_nonzero(np.isfinite(adaptive.detect(small)[0][:, 0])) == 15
    # a near camera: 0.9 px specks are noise next to 6 px markers
    near = MarkerDetector(body, marker_radius_px=6.0)
    assert np.all(np.isnan(near.detect(small)[0]))
    assert np.count_nonzero(np.isfinite(near.detect(_disc_image(body, 6.0))[0][:, 0])) == 15
    with pytest.raises(InputError, match="marker_radius_px"):
        MarkerDetector(body, marker_radius_px=0.0)


def test_rig_centre_and_marker_radius_from_the_calibration():
    from capture_world import ring_rig

    from dancebench.capture.markers import marker_radius_px, rig_centre

    rig = ring_rig(5, radius_m=3.0, height_m=1.4, focal_px=500.0, target=(0.2, -0.1, 0.9))
    assert np.allclose(rig_centre(rig), [0.2, -0.1, 0.9], atol=1e-9)
    depth = np.hypot(3.0, 0.5)          # every camera of the ring is this far from the target
    radius = marker_radius_px(rig, 0.035, centre=[0.0, 0.0, 0.9])
    assert len(radius) == 5 and np.allclose(radius, 500.0 * 0.035 / depth, rtol=0.05)
    assert marker_radius_px(rig, None) == [None] * 5
    assert rig_centre(rig.subset(["cam00"])) is None    # one axis pins no point down
    for bad in (0.0, -0.01, float("nan"), "3.5 cm", True):
        with pytest.raises(InputError, match="marker_radius_m"):
            marker_radius_px(rig, bad)


def test_classification_equals_a_lookup_of_every_pixel(body, detector):
    rng = np.random.default_rng(3)
    _, rgbs = marker_colour_groups(body)
    img = _draw(rng.uniform(10, 230, (40, 2)), rgbs[rng.integers(0, len(rgbs), 40)])
    img = np.clip(img + rng.normal(0, 20, img.shape), 0, 255).astype(np.uint8)
    ycc = cv2.cvtColor(img, cv2.COLOR_BGR2YCrCb)
    full = detector.lut_class[ycc[..., 1], ycc[..., 2]]
    cls, ys, xs, classes = detector._classify(ycc)
    assert np.count_nonzero(full) > 100                 # the image holds marker pixels
    assert np.array_equal(cls, full)
    assert np.array_equal(full[ys, xs], classes) and np.count_nonzero(full) == len(ys)


def test_detector_hash_is_stored_with_the_detections(body, tmp_path):
    colour, _ = marker_colour_groups(body)
    a, b = detector_hash(DetectorSettings()), detector_hash(DetectorSettings(min_chroma=41.0))
    assert a != b and a == detector_hash(DetectorSettings()) and len(a) == 16
    det = MarkerDetections(np.zeros((1, 2, 15, 2)), np.ones((1, 2, 15)), colour, ["a"],
                           [m.name for m in body.markers], detector=a)
    det.save(tmp_path / "with.npz")
    assert MarkerDetections.load(tmp_path / "with.npz").detector == a
    old = dict(np.load(tmp_path / "with.npz"))
    del old["detector"]                                 # a file written before the hash
    np.savez(tmp_path / "without.npz", **old)
    assert MarkerDetections.load(tmp_path / "without.npz").detector is None


@pytest.mark.parametrize("h, w", [(2, 2), (1, 3), (3, 1), (2, 3)])
def test_blobs_of_a_few_pixels_are_found_at_their_centres(body, h, w):
    # as a far camera of a 320x240 rig images a marker (OpenCV's moments would read a
    # 2 x 2 float patch as two points: the centroid is computed here)
    tiny = MarkerDetector(body, marker_radius_px=1.0)
    img = np.full((60, 80, 3), 150, np.uint8)
    img[30:30 + h, 40:40 + w] = body.markers[2].rgb[::-1]       # the head: one slot
    uv, conf = tiny.detect(img)
    assert np.allclose(uv[2], (40 + (w - 1) / 2, 30 + (h - 1) / 2)) and conf[2] > 0
