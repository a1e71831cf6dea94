import mujoco
import numpy as np
import pytest

from dancebench.body import Body
from dancebench.rotations import expmap_to_matrix
from synth_data.bodies import default_body_spec
from synth_data.errors import InputError
from synth_data.humanoid import MARKER_GAP_M, Humanoid, build_mjcf, expmap_to_quat
from synth_data.motion import random_motion
from synth_data.skeleton import Skeleton

#: MuJoCo and the NumPy exp-map FK are two exact implementations; they differ by rounding.
FK_AGREEMENT_M = 1e-9


@pytest.fixture(scope="module")
def body():
    return Skeleton(default_body_spec(), source="default")


def within_limits(body, angles):
    return np.all((angles >= body.lower) & (angles <= body.upper))


def random_poses(body, n, rng):
    return np.random.default_rng(rng).uniform(body.lower, body.upper, size=(n, body.n_dof))


@pytest.fixture(scope="module")
def humanoid(body):
    return Humanoid(body)


def test_mujoco_agrees_with_the_systems_numpy_fk_on_1000_poses(body, humanoid):
    # The world's truth (MuJoCo) and the system's exp-map FK read the same body.json apart.
    system = Body(body.to_dict(), source="default")
    poses = random_poses(body, 1000, 7)
    joints, markers, geom_poses = humanoid.kinematics(poses)
    assert joints.shape == (1000, len(body.joint_names), 3)
    assert markers.shape == (1000, 15, 3)
    assert geom_poses.shape == (1000, humanoid.model.ngeom, 4, 4)
    assert np.abs(joints - system.fk(poses)).max() < FK_AGREEMENT_M
    assert np.abs(markers - system.marker_positions(poses)).max() < FK_AGREEMENT_M
    j2, m2 = humanoid.positions(poses[:50])
    assert np.array_equal(j2, joints[:50]) and np.array_equal(m2, markers[:50])


def test_mujoco_agrees_with_the_systems_fk_on_a_rescaled_body():
    spec = default_body_spec()
    for j in spec["joints"][1:]:
        j["offset"] = [1.13 * x for x in j["offset"]]
    world, system = Skeleton(spec), Body(spec)
    poses = random_poses(world, 200, 11)
    joints, markers = Humanoid(world).positions(poses)
    assert np.abs(joints - system.fk(poses)).max() < FK_AGREEMENT_M
    assert np.abs(markers - system.marker_positions(poses)).max() < FK_AGREEMENT_M


def test_marker_geoms_sit_on_the_sites(body, humanoid):
    poses = random_poses(body, 20, 3)
    _, markers, geom_poses = humanoid.kinematics(poses)
    for k, m in enumerate(body.markers):
        g = humanoid.geom_names.index(f"marker_{m.name}")
        assert np.abs(geom_poses[:, g, :3, 3] - markers[:, k]).max() < FK_AGREEMENT_M


def test_expmap_to_quat_known_answers():
    q = expmap_to_quat([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi], [np.pi / 2, 0.0, 0.0]])
    s = np.sqrt(0.5)
    assert np.allclose(q, [[1, 0, 0, 0], [0, 0, 0, 1], [s, s, 0, 0]], atol=1e-15)
    v = np.random.default_rng(0).normal(size=(50, 3))
    for vi, qi in zip(v, expmap_to_quat(v), strict=True):
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, qi)
        assert np.allclose(R.reshape(3, 3), expmap_to_matrix(vi), atol=1e-12)


def test_mjcf_has_limits_and_no_collisions(body, humanoid):
    m = humanoid.model
    assert "l_elbow" in build_mjcf(body)
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "l_knee")
    assert np.allclose(m.jnt_range[jid], [0.0, 2.3])
    assert not m.geom_contype.any() and not m.geom_conaffinity.any()
    assert m.nq == 7 + 4 * 4 + 4  # free root, 4 ball joints, 4 hinges


def test_limb_capsules_leave_every_marker_ball_free(body, humanoid):
    """At rest no capsule touches a marker ball: markers are hidden only by other limbs."""
    r = body.spec["marker_radius_m"]
    _, markers, geom_poses = humanoid.kinematics(body.rest_pose()[None])
    n_limbs = 0
    for g, name in enumerate(humanoid.geom_names):
        if not name.startswith("limb_"):
            continue
        n_limbs += 1
        radius, half = humanoid.model.geom_size[g][:2]
        axis, centre = geom_poses[0, g, :3, 2], geom_poses[0, g, :3, 3]
        s = np.clip((markers[0] - centre) @ axis, -half, half)
        clearance = np.linalg.norm(markers[0] - centre - s[:, None] * axis, axis=1) - radius - r
        assert clearance.min() >= MARKER_GAP_M - 1e-9, name
    assert n_limbs == 9  # torso, upper arms, forearms, thighs, shins


def test_bad_angles_shape(humanoid):
    with pytest.raises(InputError, match=r"angles of shape \(5, 21\): expected \(T, 22\)"):
        humanoid.qpos(np.zeros((5, 21)))


def test_random_motion_smooth_within_limits_and_seeded(body):
    a = random_motion(body, 300, fps=30.0, rng=1)
    assert a.shape == (300, 22)
    assert within_limits(body, a)
    # knots 1 s apart over half of each range: steps per frame stay far below 0.2 rad
    assert np.abs(np.diff(a, axis=0)).max() < 0.2
    assert np.abs(np.diff(a, n=2, axis=0)).max() < 0.02  # C1 curve: no kinks
    assert np.array_equal(a, random_motion(body, 300, fps=30.0, rng=1))
    assert not np.allclose(a, random_motion(body, 300, fps=30.0, rng=2))
    with pytest.raises(InputError, match="0 < amplitude <= 1"):
        random_motion(body, 10, fps=30.0, rng=0, amplitude=1.5)
