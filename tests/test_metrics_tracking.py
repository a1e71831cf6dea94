import numpy as np
import pytest
from capture_world import default_body, smooth_motion

from dancebench.body import Body
from dancebench.errors import InputError
from dancebench.metrics import tracking
from dancebench.rotations import expmap_to_matrix, matrix_to_expmap
from synth_data.bodies import default_body_spec
from synth_data.humanoid import Humanoid
from synth_data.skeleton import Skeleton

TOL = 1e-9
#: MuJoCo and the system's FK agree to round-off on the same body.json (metres).
FK_AGREEMENT_M = 1e-9


@pytest.fixture(scope="module")
def body():
    return default_body()


@pytest.fixture(scope="module")
def ref(body):
    return smooth_motion(body, 10, rng=0)


@pytest.fixture(scope="module")
def markers(ref):
    """The world's marker positions of the reference motion (MuJoCo's sites)."""
    return Humanoid(Skeleton(default_body_spec())).positions(ref)[1]


def test_world_markers_agree_with_system_fk(body, ref, markers):
    assert np.abs(markers - body.marker_positions(ref)).max() < FK_AGREEMENT_M


def test_identical_poses_score_zero(body, ref, markers):
    s = tracking.evaluate(ref, ref, body, reference_markers=markers)
    assert s["mpjpe_mm"] < TOL and s["angle_error_deg"] < TOL
    assert s["frames_over_50mm"] == 0.0 and s["n_frames"] == 10


def test_translation_offset_known_answer(body, ref, markers):
    est = ref.copy()
    est[:, 0] += 0.010                           # 10 mm along x: every marker moves 10 mm
    s = tracking.evaluate(ref, est, body, reference_markers=markers)
    assert abs(s["mpjpe_mm"] - 10.0) < 1e-6
    assert abs(s["root_translation_mm"] - 10.0) < 1e-6
    assert s["angle_error_deg"] < TOL


def test_ball_joint_error_is_geodesic(body, ref):
    est = ref.copy()
    sl = next(sl for name, sl, _ in body.rotation_blocks() if name == "l_shoulder")
    extra = expmap_to_matrix(np.array([0.0, 0.0, np.radians(7.0)]))   # 7 deg about z
    est[:, sl] = matrix_to_expmap(expmap_to_matrix(ref[:, sl]) @ extra)
    errors = tracking.joint_angle_errors(ref, est, body)
    assert np.allclose(errors["l_shoulder"], 7.0, atol=1e-6)
    assert np.allclose(errors["r_shoulder"], 0.0, atol=TOL)
    groups = tracking.group_angle_errors(ref, est, body)
    n_upper = 4                                   # two shoulders, two elbows
    assert abs(groups["upper"] - 7.0 / n_upper) < 1e-6


def test_hinge_error_and_share_over(body, ref):
    est = ref.copy()
    knee = body.dof_names.index("l_knee")
    est[:, knee] += np.radians(3.0)
    assert np.allclose(tracking.joint_angle_errors(ref, est, body)["l_knee"], 3.0)
    assert tracking.share_over([10, 60, 70, 20]) == 0.5
    assert tracking.share_over([10, 60], threshold_mm=5) == 1.0


@pytest.mark.parametrize("est, message", [
    (np.zeros((9, 22)), "do not match the reference"),
    (np.full((10, 22), np.nan), "non-finite values \\(first at frame 0\\)"),
])
def test_bad_input_is_named(body, ref, markers, est, message):
    with pytest.raises(InputError, match=message):
        tracking.evaluate(ref, est, body, reference_markers=markers)


def test_misread_body_shows_in_the_marker_error(ref, markers):
    # the system reads one marker's offset 15 mm off: a perfect tracker still scores
    # 15 mm on that marker in every frame, so MPJPE = 15 mm / 15 markers = 1 mm
    spec = default_body_spec()
    offset = np.array(spec["markers"][0]["offset"], dtype=float)
    spec["markers"][0]["offset"] = (offset + [0.0, 0.015, 0.0]).tolist()
    misread = Body(spec, source="misread")
    s = tracking.evaluate(ref, ref, misread, reference_markers=markers)
    assert abs(s["mpjpe_mm"] - 1.0) < 1e-6 and s["angle_error_deg"] < TOL
    assert abs(s["mpjpe_max_mm"] - 1.0) < 1e-6


