import warnings

import numpy as np
import pytest
from bvh_fixtures import REALDATA, TINY_NAMES, channel, convert, make_bvh, rest_frames
from scipy.spatial.transform import Rotation

from synth_data.bodies import default_body_spec
from synth_data.bvh import load_bvh, parse_bvh, resample
from synth_data.errors import InputError, RetargetError
from synth_data.humanoid import Humanoid
from synth_data.joint_maps import (
    BUILTIN_MAPS,
    MAPPED_JOINTS,
    JointMap,
    choose_joint_map,
    load_joint_map,
)
from synth_data.retarget import BONES, detect_units, retarget
from synth_data.skeleton import Skeleton

#: The same motion under other joint frames retargets to the same root rotation and
#: limb directions up to this (degrees): only a nearly straight limb's twist reads the
#: joint's own frames (the straight-limb fallback), and that moves a bone by < 1.5 deg.
SAME_MOTION_DEG = 1.5
#: ... and the median over frames and bones stays below this (degrees).
SAME_MOTION_MEDIAN_DEG = 0.05

#: CMU name -> Mixamo and Bandai-Namco names, for the joints the maps read and the rest.
_SIDES = {"Collar": ("{s}Shoulder", "Shoulder_{c}"), "Shldr": ("{s}Arm", "UpperArm_{c}"),
          "ForeArm": ("{s}ForeArm", "LowerArm_{c}"), "Hand": ("{s}Hand", "Hand_{c}"),
          "Thigh": ("{s}UpLeg", "UpperLeg_{c}"), "Shin": ("{s}Leg", "LowerLeg_{c}"),
          "Foot": ("{s}Foot", "Foot_{c}"), "Buttock": ("{s}HipJoint", "Hip_{c}")}
MIXAMO = {"hip": "mixamorig:Hips", "abdomen": "mixamorig:Spine", "chest": "mixamorig:Spine1",
          "neck": "mixamorig:Neck", "head": "mixamorig:Head",
          **{f"{s[0].lower()}{k}": "mixamorig:" + m.format(s=s)
             for k, (m, _) in _SIDES.items() for s in ("Left", "Right")}}
BANDAI = {"hip": "Hips", "abdomen": "Spine", "chest": "Chest", "neck": "Neck", "head": "Head",
          **{f"{c.lower()}{k}": b.format(c=c) for k, (_, b) in _SIDES.items() for c in "LR"}}


@pytest.fixture(scope="module")
def body():
    return Skeleton(default_body_spec())


def dancing_frames(n=12, seed=0):
    """The tiny skeleton turning, stepping and swinging bent limbs."""
    rng = np.random.default_rng(seed)
    frames = rest_frames(n)
    frames[:, 0] = np.linspace(0.0, 0.3, n)
    frames[:, 5] = np.linspace(-150.0, 160.0, n)  # root yaw: the hip's Yrotation
    for joint, axis, lo, hi in [("lShldr", "Z", 20, 70), ("rShldr", "X", -60, 30),
                                ("lForeArm", "X", -80, -30), ("rForeArm", "X", -70, -20),
                                ("lThigh", "X", -40, 10), ("rThigh", "Z", -20, 5),
                                ("lShin", "X", 15, 60), ("rShin", "X", 10, 50)]:
        frames[:, channel(joint, axis)] = rng.uniform(lo, hi, n)
    return frames


def random_frames(names, seed):
    rng = np.random.default_rng(seed)
    return {n: Rotation.random(random_state=rng).as_matrix() for n in names}


def directions(body, angles):
    fk = Humanoid(body).positions(angles)[0]
    return np.stack([fk[:, body.joint_index(b)] - fk[:, body.joint_index(a)]
                     for a, b in BONES.values()], axis=1)


def assert_same_motion(body, fit, ref):
    u, v = directions(body, fit.angles), directions(body, ref.angles)
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    bone = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    root = (Rotation.from_rotvec(fit.angles[:, 3:6]).inv()
            * Rotation.from_rotvec(ref.angles[:, 3:6])).magnitude()
    assert bone.max() < SAME_MOTION_DEG and np.median(bone) < SAME_MOTION_MEDIAN_DEG
    assert np.degrees(root.max()) < SAME_MOTION_DEG
    np.testing.assert_allclose(fit.angles[:, :3], ref.angles[:, :3], atol=1e-6)


