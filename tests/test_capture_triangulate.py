import numpy as np
import pytest
from capture_world import (
    default_body,
    ring_rig,
    smooth_motion,
    synthetic_detections,
    turning_motion,
)

from dancebench.capture.ik import Chain, PoseFitter
from dancebench.capture.triangulate import (
    TriangulateSettings,
    TriangulationTracker,
    triangulate_frame,
    triangulate_frames,
)
from dancebench.errors import InputError

POINT_TOL_M = 0.006      # 0.3 px noise ~ 1.7 mm per view at 3 m; x2 for two-view geometry
MPJPE_TOL_MM = 5.0
JACOBIAN_TOL = 1e-6      # central differences at h = 1e-6 are good to ~1e-9 here


@pytest.fixture(scope="module")
def world():
    body = default_body()
    return body, ring_rig(6), smooth_motion(body, 20, rng=1)


def test_triangulate_frame_with_swaps_dropout_and_an_outlier(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:1], noise_px=0.3, dropout=0.2, rng=0)
    uv = det.uv[:, 0].copy()
    uv[0, 0] = uv[0, 0] + 80.0                   # camera 0 sees the pelvis 80 px off
    points, n_views = triangulate_frame(rig, uv, det.colour)
    truth = body.marker_positions(ref[0])
    for m in range(15):
        same = det.colour == det.colour[m]
        assert np.min(np.linalg.norm(truth[same] - points[m], axis=1)) < POINT_TOL_M
    assert n_views[0] <= 5                       # the outlier view was rejected


def test_single_view_marker_is_nan(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:1], noise_px=0.0, rng=0)
    uv = det.uv[:, 0].copy()
    uv[1:, 2] = np.nan                           # head seen by one camera only
    points, n_views = triangulate_frame(rig, uv, det.colour)
    assert np.all(np.isnan(points[2])) and n_views[2] == 0


def test_ik_recovers_pose_without_warm_start(world):
    body, rig, ref = world
    truth = body.marker_positions(ref[5])
    colour = synthetic_detections(body, rig, ref[:1]).colour
    shuffled = truth.copy()
    names = [m.name for m in body.markers]
    i, j = names.index("l_wrist"), names.index("r_wrist")
    shuffled[[i, j]] = truth[[j, i]]             # sides unknown to the fit
    pose, rms = PoseFitter(body, colour).fit(shuffled)
    assert rms < 1e-3
    assert 1000 * np.abs(body.marker_positions(pose) - truth).max() < MPJPE_TOL_MM


def test_baseline_tracks_and_holds_empty_frames(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref, noise_px=0.3, rng=1)
    det.uv[:, 4] = np.nan
    angles, residual, held = TriangulationTracker(body, rig, det.colour).track(det)
    assert held.tolist() == [t == 4 for t in range(20)]
    assert np.isnan(residual[4]) and np.array_equal(angles[4], angles[3])
    err = 1000 * np.linalg.norm(body.marker_positions(angles) - body.marker_positions(ref),
                                axis=-1)
    assert err[~held].mean() < MPJPE_TOL_MM


def test_too_few_points_holds_rest_pose(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:2], rng=1)
    det.uv[:] = np.nan
    tracker = TriangulationTracker(body, rig, det.colour, TriangulateSettings(min_points=4))
    angles, _, held = tracker.track(det)
    assert held.all() and np.allclose(angles, body.rest_pose())


def test_three_markers_per_colour_is_refused(world):
    body = world[0]
    with pytest.raises(InputError, match="at most two markers per colour"):
        PoseFitter(body, np.zeros(15, dtype=int))


def test_inlier_distance_is_the_marker_radius_in_every_camera(world):
    from dancebench.body import Body
    from dancebench.capture.triangulate import inlier_thresholds

    body = world[0]
    near = ring_rig(3, radius_m=2.5, focal_px=800.0)
    far = ring_rig(3, radius_m=5.0, focal_px=200.0)
    radius = body.spec["marker_radius_m"]
    for rig, dist in ((near, 2.5), (far, 5.0)):
        depth = np.hypot(dist, 1.4 - 0.9)     # ring_rig: cameras at 1.4 m aim at 0.9 m
        expect = rig[0].matrix[0, 0] * radius / depth
        got = inlier_thresholds(rig, body, TriangulateSettings())
        assert np.allclose(got, expect, rtol=1e-6)
        assert np.allclose(inlier_thresholds(rig, body, TriangulateSettings(inlier_share=0.5)),
                           0.5 * expect)
    # without a marker size the fixed pixel distance is used
    spec = {k: v for k, v in body.spec.items() if k != "marker_radius_m"}
    assert np.all(inlier_thresholds(far, Body(spec), TriangulateSettings(inlier_px=4.0)) == 4.0)



