"""`dancebench check`: every file of a take or track folder against docs/take-format.md."""

import json
import os
import shutil

import pytest

from dancebench.cli import main
from dancebench.errors import InputError
from dancebench.io import check_take, load_take
from synth_data.scenarios import generate


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return generate("random", preset="smoke", seed=3, out=tmp_path_factory.mktemp("chk") / "t",
                    workers=1, progress=False, duration_s=0.2, width=64, height=48,
                    n_cameras=2)


@pytest.fixture(scope="module")
def track(tmp_path_factory):
    return generate("tempo-ramp", preset="smoke", seed=3, progress=False, duration_s=0.5,
                    out=tmp_path_factory.mktemp("chk") / "track")


@pytest.fixture
def copy(source, tmp_path):
    return shutil.copytree(source, tmp_path / "take")


def _edit_json(path, **changes):
    path.write_text(json.dumps(dict(json.loads(path.read_text()), **changes)))


def _problems(checks):
    """File -> the messages of its problems, joined by " | "."""
    found = {}
    for c in checks:
        if c.status == "problem":
            found[c.file] = f"{found[c.file]} | {c.message}" if c.file in found else c.message
    return found


def test_a_generated_take_passes_every_check(source, capsys):
    checks = check_take(source)
    files = [c.file for c in checks]
    assert all(c.status in ("ok", "note") for c in checks), [str(c) for c in checks]
    for f in ("take.json", "body.json", "cameras.toml", "video/cam00.mp4", "video/cam01.mp4",
              "audio.wav", "segments.csv"):
        assert f in files
    assert files[-1] == "truth/" and checks[-1].message == ("present, not checked "
                                                            "(simulated take)")
    assert main(["check", str(source)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(checks) + 1 and out[-1].endswith(f"({len(checks)} checks)")
    assert out[0].startswith("ok") and "take.json" in out[0]


def test_a_track_passes_and_a_broken_one_fails(track, tmp_path, capsys):
    assert [c.file for c in check_take(track)][:2] == ["track.json", "audio.wav"]
    assert main(["check", str(track)]) == 0
    broken = shutil.copytree(track, tmp_path / "track")
    _edit_json(broken / "track.json", n_samples=12)
    assert "12 samples" not in capsys.readouterr().out
    assert main(["check", str(broken)]) == 1
    assert "audio.wav" in _problems(check_take(broken))
    assert "take.json says 12" in capsys.readouterr().out


def test_every_problem_is_reported_not_only_the_first(copy, capsys):
    _edit_json(copy / "take.json", fps=0)
    (copy / "cameras.toml").write_text("[cam_0\n")
    (copy / "segments.csv").write_text("figure,genre,start_frame,end_frame\nx,none,3,99\n")
    checks = check_take(copy)
    problems = _problems(checks)
    assert "fps = 0, expected a finite number > 0" in problems["take.json"]
    assert "not valid TOML" in problems["cameras.toml"]
    # segments.csv needs n_frames only, which is fine: it is still checked
    assert "frames [3, 99) outside [0, 6)" in problems["segments.csv"]
    assert "body.json" not in problems   # checked on its own, and fine
    assert main(["check", str(copy)]) == 1
    out = capsys.readouterr().out
    assert "skipped  video of cam00: not checked: cameras.toml has a problem" in out
    n_problems = sum(c.status == "problem" for c in checks)
    assert n_problems >= 4 and out.splitlines()[-1].endswith(
        f"{n_problems} of {len(checks)} checks found a problem")


def test_files_are_checked_against_the_valid_fields_of_a_broken_take_json(copy):
    _edit_json(copy / "take.json", fps="fast", size=[64])
    (copy / "video" / "cam01.mp4").write_bytes(b"")
    checks = check_take(copy)
    problems = _problems(checks)
    assert "fps = 'fast'" in problems["take.json"]
    # the videos read `size`, which is broken: skipped; the hashes need `files` only
    assert "skipped  video/: not checked: a field of take.json they need has a problem" in [
        str(c) for c in checks]
    assert "sha256 differs" in problems["video/cam01.mp4"]
    _edit_json(copy / "take.json", size=[64, 48])
    assert "OpenCV cannot open it" in _problems(check_take(copy))["video/cam01.mp4"]
    _edit_json(copy / "take.json", n_frames="six")
    assert [str(c) for c in check_take(copy) if c.file == "segments.csv"][0] == (
        "skipped  segments.csv: not checked: take.json's n_frames has a problem")


def test_problems_name_the_file_the_value_and_what_was_expected(copy):
    _edit_json(copy / "take.json", videos={"cam00": "../elsewhere/cam00.mp4"})
    assert ("videos = {'cam00': '../elsewhere/cam00.mp4'}, expected an object of camera name "
            "-> video path relative to the take, inside it") in _problems(
                check_take(copy))["take.json"]
    _edit_json(copy / "take.json", videos={"cam00": "video/cam00.mp4"}, n_frames=7)
    problems = _problems(check_take(copy))
    assert problems["video/cam00.mp4"] == (f"{copy / 'video' / 'cam00.mp4'}: 6 frames, "
                                           "take.json says 7 (truncated video or a different "
                                           "take?)")
    (copy / "video" / "cam01.mp4").write_bytes(b"not a video")
    first, second = _problems(check_take(copy))["video/cam01.mp4"].split(" | ")
    assert first.startswith(f"{copy / 'video' / 'cam01.mp4'}: OpenCV cannot open it")
    assert second.endswith("cam01.mp4: sha256 differs from take.json (file modified, or "
                           "replaced by another?); restore it or regenerate the take")


def test_keys_the_format_does_not_have_are_noted(copy, capsys):
    _edit_json(copy / "take.json", n_sample=3200, scenario="random")
    checks = check_take(copy)
    assert not _problems(checks)
    assert ("note     take.json: keys not in the format, not read: n_sample, scenario (a "
            "misspelt field?)") in [str(c) for c in checks]
    assert main(["check", str(copy)]) == 0


def test_truth_is_never_read(copy):
    # junk in truth/ whose hashes no longer match take.json: the checker does not look
    shutil.rmtree(copy / "truth")
    (copy / "truth").mkdir()
    (copy / "truth" / "world.json").write_text("{ not json")
    os.mkfifo(copy / "truth" / "angles.npy")  # opening it would block the checker
    checks = check_take(copy)
    assert not _problems(checks) and checks[-1].file == "truth/"
    shutil.rmtree(copy / "truth")
    assert all(c.file != "truth/" for c in check_take(copy))  # a real recording


@pytest.mark.parametrize("damage", ["fps-string", "segments-binary", "body-marker-joint",
                                    "video-fifo", "hash", "camera-nan", "audio-rate"])
def test_check_and_load_take_agree(copy, damage):
    if damage == "fps-string":
        _edit_json(copy / "take.json", fps="30")
    elif damage == "segments-binary":
        (copy / "segments.csv").write_bytes(b"\xff\xfe\x00\x01")
    elif damage == "body-marker-joint":
        spec = json.loads((copy / "body.json").read_text())
        spec["markers"][0]["joint"] = "tail"
        (copy / "body.json").write_text(json.dumps(spec))
    elif damage == "video-fifo":
        (copy / "video" / "cam00.mp4").unlink()
        os.mkfifo(copy / "video" / "cam00.mp4")
    elif damage == "hash":
        (copy / "segments.csv").write_text("figure,genre,start_frame,end_frame\nrandom,none,0,5\n")
    elif damage == "camera-nan":
        text = (copy / "cameras.toml").read_text()
        (copy / "cameras.toml").write_text(text.replace("0.0,", "nan,", 1))
    elif damage == "audio-rate":
        _edit_json(copy / "take.json", sample_rate=44100)
    problems = _problems(check_take(copy))
    assert len(problems) >= 1
    with pytest.raises(InputError) as err:
        load_take(copy, verify=True)
    assert str(err.value) in " | ".join(problems.values()).split(" | ")


def test_usage_errors_exit_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nowhere")]) == 2
    assert "no such folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["check"])
    assert exit_.value.code == 2
    (tmp_path / "empty").mkdir()
    assert main(["check", str(tmp_path / "empty")]) == 1
    assert "take.json: missing" in capsys.readouterr().out