@pytest.mark.parametrize(("rename", "scale", "units", "skeleton", "style"), [
    ({"hip": "mixamorig:Hips", "neck": "mixamorig:Neck", "head": "mixamorig:Head",
      "lShldr": "mixamorig:LeftArm", "lForeArm": "mixamorig:LeftForeArm",
      "lHand": "mixamorig:LeftHand", "rShldr": "mixamorig:RightArm",
      "rForeArm": "mixamorig:RightForeArm", "rHand": "mixamorig:RightHand",
      "lThigh": "mixamorig:LeftUpLeg", "lShin": "mixamorig:LeftLeg",
      "lFoot": "mixamorig:LeftFoot", "rThigh": "mixamorig:RightUpLeg",
      "rShin": "mixamorig:RightLeg", "rFoot": "mixamorig:RightFoot"}, 100.0, "cm", "mixamo",
     {}),
    ({"hip": "Hips", "neck": "Neck", "head": "Head", "lShldr": "UpperArm_L",
      "lForeArm": "LowerArm_L", "lHand": "Hand_L", "rShldr": "UpperArm_R",
      "rForeArm": "LowerArm_R", "rHand": "Hand_R", "lThigh": "UpperLeg_L",
      "lShin": "LowerLeg_L", "lFoot": "Foot_L", "rThigh": "UpperLeg_R", "rShin": "LowerLeg_R",
      "rFoot": "Foot_R"}, 1 / 0.0254, "in", "bandai",
     {"positions_everywhere": True, "dummy_root": "joint_Root", "order": "ZXY"}),
    ({"hip": "Hips", "neck": "Neck", "head": "Head", "lShldr": "LeftArm",
      "lForeArm": "LeftForeArm", "lHand": "LeftHand", "rShldr": "RightArm",
      "rForeArm": "RightForeArm", "rHand": "RightHand", "lThigh": "LeftUpLeg",
      "lShin": "LeftLeg", "lFoot": "LeftFoot", "rThigh": "RightUpLeg", "rShin": "RightLeg",
      "rFoot": "RightFoot"}, 1000.0, "mm", "mixamo", {"order": "YXZ"}),
    ({"hip": "Hips"}, 1.0, "m", "cmu-z-up",  # z up, facing -y: world axes turned
     {"world": Rotation.from_euler("x", 90, degrees=True).as_matrix()}),
])
def test_other_skeletons_retarget_like_the_cmu_clip(body, rename, scale, units, skeleton, style):
    cmu = parse_bvh(make_bvh(dancing_frames()), source="tiny.bvh")
    ref = retarget(cmu, body)
    assert ref.units == "m"
    text = convert(cmu, rename=rename, scale=scale, frames=random_frames(TINY_NAMES, 1),
                   **style)
    other = parse_bvh(text, source="other.bvh")
    joint_map = (JointMap("cmu-z-up", {**BUILTIN_MAPS["cmu"].joints, "pelvis": "Hips"})
                 if skeleton == "cmu-z-up" else choose_joint_map(other))
    fit = retarget(other, body, joint_map=joint_map)
    assert (fit.skeleton, fit.units) == (skeleton, units)
    assert fit.height_m == pytest.approx(ref.height_m, rel=1e-6)
    assert_same_motion(body, fit, ref)


@pytest.mark.parametrize(("rename", "skeleton"), [(MIXAMO, "mixamo"), (BANDAI, "bandai")])
def test_real_clip_under_other_conventions_retargets_like_the_cmu_clip(body, rename, skeleton):
    path = REALDATA / "cmu_60_01_salsa_lead_scaled.bvh"
    if not path.exists():
        pytest.skip(f"{path} not present")
    clip = load_bvh(path)
    clip = type(clip)(**{**clip.__dict__, "motion": clip.motion[:480]})  # 4 s
    ref = retarget(resample(clip, 30.0), body)
    style = ({"positions_everywhere": True, "dummy_root": "joint_Root", "order": "ZXY"}
             if skeleton == "bandai" else {})
    with warnings.catch_warnings():  # gimbal lock of a few Euler triples is harmless here
        warnings.simplefilter("ignore", UserWarning)
        text = convert(clip, rename=rename, scale=100.0,
                       frames=random_frames(clip.joints, 2), **style)
    other = parse_bvh(text, source=f"{skeleton}.bvh")
    fit = retarget(resample(other, 30.0), body, joint_map=choose_joint_map(other))
    assert (fit.skeleton, fit.units) == (skeleton, "cm")
    assert fit.median_error_deg < 0.5
    assert_same_motion(body, fit, ref)


def test_an_unknown_skeleton_lists_its_joints_and_how_to_write_a_map(tmp_path, body):
    rename = {n: f"Bone{i:02d}" for i, n in enumerate(TINY_NAMES)}
    text = make_bvh(dancing_frames(), rename=rename)
    clip = parse_bvh(text, source="odd.bvh")
    with pytest.raises(InputError, match=r"odd.bvh: unknown skeleton; .* Joints in the file: "
                                         r"Bone00, Bone01, .*--joint-map MAP.toml:\n\[joints\]"
                                         r"\npelvis = \"...\""):
        choose_joint_map(clip)
    path = tmp_path / "map.toml"
    cmu = BUILTIN_MAPS["cmu"].joints
    path.write_text("[joints]\n" + "".join(f'{j} = "{rename[cmu[j]]}"\n' for j in MAPPED_JOINTS))
    fit = retarget(clip, body, joint_map=choose_joint_map(clip, joint_map=path))
    ref = retarget(parse_bvh(make_bvh(dancing_frames())), body)
    assert fit.skeleton == str(path)
    np.testing.assert_allclose(fit.angles, ref.angles, atol=1e-9)


