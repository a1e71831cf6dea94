import json
import os
import shutil

import cv2
import numpy as np
import pytest
import soundfile as sf

from dancebench.errors import InputError, TakeError
from dancebench.io import TAKE_FIELDS, load_audio, load_take
from synth_data.scenarios import generate

#: A resampled sine keeps its frequency to within one FFT bin of a 1 s signal.
FREQ_TOL_HZ = 1.0


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return generate("random", preset="smoke", seed=2, out=tmp_path_factory.mktemp("io") / "t",
                    workers=1, progress=False, duration_s=0.2, width=64, height=48,
                    n_cameras=2)


@pytest.fixture
def copy(source, tmp_path):
    return shutil.copytree(source, tmp_path / "take")


def _edit_json(path, **changes):
    data = json.loads(path.read_text())
    data.update(changes)
    path.write_text(json.dumps(data))


def _write_video(path, n_frames, size):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, size)
    for _ in range(n_frames):
        writer.write(np.full((size[1], size[0], 3), 128, np.uint8))
    writer.release()


def test_load_take_reads_everything_but_truth(copy):
    shutil.rmtree(copy / "truth")  # a real recording has no truth: the reader never needs it
    take = load_take(copy, verify=True)
    assert (take.fps, take.n_frames, take.sample_rate) == (30.0, 6, 16000)
    assert take.body.n_dof == 22 and take.cameras.names == ["cam00", "cam01"]
    assert take.video_paths["cam01"] == copy / "video" / "cam01.mp4"
    assert take.audio_path == copy / "audio.wav" and take.meta["kind"] == "take"
    assert "scenario" not in take.meta and "seed" not in take.meta  # how it was made is truth
    assert take.segments == [("random", "none", 0, 6)]
    frames = list(take.frames("cam01"))
    assert len(frames) == 6 and frames[0].shape == (48, 64, 3) and frames[0].dtype == np.uint8
    with pytest.raises(TakeError, match="no camera 'cam07'; cameras: cam00, cam01"):
        next(take.frames("cam07"))


def test_take_meta_holds_only_what_a_recording_has(copy):
    # whatever a generator leaves in take.json beyond the documented fields stays unread
    _edit_json(copy / "take.json", scenario="salsa-train", seed=3, preset={"fps": 30},
               config={"bpm": 185.0, "genre": "salsa"}, generator={"package": "x"})
    meta = load_take(copy).meta
    assert set(meta) <= set(TAKE_FIELDS)
    assert {"fps", "n_frames", "sample_rate", "cameras", "files"} <= set(meta)
    assert not {"scenario", "seed", "preset", "config", "generator"} & set(meta)


def test_missing_camera_video(copy):
    (copy / "video" / "cam01.mp4").unlink()
    with pytest.raises(TakeError, match="cam01.mp4: video of camera cam01 missing"):
        load_take(copy)


def test_video_with_the_wrong_frame_count(copy):
    _write_video(copy / "video" / "cam00.mp4", 4, (64, 48))
    with pytest.raises(TakeError, match="cam00.mp4: 4 frames, take.json says 6"):
        load_take(copy)


def test_video_with_the_wrong_frame_size(copy):
    _write_video(copy / "video" / "cam01.mp4", 6, (32, 24))
    with pytest.raises(TakeError, match="frames of 32x24, cameras.toml says 64x48 for cam01"):
        load_take(copy)
    _edit_json(copy / "take.json", size=[80, 60])
    with pytest.raises(TakeError, match=r"take.json says frames of \[80, 60\]"):
        load_take(copy)


def test_malformed_cameras_toml(copy):
    path = copy / "cameras.toml"
    good = path.read_text()
    path.write_text("[cam_0\nname = ")
    with pytest.raises(InputError, match="cameras.toml: not valid TOML"):
        load_take(copy)
    path.write_text(good.replace("matrix = ", "matrx = ", 1))
    with pytest.raises(InputError, match=r"\[cam_0\] lacks \['matrix'\]"):
        load_take(copy)
    path.write_text(good.replace('name = "cam01"', 'name = "camX"'))
    with pytest.raises(TakeError, match=r"lacks cameras \['cam01'\] listed in take.json"):
        load_take(copy)


def test_body_with_a_bad_dof_count(copy):
    path = copy / "body.json"
    spec = json.loads(path.read_text())
    broken = dict(spec, dofs=spec["dofs"][:-1])
    path.write_text(json.dumps(broken))
    with pytest.raises(InputError, match="21 DoF listed but the joint kinds need 22"):
        load_take(copy)
    # a consistent body with another layout: the right knee made rigid
    joints = [dict(j, kind="fixed") if j["name"] == "r_knee" else j for j in spec["joints"]]
    dofs = [d for d in spec["dofs"] if d["name"] != "r_knee"]
    path.write_text(json.dumps(dict(spec, joints=joints, dofs=dofs)))
    with pytest.raises(TakeError, match="21 DoF, expected 22"):
        load_take(copy)
    assert load_take(copy, n_dof=None).body.n_dof == 21


def test_take_json_problems(copy, tmp_path):
    with pytest.raises(TakeError, match="not a take directory"):
        load_take(tmp_path / "nowhere")
    _edit_json(copy / "take.json", n_frames=None)
    meta = json.loads((copy / "take.json").read_text())
    del meta["n_frames"]
    (copy / "take.json").write_text(json.dumps(meta))
    with pytest.raises(TakeError, match=r"lacks \['n_frames'\]"):
        load_take(copy)
    (copy / "take.json").write_text("{")
    with pytest.raises(TakeError, match="take.json: not valid JSON"):
        load_take(copy)
    (copy / "take.json").unlink()
    with pytest.raises(TakeError, match="take.json: missing; is .* a take directory"):
        load_take(copy)


