import numpy as np
import pytest
from bvh_fixtures import N_CHANNELS, REALDATA, channel, make_bvh, rest_frames

from synth_data.bodies import default_body_spec
from synth_data.bvh import load_bvh, parse_bvh, resample
from synth_data.errors import InputError
from synth_data.humanoid import Humanoid
from synth_data.joint_maps import BUILTIN_MAPS
from synth_data.retarget import body_frame, retarget
from synth_data.skeleton import Skeleton

REAL_CLIPS = ["cmu_60_01_salsa_lead_scaled.bvh", "cmu_61_01_salsa_follow_scaled.bvh"]
#: Retargeted limb directions match the clip's to this median angle (degrees); hinge
#: limbs cannot follow forearm twist and limits clip a few extreme frames.
DIRECTION_TOL_DEG = 2.0
ANGLE_TOL = 1e-6

@pytest.fixture(scope="module")
def body():
    return Skeleton(default_body_spec())


def test_parse_reads_hierarchy_channels_and_motion():
    clip = parse_bvh(make_bvh(rest_frames(4)), source="tiny.bvh")
    assert clip.joints[:4] == ["hip", "neck", "head", "lShldr"]
    assert clip.motion.shape == (4, N_CHANNELS)
    assert clip.fps == pytest.approx(120.0, rel=1e-4)
    pos, _ = clip.world()
    np.testing.assert_allclose(pos[0, clip.index("lHand")], [0.15, 0.65 + 0.35 - 0.39, 0.0])


def test_rest_pose_retargets_to_the_rest_body_and_a_bent_elbow_to_its_angle(body):
    frames = rest_frames(2)
    frames[1, channel("lForeArm", "X")] = -90.0  # forearm swings forward (+z)
    angles = retarget(parse_bvh(make_bvh(frames)), body).angles
    names = body.dof_names
    rotations = [i for i, n in enumerate(names) if not n.startswith("root_t")]
    np.testing.assert_allclose(angles[0, rotations], 0.0, atol=ANGLE_TOL)
    assert angles[1, names.index("l_elbow")] == pytest.approx(np.pi / 2, abs=ANGLE_TOL)
    shoulder = [names.index(f"l_shoulder_r{a}") for a in "xyz"]
    np.testing.assert_allclose(angles[1, shoulder], 0.0, atol=ANGLE_TOL)


def test_root_translation_is_scaled_by_leg_length_and_centred(body):
    frames = rest_frames(3)
    frames[:, 2] = [0.0, 0.1, 0.2]  # walking forward along +z
    angles = retarget(parse_bvh(make_bvh(frames)), body).angles
    scale = (0.43 + 0.42) / (0.29 + 0.30)
    np.testing.assert_allclose(angles[:, 0], scale * np.array([-0.1, 0.0, 0.1]), atol=1e-12)
    np.testing.assert_allclose(angles[:, 2], scale * 0.65, atol=1e-12)


def test_resample_slerps_rotations_and_interpolates_positions():
    frames = rest_frames(5)
    frames[:, channel("lShldr", "Z")] = np.linspace(0.0, 80.0, 5)
    frames[:, 0] = np.linspace(0.0, 0.4, 5)
    clip = resample(parse_bvh(make_bvh(frames, fps=125.0)), 250.0)  # exact frame times
    assert clip.n_frames == 9 and clip.fps == 250.0
    np.testing.assert_allclose(clip.motion[:, channel("lShldr", "Z")], np.linspace(0, 80, 9),
                               atol=1e-6)
    np.testing.assert_allclose(clip.motion[:, 0], np.linspace(0, 0.4, 9), atol=1e-6)


def test_truncated_files_are_rejected():
    text = make_bvh(rest_frames(3))
    with pytest.raises(InputError, match=r"x.bvh: file is truncated: the header declares 3 "
                                         r"frames but only 2"):
        parse_bvh(text.rsplit("\n", 2)[0], source="x.bvh")
    with pytest.raises(InputError, match="truncated inside the HIERARCHY"):
        parse_bvh(text[:200], source="x.bvh")


def test_channel_count_mismatch_is_rejected_with_the_line():
    lines = make_bvh(rest_frames(3)).splitlines()
    lines[-1] = lines[-1].rsplit(" ", 1)[0]
    with pytest.raises(InputError, match=rf"channel count mismatch: frame 2 has "
                                         rf"{N_CHANNELS - 1} values but the HIERARCHY declares "
                                         rf"{N_CHANNELS} channels \(line {len(lines)}\)"):
        parse_bvh("\n".join(lines), source="x.bvh")