def test_bad_joint_maps_are_rejected(tmp_path):
    clip = parse_bvh(make_bvh(rest_frames(2)), source="x.bvh")
    path = tmp_path / "map.toml"
    lines = [f'{j} = "{n}"' for j, n in BUILTIN_MAPS["cmu"].joints.items()]
    path.write_text("[joints]\n" + "\n".join(lines).replace('"lHand"', '"lPalm"'))
    with pytest.raises(InputError, match=r"x.bvh: joint map '.*map.toml' names joints the file "
                                         r"lacks: l_wrist = 'lPalm'; joints in the file: hip"):
        load_joint_map(path).resolve(clip)
    path.write_text("[joints]\n" + "\n".join(lines[1:]) + "\ntail = 'x'\n")
    with pytest.raises(InputError, match=r"unknown: \['tail'\], missing: \['pelvis'\]"):
        load_joint_map(path)
    path.write_text("pelvis = 'hip'\n")
    with pytest.raises(InputError, match=r"expected a \[joints\] table"):
        load_joint_map(path)
    path.write_text("[joints\n")
    with pytest.raises(InputError, match="not a TOML joint map"):
        load_joint_map(path)
    with pytest.raises(InputError, match="joint map not found"):
        load_joint_map(tmp_path / "none.toml")
    with pytest.raises(InputError, match="skeleton 'vicon': expected auto, cmu, bandai, mixamo"):
        choose_joint_map(clip, skeleton="vicon")


def test_a_wrong_map_is_refused_naming_the_worst_bones(body):
    clip = parse_bvh(make_bvh(dancing_frames()), source="x.bvh")
    joints = dict(BUILTIN_MAPS["cmu"].joints)
    for side in "lr":  # thigh and foot swapped: the legs point up
        joints[f"{side}_hip"], joints[f"{side}_ankle"] = (joints[f"{side}_ankle"],
                                                          joints[f"{side}_hip"])
    with pytest.raises(RetargetError, match=r"x.bvh: refusing to retarget with joint map "
                                            r"'swapped': the median limb-direction error is "
                                            r"[\d.]+ deg \(limit 5\); worst: [lr]_(thigh|shin)"):
        retarget(clip, body, joint_map=JointMap("swapped", joints))


def test_units_are_read_from_the_skeleton_length():
    assert [detect_units(h, 1.64) for h in (1.2, 120.0, 47.0, 1200.0)] == ["m", "cm", "in", "mm"]
    with pytest.raises(InputError, match="length 0.0 is not positive"):
        detect_units(0.0, 1.64)


@pytest.mark.parametrize(("row", "message"), [
    (lambda r: " ".join(r.split()[:3] + ["nan"] + r.split()[4:]),
     r"frame 1 holds a non-finite value \(nan\) in hip Zrotation; expected finite"),
    (lambda r: r.rsplit(" ", 1)[0] + " inf", r"frame 1 .*\(inf\) in rFoot Yrotation"),
])
def test_non_finite_motion_is_rejected(row, message):
    lines = make_bvh(rest_frames(2)).splitlines()
    lines[-1] = row(lines[-1])
    with pytest.raises(InputError, match=message):
        parse_bvh("\n".join(lines), source="x.bvh")


def test_generate_bvh_command_maps_reports_and_refuses(tmp_path, capsys):
    from dancebench.cli import main

    clip = parse_bvh(make_bvh(dancing_frames(n=12)), source="tiny.bvh")
    path = tmp_path / "mixamo.bvh"
    path.write_text(convert(clip, rename={"hip": "mixamorig:Hips", **{
        n: "mixamorig:" + m for n, m in zip(
            ["neck", "head", "lShldr", "lForeArm", "lHand", "rShldr", "rForeArm", "rHand",
             "lThigh", "lShin", "lFoot", "rThigh", "rShin", "rFoot"],
            ["Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm",
             "RightForeArm", "RightHand", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg",
             "RightLeg", "RightFoot"], strict=True)}}, scale=100.0,
        frames=random_frames(TINY_NAMES, 3)))
    tiny = ["--preset", "smoke", "--workers", "1", "--set", "duration_s=1", "--set",
            "width=32", "--set", "height=24", "--set", "n_cameras=1"]
    assert main(["generate", "bvh", "--bvh", str(path), "--out", str(tmp_path / "t"), *tiny]) == 0
    out = capsys.readouterr().out
    assert "retargeted: skeleton mixamo, units cm" in out and "median limb-direction error" in out
    assert main(["generate", "bvh", "--bvh", str(path), "--skeleton", "bandai",
                 "--out", str(tmp_path / "u"), *tiny]) == 2
    assert "joint map 'bandai' names joints the file lacks: l_shoulder = 'UpperArm_L'" in (
        capsys.readouterr().err)
    assert main(["generate", "random", "--skeleton", "cmu", "--out", str(tmp_path / "v"),
                 *tiny]) == 2
    assert "apply to the bvh scenario only" in capsys.readouterr().err