def test_chain_jacobian_matches_finite_differences(world):
    body = world[0]
    chain = Chain(body)
    h = 1e-6
    for x in [body.rest_pose(), *body.random_poses(3, rng=4)]:
        X, dX = chain.jacobian(x)
        assert np.allclose(X, body.marker_positions(x), atol=1e-12)
        numeric = np.stack([(body.marker_positions(x + h * e) - body.marker_positions(x - h * e))
                            / (2 * h) for e in np.eye(body.n_dof)], axis=-1)
        assert np.abs(dX - numeric).max() < JACOBIAN_TOL


def test_a_chunk_triangulates_as_its_frames_do(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref, noise_px=0.3, dropout=0.2, rng=2)
    points, n_views = triangulate_frames(rig, det.uv, det.colour)
    for t in range(0, 20, 7):
        p, n = triangulate_frame(rig, det.uv[:, t], det.colour)
        assert np.allclose(points[t], p, atol=1e-9, equal_nan=True)
        assert np.array_equal(n_views[t], n)


def test_chunked_tracking_equals_frame_by_frame(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref, noise_px=0.3, rng=1)
    chunked = TriangulationTracker(body, rig, det.colour).step_frames(det.uv)
    single = TriangulationTracker(body, rig, det.colour)
    steps = [single.step(det.uv[:, t]) for t in range(20)]
    assert np.allclose(chunked[0], [s[0] for s in steps], atol=1e-9)


def test_poor_warm_fit_is_refitted_from_every_heading(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:2], noise_px=0.0, rng=1)
    tracker = TriangulationTracker(body, rig, det.colour)
    tracker.step(det.uv[:, 0])
    yaw = body.dof_names.index("root_rz")
    tracker.pose = tracker.pose.copy()
    tracker.pose[yaw] += np.pi                   # a warm start facing the wrong way
    pose, rms, _ = tracker.step(det.uv[:, 1])
    assert tracker.refits == 1 and rms < 1e-3
    err = 1000 * np.linalg.norm(body.marker_positions(pose) - body.marker_positions(ref[1]),
                                axis=-1)
    assert err.max() < MPJPE_TOL_MM


@pytest.mark.parametrize("start, turns", [(np.pi - 0.2, 1.0), (0.2 - np.pi, -2.0)])
def test_baseline_tracks_turns_across_the_seam(world, start, turns):
    # a full turn and a double spin starting backwards: the warm fits cross the exp-map
    # seam at pi, which a box on root_rz turns into a wall
    body, rig, _ = world
    ref = turning_motion(body, 30, start_yaw=start, turns=turns, rng=1)
    det = synthetic_detections(body, rig, ref, noise_px=0.3, rng=1)
    tracker = TriangulationTracker(body, rig, det.colour)
    est, _, held = tracker.step_frames(det.uv)
    err = 1000 * np.linalg.norm(body.marker_positions(est) - body.marker_positions(ref),
                                axis=-1).mean(-1)
    assert not held.any() and err.max() < MPJPE_TOL_MM
    assert np.all(np.linalg.norm(est[:, body.root_rotation], axis=-1) <= np.pi + 1e-9)


@pytest.mark.parametrize("yaw_deg", [0.0, 100.0, 180.0, -150.0])
def test_first_frame_is_found_at_every_heading(world, yaw_deg):
    # the cold fit tries headings round the whole circle: a dancer facing backwards (or
    # across the exp-map seam at pi) starts as well as one facing forwards
    body, rig, _ = world
    ref = turning_motion(body, 1, start_yaw=np.radians(yaw_deg), turns=0.0, rng=4)
    colour = synthetic_detections(body, rig, ref).colour
    truth = body.marker_positions(ref[0])
    pose, rms = PoseFitter(body, colour).fit(truth)
    assert rms < 1e-3
    assert 1000 * np.abs(body.marker_positions(pose) - truth).max() < MPJPE_TOL_MM
