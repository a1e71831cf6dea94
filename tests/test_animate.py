import subprocess

import imageio_ffmpeg
import numpy as np
import pytest
import soundfile as sf
from motion_fixtures import default_body

from dancebench.animate.bvh import bvh_text, write_bvh
from dancebench.animate.stick import render_frames, write_animation
from dancebench.errors import InputError
from dancebench.motion.schedule import Entry
from synth_data.bvh import parse_bvh

#: File axes (y up, facing +z, left at +x) -> body axes (x forward, y left, z up).
AXES = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: BVH values are written with 6 decimals: joint positions agree to about a micrometre.
BVH_POSITION_TOL_M = 1e-5


@pytest.fixture(scope="module")
def body():
    return default_body()


def test_bvh_reproduces_forward_kinematics(body, tmp_path):
    motion = body.random_poses(12, rng=0)
    write_bvh(tmp_path / "motion.bvh", body, motion, 30.0)
    clip = parse_bvh((tmp_path / "motion.bvh").read_text(), source="motion.bvh")
    assert clip.n_frames == 12 and np.isclose(clip.fps, 30.0)
    assert clip.joints[0] == "pelvis" and "l_knee" in clip.joints
    positions, _ = clip.world()
    ours = body.fk(motion)
    for j, name in enumerate(clip.joints):
        body_axes = positions[:, j] @ AXES.T  # file (y up) back to body (z up)
        assert np.abs(body_axes - ours[:, body.joint_index(name)]).max() < BVH_POSITION_TOL_M


def test_bvh_structure_is_standard(body):
    text = bvh_text(body, body.rest_pose()[None], 30.0)
    assert text.startswith("HIERARCHY\nROOT pelvis\n{\n  OFFSET 0.000000 0.000000 0.000000\n"
                           "  CHANNELS 6 Xposition Yposition Zposition")
    assert text.count("{") == text.count("}")
    assert text.count("End Site") == 5  # head, wrists, ankles
    assert "Frames: 1\nFrame Time: 0.03333333\n" in text
    # the rest pose stands upright along the file's y axis
    assert text.rstrip().splitlines()[-1].split()[1] == f"{0.98:.6f}"


def test_bvh_bad_input(body):
    with pytest.raises(InputError, match="motion of shape \\(5, 21\\) is not \\(T > 0, 22\\)"):
        bvh_text(body, np.zeros((5, 21)), 30.0)
    with pytest.raises(InputError, match="fps=0 must be positive"):
        bvh_text(body, np.zeros((5, 22)), 0)


def test_stick_frames_move_and_show_the_label(body):
    rest = body.rest_pose()
    raised = rest.copy()
    raised[body.dof_names.index("l_shoulder_rx")] = 2.0
    frames = list(render_frames(body, np.stack([rest, raised]), 30.0,
                                timeline=[Entry(0.0, 1.0, "salsa", "salsa", 185.0)]))
    assert len(frames) == 2 and frames[0].shape == (360, 480, 3)
    assert frames[0].dtype == np.uint8
    assert np.any(frames[0] != frames[1])
    unlabelled = next(render_frames(body, rest[None], 30.0))
    assert np.any(unlabelled[300:] != frames[0][300:])  # the genre label sits at the bottom


@pytest.mark.smoke
def test_animation_has_video_and_music(body, tmp_path):
    sr = 16000
    sf.write(tmp_path / "music.wav", np.sin(np.arange(sr) * 0.1).astype("float32") * 0.3, sr)
    motion = np.repeat(body.rest_pose()[None], 30, axis=0)
    write_animation(tmp_path / "animation.mp4", body, motion, 30.0,
                    audio_path=tmp_path / "music.wav")
    info = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(tmp_path / "animation.mp4")],
                          capture_output=True, text=True).stderr
    assert "Video: h264" in info and "Audio: aac" in info and "480x360" in info
    assert sorted(p.name for p in tmp_path.iterdir()) == ["animation.mp4", "music.wav"]
    with pytest.raises(InputError, match="nowhere.wav: audio to mux not found"):
        write_animation(tmp_path / "b.mp4", body, motion, 30.0, audio_path=tmp_path / "nowhere.wav")
    with pytest.raises(InputError, match="video size \\(100, 100\\)"):
        write_animation(tmp_path / "b.mp4", body, motion, 30.0, size=(100, 100))