def test_segments_audio_and_hashes(copy):
    (copy / "segments.csv").write_text("figure,genre,start_frame,end_frame\nx,salsa,2,9\n")
    with pytest.raises(TakeError, match=r"segments.csv:2: frames \[2, 9\) outside \[0, 6\)"):
        load_take(copy)
    (copy / "segments.csv").write_text("name,start\n")
    with pytest.raises(TakeError, match="header .* expected"):
        load_take(copy)
    (copy / "segments.csv").unlink()
    assert load_take(copy).segments == []
    with pytest.raises(TakeError, match="segments.csv: listed in take.json but missing"):
        load_take(copy, verify=True)
    (copy / "body.json").write_text((copy / "body.json").read_text() + "\n")  # still valid
    with pytest.raises(TakeError, match="body.json: sha256 differs from take.json"):
        load_take(copy, verify=True)
    (copy / "audio.wav").write_bytes(b"")
    with pytest.raises(TakeError, match="audio.wav: cannot decode audio"):
        load_take(copy)
    (copy / "audio.wav").unlink()
    with pytest.raises(TakeError, match="audio.wav: audio file missing"):
        load_take(copy)


def test_load_audio_resamples_stereo_flac_to_16k_mono(tmp_path):
    t = np.arange(44100) / 44100
    stereo = np.column_stack([0.5 * np.sin(2 * np.pi * 440 * t), 0.3 * np.sin(2 * np.pi * 440 * t)])
    sf.write(tmp_path / "a.flac", stereo, 44100)
    y, sr = load_audio(tmp_path / "a.flac")
    assert sr == 16000 and y.dtype == np.float32 and y.ndim == 1 and abs(len(y) - 16000) <= 1
    freqs = np.fft.rfftfreq(len(y), 1 / sr)
    assert abs(freqs[np.argmax(np.abs(np.fft.rfft(y)))] - 440) <= FREQ_TOL_HZ
    assert abs(np.abs(y).max() - 0.4) < 0.01  # the mean of the two channels


def test_load_audio_wav_round_trip_and_bad_files(tmp_path):
    pcm = np.random.default_rng(0).integers(-16000, 16000, 1600).astype(np.int16)
    sf.write(tmp_path / "a.wav", pcm, 16000, subtype="PCM_16")
    y, sr = load_audio(tmp_path / "a.wav", sr=16000)
    assert sr == 16000 and np.array_equal(y, pcm / np.float32(32768))  # exact, no resampling
    data = (tmp_path / "a.wav").read_bytes()
    (tmp_path / "cut.wav").write_bytes(data[:len(data) // 2])
    with pytest.raises(InputError, match="cut.wav: WAV header states .* bytes.*truncated"):
        load_audio(tmp_path / "cut.wav")
    (tmp_path / "junk.wav").write_bytes(b"RIFF" + b"\0" * 40)
    with pytest.raises(InputError, match="junk.wav: cannot decode audio"):
        load_audio(tmp_path / "junk.wav")
    with pytest.raises(InputError, match="none.wav: audio file not found"):
        load_audio(tmp_path / "none.wav")
    sf.write(tmp_path / "empty.wav", np.zeros(0), 16000)
    with pytest.raises(InputError, match="empty.wav: no audio samples"):
        load_audio(tmp_path / "empty.wav")


@pytest.mark.parametrize("key, value, expected", [
    ("fps", 0, "a finite number > 0"),
    ("fps", True, "a finite number > 0"),
    ("n_frames", 6.0, "an integer >= 1"),
    ("sample_rate", "16000", "an integer >= 1"),
    ("size", [64], r"\[width, height\], integers >= 1"),
    ("cameras", ["cam00", "cam00"], "a non-empty list of distinct camera names"),
    ("videos", {"cam00": "/etc/passwd"}, "video path relative to the take, inside it"),
    ("files", {"../x": "0" * 64}, "path relative to the take"),
    ("files", {"audio.wav": "abc"}, r"sha256 \(64 lowercase hex digits\)"),
    ("kind", "track", "'track', expected 'take'"),
    ("schema", 2, r"expected 1 \(the format version\)"),
])
def test_take_json_fields_have_their_types_and_ranges(copy, key, value, expected):
    _edit_json(copy / "take.json", **{key: value})
    with pytest.raises(TakeError, match=f"take.json: {key}.*{expected}"):
        load_take(copy)


def test_take_json_that_is_not_an_object_or_not_a_file(copy):
    (copy / "take.json").write_text("[1, 2]")
    with pytest.raises(TakeError, match="take.json: a JSON list, expected an object"):
        load_take(copy)
    (copy / "take.json").unlink()
    os.mkfifo(copy / "take.json")
    with pytest.raises(TakeError, match=r"take.json: is a named pipe \(FIFO\), expected"):
        load_take(copy)


def test_audio_must_match_take_json_and_be_a_regular_file(copy, tmp_path):
    _edit_json(copy / "take.json", n_samples=3201)
    with pytest.raises(TakeError, match="audio.wav: 3200 samples, take.json says 3201"):
        load_take(copy)
    os.mkfifo(tmp_path / "pipe.wav")
    with pytest.raises(InputError, match=r"pipe.wav: is a named pipe \(FIFO\)"):
        load_audio(tmp_path / "pipe.wav")
