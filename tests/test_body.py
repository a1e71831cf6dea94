import numpy as np
import pytest

from dancebench.body import Body
from dancebench.errors import InputError
from dancebench.rotations import expmap_to_matrix, matrix_to_expmap
from synth_data.bodies import default_body_spec


@pytest.fixture(scope="module")
def body():
    return Body(default_body_spec(), source="default")


def test_default_body_layout(body):
    assert body.n_dof == 22
    assert len(body.markers) == 15
    assert [len(body.group_indices(g)) for g in ("torso", "upper", "lower")] == [6, 8, 8]
    head = body.fk(body.rest_pose())[body.joint_index("head")]
    assert 1.55 < head[2] < 1.75  # head centre of a 1.75 m subject


def test_expmap_round_trip():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(500, 3))
    v *= (rng.uniform(0, 3.1, 500) / np.linalg.norm(v, axis=1))[:, None]
    R = expmap_to_matrix(v)
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-12)
    assert np.allclose(matrix_to_expmap(R), v, atol=1e-9)


def test_fk_vectorised_matches_loop(body):
    poses = body.random_poses(20, rng=1)
    batch = body.marker_positions(poses)
    single = np.stack([body.marker_positions(p) for p in poses])
    assert batch.shape == (20, 15, 3)
    assert np.allclose(batch, single)


def test_bad_dof_count_is_named(body):
    spec = default_body_spec()
    spec["dofs"] = spec["dofs"][:-1]
    with pytest.raises(InputError, match="21 DoF listed but the joint kinds need 22"):
        Body(spec, source="bad.json")
    with pytest.raises(InputError, match="do not match the 22 DoF"):
        body.fk(np.zeros(21))
