import numpy as np
import pytest
from capture_world import (
    default_body,
    ring_rig,
    smooth_motion,
    synthetic_detections,
    turning_motion,
)

from dancebench.capture.apf import (
    AnnealedParticleFilter,
    APFSettings,
    _anneal_weights,
    body_partitions,
)
from dancebench.errors import InputError

# Synthetic detections with 0.5 px noise: the APF stays within a few mm; these bounds
# leave room for seed-to-seed variation but fail on lost tracks (tens of mm).
MPJPE_6CAM_MM = 8.0
MPJPE_DEGRADED_MM = 15.0
T = 30


@pytest.fixture(scope="module")
def world():
    body = default_body()
    return body, ring_rig(6), smooth_motion(body, T, rng=1)


def _mpjpe(body, est, ref):
    return 1000 * np.linalg.norm(body.marker_positions(est) - body.marker_positions(ref),
                                 axis=-1).mean()


def _track(body, rig, det, seed=0, **settings):
    apf = AnnealedParticleFilter(body, rig, det.candidates(), APFSettings(**settings), rng=seed)
    return apf.track(det)


def test_partitions_of_default_body(world):
    body = world[0]
    (root_dofs, root_markers), limbs = body_partitions(body)
    names = [m.name for m in body.markers]
    assert list(root_dofs) == list(range(6))
    assert sorted(names[i] for i in root_markers) == sorted(
        ["pelvis", "neck", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip"])
    assert [len(d) for d, _ in limbs] == [4, 4, 4, 4]
    assert sorted(names[i] for i in limbs[0][1]) == ["l_elbow", "l_wrist"]


def test_survival_rate_bisection_hits_target():
    log_l = np.random.default_rng(0).normal(size=(400, 3)) * [1.0, 10.0, 100.0]
    for survival in (0.3, 0.5, 0.8):
        w = _anneal_weights(log_l, survival)
        alpha = 1.0 / (len(w) * np.sum(w**2, axis=0))
        assert np.allclose(alpha, survival, atol=0.01)
        assert np.allclose(w.sum(0), 1.0)


def test_tracks_six_cameras_and_is_deterministic(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref, noise_px=0.5, rng=2)
    a, log_l, held = _track(body, rig, det, seed=5)
    assert _mpjpe(body, a, ref) < MPJPE_6CAM_MM
    assert not held.any() and np.all(np.isfinite(log_l))
    b, _, _ = _track(body, rig, det, seed=5)
    c, _, _ = _track(body, rig, det, seed=6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("cams, dropout", [((0, 1, 3, 4), 0.0), ((0, 2), 0.0),
                                           ((0, 1, 2, 3, 4, 5), 0.3)])
def test_robust_to_fewer_cameras_and_dropout(world, cams, dropout):
    body, rig, ref = world
    rig = rig.subset([rig.names[i] for i in cams])
    det = synthetic_detections(body, rig, ref, noise_px=0.5, dropout=dropout, rng=3)
    a, _, _ = _track(body, rig, det)
    assert _mpjpe(body, a, ref) < MPJPE_DEGRADED_MM


def test_partitioning_beats_joint_annealing_at_equal_budget(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:10], noise_px=0.5, rng=2)
    joint, _, _ = _track(body, rig, det, partitioned=False, n_particles=400)
    parts, _, _ = _track(body, rig, det, partitioned=True, n_particles=200)
    assert _mpjpe(body, parts, ref[:10]) < 0.5 * _mpjpe(body, joint, ref[:10])
    assert np.all(body.within_limits(joint))


def test_map_estimate(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:10], noise_px=0.5, rng=2)
    a, _, _ = _track(body, rig, det, estimate="map")
    assert _mpjpe(body, a, ref[:10]) < MPJPE_DEGRADED_MM


def test_frame_without_markers_holds_the_pose(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:12], noise_px=0.5, rng=2)
    det.uv[:, 6] = np.nan
    a, log_l, held = _track(body, rig, det)
    assert held.tolist() == [t == 6 for t in range(12)]
    assert np.isnan(log_l[6])
    assert _mpjpe(body, a, ref[:12]) < MPJPE_DEGRADED_MM


def test_first_frames_without_markers_start_at_rest(world):
    body, rig, ref = world
    det = synthetic_detections(body, rig, ref[:6], noise_px=0.5, rng=2)
    det.uv[:, :2] = np.nan
    a, _, held = _track(body, rig, det)
    assert held.tolist() == [True, True, False, False, False, False]
    assert np.allclose(a[0], body.rest_pose())
    assert _mpjpe(body, a[2:], ref[2:6]) < MPJPE_DEGRADED_MM


@pytest.mark.parametrize("kwargs, message", [
    ({"estimate": "median"}, "estimate 'median' not one of"),
    ({"survival": 1.0}, "survival rate 1.0 must lie in"),
    ({"n_layers": 0}, "need n_particles >= 2 and n_layers >= 1"),
])
def test_bad_settings_are_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        APFSettings(**kwargs)


@pytest.mark.parametrize("focal_px", [1400.0, 2000.0])
def test_cameras_that_see_part_of_the_dancer(world, focal_px):
    # two of four cameras zoom onto the chest: a quarter to a third of the markers fall
    # outside their images (never detected there) and the rest must carry the pose
    import dataclasses

    from dancebench.capture.cameras import CameraGroup

    body, _, ref = world
    wide = ring_rig(4, radius_m=3.5, focal_px=400.0)
    zoom = ring_rig(4, radius_m=3.0, focal_px=focal_px, target=(0.0, 0.0, 1.2))
    rig = CameraGroup([dataclasses.replace(c, name=f"c{i}") for i, c in
                       enumerate([wide[0], zoom[1], wide[2], zoom[3]])])
    det = synthetic_detections(body, rig, ref, noise_px=0.5, rng=3)
    seen = np.isfinite(det.uv[..., 0]).mean(axis=(1, 2))
    assert np.all(seen[[1, 3]] < 0.8) and np.all(seen[[0, 2]] == 1.0)
    a, _, held = _track(body, rig, det)
    assert _mpjpe(body, a, ref) < MPJPE_DEGRADED_MM and not held.any()


@pytest.mark.parametrize("start, turns", [(np.pi - 0.2, 1.0), (0.2 - np.pi, -1.0)])
def test_tracks_a_full_turn_that_starts_backwards(world, start, turns):
    # the heading starts near pi and crosses the exp-map seam at pi twice per turn; a
    # tracker with a box on root_rz sticks at the wall there (hundreds of mm)
    body, rig, _ = world
    ref = turning_motion(body, T, start_yaw=start, turns=turns, rng=1)
    det = synthetic_detections(body, rig, ref, noise_px=0.5, rng=2)
    a, _, held = _track(body, rig, det, seed=5)
    err = 1000 * np.linalg.norm(body.marker_positions(a) - body.marker_positions(ref),
                                axis=-1).mean(-1)
    assert not held.any()
    assert err.max() < 50.0 and err.mean() < MPJPE_DEGRADED_MM
    assert np.all(np.linalg.norm(a[:, body.root_rotation], axis=-1) <= np.pi + 1e-9)
