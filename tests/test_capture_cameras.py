import numpy as np
import pytest
from capture_world import ring_rig

from dancebench.capture.cameras import Camera, CameraGroup
from dancebench.errors import InputError

TRIANGULATION_TOL_M = 1e-9   # exact pixels: DLT is exact up to round-off
EPIPOLAR_TOL_PX = 1e-6


@pytest.fixture(scope="module")
def rig():
    return ring_rig(6)


@pytest.fixture(scope="module")
def points():
    return np.random.default_rng(0).uniform([-0.5, -0.5, 0.1], [0.5, 0.5, 1.8], (40, 3))


def test_project_batch_matches_project(rig, points):
    batch = rig.project_batch(np.stack([points, points + 0.1]))   # (2, C, N, 2)
    assert batch.shape == (2, 6, 40, 2)
    assert np.allclose(batch[0], rig.project(points))
    assert np.allclose(batch[1], rig.project(points + 0.1))


def test_project_batch_with_distortion_matches_project(points):
    cams = [Camera(c.name, c.size, c.matrix, c.rotation, c.translation, [0.05, -0.01, 0, 0, 0])
            for c in ring_rig(3)]
    rig = CameraGroup(cams)
    assert np.allclose(rig.project_batch(points[None])[0], rig.project(points))


def test_fundamental_matrices_satisfy_epipolar_constraint(rig, points):
    uv = rig.project(points)                       # (C, N, 2)
    lines = rig.epipolar_lines(uv)                 # (C, C, N, 3)
    for a in range(6):
        for b in range(6):
            if a == b:
                continue
            d = np.abs(np.einsum("ni,ni->n", lines[a, b, :, :2], uv[b]) + lines[a, b, :, 2])
            assert d.max() < EPIPOLAR_TOL_PX
    F = rig.fundamental_matrices()
    assert np.allclose(F[1, 0], F[0, 1].T)
    assert np.all(F[np.arange(6), np.arange(6)] == 0)


def test_triangulate_round_trip_and_missing_views(rig, points):
    uv = rig.project(points)
    assert np.abs(rig.triangulate(uv) - points).max() < TRIANGULATION_TOL_M
    uv[2:, :5] = np.nan                            # first 5 points seen by 2 cameras only
    uv[1:, 5] = np.nan                             # point 5 seen by one camera
    X = rig.triangulate(uv)
    assert np.abs(X[:5] - points[:5]).max() < TRIANGULATION_TOL_M
    assert np.all(np.isnan(X[5]))


def test_triangulate_with_distortion(points):
    cams = [Camera(c.name, c.size, c.matrix, c.rotation, c.translation, [0.05, -0.01, 0, 0, 0])
            for c in ring_rig(4)]
    rig = CameraGroup(cams)
    assert np.abs(rig.triangulate(rig.project(points)) - points).max() < 1e-5


def test_triangulate_bad_shape_is_named(rig):
    with pytest.raises(InputError, match=r"triangulate expects pixels of shape \(6, N, 2\)"):
        rig.triangulate(np.zeros((5, 3, 2)))