def test_missing_mapped_joint_is_named(body):
    clip = parse_bvh(make_bvh(rest_frames(2), rename={"lShldr": "lUpperArm"}), source="x.bvh")
    with pytest.raises(InputError, match="x.bvh: joint map 'cmu' names joints the file lacks: "
                                         "l_shoulder = 'lShldr'; joints in the file: hip, "):
        retarget(clip, body)


def test_malformed_and_missing_files_are_rejected(tmp_path):
    with pytest.raises(InputError, match="does not start with HIERARCHY"):
        parse_bvh("MOTION\n", source="x.bvh")
    bad = make_bvh(rest_frames(2)).replace("OFFSET 0 -0.21 0", "OFFSET 0 oops 0", 1)
    with pytest.raises(InputError, match="expected a number, got 'oops'"):
        parse_bvh(bad, source="x.bvh")
    with pytest.raises(InputError, match="BVH file not found"):
        load_bvh(tmp_path / "none.bvh")


@pytest.mark.parametrize("name", REAL_CLIPS)
def test_real_cmu_salsa_clips_retarget_onto_the_body(body, name):
    path = REALDATA / name
    if not path.exists():
        pytest.skip(f"{path} not present")
    clip = resample(load_bvh(path), 30.0)
    assert clip.n_frames == 561
    fit = retarget(clip, body)
    angles = fit.angles
    assert fit.skeleton == "cmu" and fit.units == "m" and fit.median_error_deg < 0.5
    assert np.all((angles >= body.lower) & (angles <= body.upper))
    pos = body_frame(clip, BUILTIN_MAPS["cmu"].resolve(clip))[2]
    fk = Humanoid(body).positions(angles)[0]
    for a, b, ca, cb in [("l_shoulder", "l_elbow", "lShldr", "lForeArm"),
                         ("r_elbow", "r_wrist", "rForeArm", "rHand"),
                         ("l_hip", "l_knee", "lThigh", "lShin"),
                         ("r_knee", "r_ankle", "rShin", "rFoot")]:
        d1 = fk[:, body.joint_index(b)] - fk[:, body.joint_index(a)]
        d2 = pos[:, clip.index(cb)] - pos[:, clip.index(ca)]
        cos = np.sum(d1 * d2, -1) / np.linalg.norm(d1, axis=-1) / np.linalg.norm(d2, axis=-1)
        assert np.median(np.degrees(np.arccos(np.clip(cos, -1, 1)))) < DIRECTION_TOL_DEG


@pytest.mark.parametrize(("old", "new", "message"), [
    ("Frames: 2", "Frames: 0", r"Frames 0: the clip has no motion; expected at least 1 frame"),
    ("Frame Time: 0.008333", "Frame Time: 0", r"Frame Time 0.0: expected the seconds per frame, "
                                              r"> 0 \(0.008333 for 120 fps\) \(line"),
    ("OFFSET 0 -0.21 0", "OFFSET 0 nan 0", "expected a finite number, got 'nan'"),
    ("Frames: 2", "Frame: 2", "expected 'Frames: F' and 'Frame Time: dt'"),
    ("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation", "unknown channel 'Wrotation'"),
    ("JOINT lShldr", "BONE lShldr", "unexpected token 'BONE'"),
    ("End Site", "End Site\n}\n}\n}\n}\n}\n}", "malformed End Site"),
    ("MOTION", "}\nMOTION", "unbalanced '}'"),
])
def test_malformed_hierarchies_are_rejected_with_the_problem(old, new, message):
    text = make_bvh(rest_frames(2)).replace(old, new, 1)
    with pytest.raises(InputError, match=message):
        parse_bvh(text, source="x.bvh")


def test_motion_before_the_hierarchy_closes_and_bad_fps_are_rejected(tmp_path):
    lines = make_bvh(rest_frames(2)).splitlines()
    cut = lines.index("MOTION")
    with pytest.raises(InputError, match="MOTION before the HIERARCHY is closed"):
        parse_bvh("\n".join(lines[:cut - 1] + lines[cut:]), source="x.bvh")
    with pytest.raises(InputError, match="resampling fps must be > 0, got 0"):
        resample(parse_bvh(make_bvh(rest_frames(2))), 0)
    binary = tmp_path / "x.bvh"
    binary.write_bytes(b"\xff\xfe\x00HIERARCHY")
    with pytest.raises(InputError, match="not a text BVH file"):
        load_bvh(binary)