def test_reference_markers_are_validated(body, ref, markers):
    with pytest.raises(InputError, match=r"expected \(T, 15, 3\) for the 15 markers"):
        tracking.marker_errors(markers[:, :14], ref, body)
    with pytest.raises(InputError, match="for 9 frames of reference markers"):
        tracking.marker_errors(markers[:9], ref, body)
    bad = markers.copy()
    bad[4, 2, 0] = np.nan
    with pytest.raises(InputError, match="non-finite values \\(first at frame 4\\)"):
        tracking.marker_errors(bad, ref, body)


def test_degenerate_inputs(body):
    with pytest.raises(InputError, match="with T >= 1"):
        tracking.validate(np.zeros((0, 22)), np.zeros((0, 22)))
    with pytest.raises(InputError, match="no frames to score"):
        tracking.share_over([])
    with pytest.raises(InputError, match="two equal \\(T, M, 3\\) arrays"):
        tracking.mpjpe(np.zeros((2, 15, 3)), np.zeros((2, 14, 3)))


def _turned(body, angles, yaw):
    """``angles`` with the root turned about the vertical by ``yaw`` (rad, per frame)."""
    out = angles.copy()
    yaw = np.broadcast_to(yaw, len(angles))
    Rz = expmap_to_matrix(np.stack([0 * yaw, 0 * yaw, yaw], axis=-1))
    rot = body.root_rotation
    out[:, rot] = matrix_to_expmap(Rz @ expmap_to_matrix(angles[:, rot]))
    return out


def test_a_2pi_wrap_is_no_error(body, ref, markers):
    # the same rotations written with |v| - 2 pi: no angle and no yaw error
    est = ref.copy()
    v = est[:, body.root_rotation]
    theta = np.linalg.norm(v, axis=-1, keepdims=True)
    est[:, body.root_rotation] = v / theta * (theta - 2 * np.pi)
    s = tracking.evaluate(ref, est, body, reference_markers=markers, fps=30.0)
    assert s["angle_error_deg_torso"] < 1e-6 and s["root_yaw_error_max_deg"] < 1e-6
    assert s["mpjpe_mm"] < 1e-6


def test_yaw_error_known_answer_across_the_seam(body):
    ref = _turned(body, np.tile(body.rest_pose(), (4, 1)), np.radians([170, 178, -178, -170]))
    est = _turned(body, ref, np.radians(12.0))
    assert np.allclose(tracking.root_yaw_errors(ref, est, body), 12.0, atol=1e-6)
    assert np.allclose(tracking.root_yaw_errors(ref, _turned(body, ref, np.pi), body), 180.0)


def test_turns_lost_runs_and_recovery(body):
    fps, T = 10.0, 40
    yaw = np.zeros(T)
    yaw[10:15] = np.linspace(0, 2 * np.pi, 6)[1:]        # a full turn in half a second
    yaw[15:] = 2 * np.pi
    yaw[30:32] = 2 * np.pi + np.radians([40, 80])          # 80 deg: below a turn
    ref = _turned(body, np.tile(body.rest_pose(), (T, 1)), yaw)
    assert tracking.turns(ref, body, fps) == [(9, 15)]
    err = np.zeros(T)
    err[12:19] = 80.0                                      # lost from mid-turn to frame 18
    err[25] = 60.0
    assert tracking.lost_runs(err) == [(12, 19), (25, 26)]
    assert np.allclose(tracking.recovery_times(err, [(9, 15)], fps), 0.4)
    assert np.allclose(tracking.recovery_times(np.full(T, 99.0), [(9, 15)], fps), 2.5)
    s = tracking.spin_scores(ref, ref, body, err, fps)
    assert s["n_turns"] == 1 and s["lost_run_max_s"] == 0.7
    assert s["turn_recovery_max_s"] == pytest.approx(0.4)
    still = tracking.spin_scores(ref[:8], ref[:8], body, err[:8], fps)
    assert still["n_turns"] == 0 and np.isnan(still["turn_recovery_max_s"])
    with pytest.raises(InputError, match="frame rate 0"):
        tracking.turns(ref, body, 0)
