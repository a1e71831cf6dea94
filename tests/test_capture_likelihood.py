import numpy as np
import pytest
from capture_world import default_body, ring_rig, smooth_motion, synthetic_detections

from dancebench.capture.likelihood import FrameLikelihood, LikelihoodSettings, associate
from dancebench.errors import InputError

KERNEL_TOL = 1e-9   # compiled and NumPy paths compute the same sums


@pytest.fixture(scope="module")
def world():
    body, rig = default_body(), ring_rig(6)
    angles = smooth_motion(body, 5, rng=3)
    det = synthetic_detections(body, rig, angles, noise_px=0.2, dropout=0.2, rng=4)
    return body, rig, angles, det


@pytest.mark.parametrize("variant", ["combined", "reprojection", "epipolar"])
def test_compiled_kernel_matches_numpy(world, variant):
    body, rig, angles, det = world
    lik = FrameLikelihood(rig, det.uv[:, 0], det.candidates(), LikelihoodSettings(variant))
    poses = angles[0] + np.random.default_rng(0).normal(0, 0.05, (30, 22))
    markers = np.arange(3, 15)
    fast = lik.pose_costs(body, poses, markers)
    slow = lik.marker_costs(rig.project_batch(body.marker_positions(poses))[:, :, markers],
                            markers)
    assert fast.shape == (30, 12)
    assert np.abs(fast - slow).max() < KERNEL_TOL * max(1.0, slow.max())


def test_truth_scores_best_and_truncation_bounds_cost(world):
    body, rig, angles, det = world
    s = LikelihoodSettings()
    lik = FrameLikelihood(rig, det.uv[:, 1], det.candidates(), s)
    poses = angles[1] + np.random.default_rng(1).normal(0, 0.03, (50, 22))
    ll = lik.log_likelihood(body, np.vstack([angles[1], poses]))
    assert np.argmax(ll) == 0
    # every marker's cost is bounded by its truncation in every camera and camera pair
    far = angles[1].copy()
    far[:3] += 5.0
    bound = 6 * s.truncation_reprojection_px**2 / s.sigma_reprojection_px**2 + \
        36 * s.epipolar_weight * s.truncation_epipolar_px**2 / s.sigma_epipolar_px**2
    assert np.all(lik.pose_costs(body, far[None]) <= bound + 1e-9)


def test_associate_assigns_sides_by_prediction():
    candidates = np.array([[0, 1], [0, 1], [2, 2]])
    uv = np.array([[[10.0, 0.0], [50.0, 0.0], [5.0, 5.0]]])   # 1 camera, 3 slots
    reference = np.array([[[49.0, 0.0], [11.0, 0.0], [5.0, 5.0]]])
    out = associate(uv[:, candidates], candidates, reference, gate_px=20.0)
    assert out.shape == (1, 3, 1, 2)
    assert np.allclose(out[0, 0, 0], [50.0, 0.0]) and np.allclose(out[0, 1, 0], [10.0, 0.0])
    uv[0, 1] = np.nan                                          # only one blob of the pair
    out = associate(uv[:, candidates], candidates, reference, gate_px=20.0)
    assert np.all(np.isnan(out[0, 0, 0])) and np.allclose(out[0, 1, 0], [10.0, 0.0])


def test_unknown_variant_and_bad_frame_are_named(world):
    body, rig, _, det = world
    with pytest.raises(InputError, match="likelihood variant 'robust' not one of"):
        LikelihoodSettings(variant="robust")
    with pytest.raises(InputError, match=r"expected \(6, S, 2\)"):
        FrameLikelihood(rig, det.uv[:3, 0], det.candidates(), LikelihoodSettings())
