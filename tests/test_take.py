import errno
import hashlib
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import soundfile as sf

from dancebench.cli import main
from dancebench.io import load_take
from dancebench.metrics.truth import load_truth
from synth_data import scenarios, take
from synth_data.bodies import default_body_spec
from synth_data.errors import InputError, UnknownNameError, WorldError
from synth_data.humanoid import Humanoid
from synth_data.performance import Track
from synth_data.scenarios import Preset, generate, get_preset
from synth_data.skeleton import Skeleton

REAL_CLIP = (Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
             / "cmu_60_01_salsa_lead_scaled.bvh")
TINY = dict(preset="smoke", workers=1, progress=False, duration_s=0.2, width=64, height=48,
            n_cameras=2)
TAKE_FILES = ["take.json", "body.json", "cameras.toml", "video/cam00.mp4", "video/cam01.mp4",
              "audio.wav", "segments.csv", "truth/angles.npy", "truth/joints3d.npy",
              "truth/markers3d.npy", "truth/markers2d.npz", "truth/beats.csv",
              "truth/tempo.csv", "truth/genre.csv", "truth/keyposes.json", "truth/world.json"]
#: What a real recording's take.json has: nothing about how the world made it.
TAKE_KEYS = {"schema", "kind", "fps", "sample_rate", "n_frames", "n_samples", "size", "cameras",
             "videos", "files"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return generate("random", seed=1, out=tmp_path_factory.mktemp("take") / "t", **TINY)


def _truth_hashes(path):
    meta = path / "take.json" if (path / "take.json").exists() else path / "track.json"
    files = json.loads(meta.read_text())["files"]
    return {k: v for k, v in files.items() if k.startswith("truth/") or k == "audio.wav"}


def _world(path):
    return json.loads((path / "truth" / "world.json").read_text())


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def test_take_layout_and_metadata(tiny):
    for rel in TAKE_FILES:
        assert (tiny / rel).is_file(), rel
    meta = json.loads((tiny / "take.json").read_text())
    assert set(meta) == TAKE_KEYS and meta["kind"] == "take" and meta["n_frames"] == 6
    assert meta["fps"] == 30.0 and meta["sample_rate"] == 16000 and meta["size"] == [64, 48]
    assert meta["n_samples"] == 3200 and meta["cameras"] == ["cam00", "cam01"]
    world = _world(tiny)
    assert world["scenario"] == "random" and world["seed"] == 1 and world["schema"] == 1
    assert world["preset"]["width"] == 64 and world["preset"]["name"] == "smoke"
    assert world["generator"] == {"package": "synth_data", "version": "0.1.0"}
    assert "tempo_bpm" in world["config"]
    assert world["card"] is None and world["world"] == {}  # the random scenario draws no card
    assert sorted(meta["files"]) == sorted(r for r in TAKE_FILES if r != "take.json")
    for rel, digest in meta["files"].items():
        assert hashlib.sha256((tiny / rel).read_bytes()).hexdigest() == digest
    info = sf.info(str(tiny / "audio.wav"))
    assert (info.samplerate, info.channels, info.subtype) == (16000, 1, "PCM_16")
    truth = load_truth(tiny)
    assert truth["angles"].shape == (6, 22) and truth["uv"].shape == (2, 6, 15, 2)
    assert truth["visible"].dtype == bool and truth["genres"] == [(0.0, 0.2, "none")]
    assert (tiny / "segments.csv").read_text().splitlines() == [
        "figure,genre,start_frame,end_frame", "random,none,0,6"]


def test_same_seed_is_byte_identical_and_another_seed_differs(tiny, tmp_path):
    again = generate("random", seed=1, out=tmp_path / "again", **TINY)
    assert _truth_hashes(again) == _truth_hashes(tiny)
    a, b = load_take(tiny), load_take(again)
    for name in a.cameras.names:
        assert all(np.array_equal(x, y) for x, y in zip(a.frames(name), b.frames(name),
                                                        strict=True))
    other = generate("random", seed=2, out=tmp_path / "other", **TINY)
    assert not np.array_equal(load_truth(other)["angles"], load_truth(tiny)["angles"])


def test_parallel_workers_render_the_same_frames(tiny, tmp_path):
    parallel = generate("random", seed=1, out=tmp_path / "par", **{**TINY, "workers": 2})
    assert _truth_hashes(parallel) == _truth_hashes(tiny)
    a, b = load_take(tiny), load_take(parallel)
    for name in a.cameras.names:
        assert all(np.array_equal(x, y) for x, y in zip(a.frames(name), b.frames(name),
                                                        strict=True))


@pytest.mark.parametrize("name", scenarios.names())
def test_every_scenario_is_deterministic(name, tmp_path):
    """Same seed, same bytes through the whole studio; another seed, another world."""
    entry = scenarios.get(name)
    options = {"bvh": REAL_CLIP} if name == "bvh" else {}
    if name == "bvh" and not REAL_CLIP.exists():
        pytest.skip(f"{REAL_CLIP} not available")
    # 2 s: long enough for a dance figure; few tiny frames keep rendering fast
    tiny = {"preset": "smoke", "workers": 1, "progress": False, "duration_s": 2.0, "fps": 10,
            "width": 32, "height": 24, "n_cameras": 1, **options}
    first = generate(name, seed=4, out=tmp_path / "a", **tiny)
    second = generate(name, seed=4, out=tmp_path / "b", **tiny)
    assert _truth_hashes(first) == _truth_hashes(second)
    preset = get_preset("smoke").replace(duration_s=2.0)
    a, b = (entry.factory(preset, np.random.default_rng(s), **options) for s in (4, 5))
    assert not np.array_equal(a.audio, b.audio)


def test_existing_take_needs_force(tiny, tmp_path):
    out = generate("random", seed=1, out=tmp_path / "t", **TINY)
    with pytest.raises(InputError, match="already exists and is not empty; pass --force"):
        generate("random", seed=2, out=out, **TINY)
    generate("random", seed=2, out=out, force=True, **TINY)
    assert _world(out)["seed"] == 2
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("failure", [KeyboardInterrupt(), OSError(errno.ENOSPC, "No space")])
def test_interrupted_or_full_disk_leaves_nothing_behind(failure, tmp_path, monkeypatch):
    old = generate("random", seed=1, out=tmp_path / "t", **TINY)
    before = _truth_hashes(old)

    def broken_render(geoms, poses, markers, cameras, out_dir, **kwargs):
        (out_dir / "cam00.mp4").write_bytes(b"half a video")
        raise failure

    monkeypatch.setattr(take, "render_views", broken_render)
    expected = KeyboardInterrupt if isinstance(failure, KeyboardInterrupt) else WorldError
    with pytest.raises(expected, match=None if expected is KeyboardInterrupt else "disk full"):
        generate("random", seed=2, out=old, force=True, **TINY)
    with pytest.raises(expected):
        generate("random", seed=2, out=tmp_path / "new", **TINY)
    assert not (tmp_path / "new").exists()
    assert _truth_hashes(old) == before  # the old take survived untouched
    assert _leftovers(tmp_path) == []


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(InputError, match="cannot write under .*a_file.*writable"):
        generate("random", seed=1, out=blocker / "take", **TINY)


def test_write_track(tmp_path):
    beats = np.array([[0.0, 1.0], [0.5, 2.0]])
    track = Track("clicks", audio=np.zeros(1600), sample_rate=16000, beats=beats,
                  tempo=np.array([[0.0, 120.0]]), genres=[(0.0, 0.1, "none")])
    out = take.write_track(track, tmp_path / "track", preset=get_preset("smoke"), seed=0)
    meta = json.loads((out / "track.json").read_text())
    assert set(meta) == {"schema", "kind", "sample_rate", "n_samples", "files"}
    assert meta["kind"] == "track" and sorted(meta["files"]) == [
        "audio.wav", "truth/beats.csv", "truth/genre.csv", "truth/tempo.csv", "truth/world.json"]
    assert _world(out)["scenario"] == "clicks" and _world(out)["card"] is None
    truth = load_truth(out)
    assert np.array_equal(truth["beats"], beats) and "angles" not in truth
    bad = Track("stereo", audio=np.zeros((10, 2)), sample_rate=16000, beats=beats,
                tempo=beats, genres=[])
    with pytest.raises(InputError, match=r"'stereo': audio of shape \(10, 2\) must be 1-D"):
        take.write_track(bad, tmp_path / "bad", preset=get_preset("smoke"), seed=0)
    assert not (tmp_path / "bad").exists()


def test_registry_and_preset_errors():
    with pytest.raises(UnknownNameError, match="unknown scenario 'nope'; known: .*random"):
        scenarios.get("nope")
    with pytest.raises(UnknownNameError, match="unknown preset 'huge'; known: default, paper"):
        get_preset("huge")
    with pytest.raises(InputError, match="scenario 'random' is already registered"):
        scenarios.register("random")(lambda preset, rng: None)
    with pytest.raises(InputError, match="kind 'movie' not one of"):
        scenarios.register("x", kind="movie")
    with pytest.raises(InputError, match="preset field width='wide': expected a int"):
        get_preset("smoke").replace(width="wide")
    with pytest.raises(InputError, match="invalid values"):
        Preset("bad", duration_s=1.0, marker_dropout=1.5)
    assert get_preset("smoke").replace(lossless="true", n_cameras="3").n_cameras == 3
    assert get_preset("paper").n_frames == 9000 and get_preset("smoke").n_frames == 120
    assert "random" in scenarios.names(tag="smoke")


def test_generate_command(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["generate", "random", "--preset", "smoke", "--seed", "3", "--out", str(out),
            "--workers", "1", "--set", "duration_s=0.1", "--set", "width=32", "--set",
            "height=24", "--set", "n_cameras=1", "--set", "noise_sigma=2", "--set",
            "tempo_bpm=100"]
    assert main(argv) == 0
    world = _world(out)
    assert world["preset"]["noise_sigma"] == 2.0 and world["config"]["tempo_bpm"] == 100.0
    assert main(argv) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["generate", "random", "--out", str(tmp_path / "x"), "--set", "novalue"]) == 2
    assert "expected key=value" in capsys.readouterr().err
    assert main(["generate", "salsa", "--out", str(tmp_path / "y")]) == 2
    assert "unknown scenario 'salsa'" in capsys.readouterr().err


def test_write_take_validates_the_performance(tmp_path):
    perf = scenarios.get("random").factory(get_preset("smoke").replace(duration_s=0.1),
                                           np.random.default_rng(0))
    perf.angles = perf.angles[:, :21]
    with pytest.raises(InputError, match=r"angles of shape \(3, 21\) must be finite \(T, 22\)"):
        take.write_take(perf, tmp_path / "t", preset=get_preset("smoke"), seed=0,
                        rng=np.random.default_rng(0), workers=1, progress=False)


def test_a_silently_short_video_is_caught(tmp_path, monkeypatch):
    def short_render(geoms, poses, markers, cameras, out_dir, **kwargs):
        for cam in cameras:  # one frame where six were due, as a full disk would leave
            writer = cv2.VideoWriter(str(out_dir / f"{cam.name}.mp4"),
                                     cv2.VideoWriter_fourcc(*"mp4v"), 30.0, cam.size)
            writer.write(np.zeros((cam.size[1], cam.size[0], 3), np.uint8))
            writer.release()
        return np.zeros((len(cameras),) + markers.shape[:2], dtype=bool)

    monkeypatch.setattr(take, "render_views", short_render)
    with pytest.raises(WorldError, match="cam00.mp4: 1 frames written, expected 6"):
        generate("random", seed=1, out=tmp_path / "t", **TINY)
    assert not (tmp_path / "t").exists() and _leftovers(tmp_path) == []


def test_the_performance_sets_the_dancer_the_studio_and_the_world_card(tmp_path):
    preset = get_preset("smoke").replace(duration_s=0.1, width=48, height=32, n_cameras=1)
    perf = scenarios.get("random").factory(preset, np.random.default_rng(0))
    spec = default_body_spec()
    for j in spec["joints"][1:]:
        j["offset"] = [0.9 * x for x in j["offset"]]
    perf.body_spec = spec
    perf.rig_options = {"radius_m": [2.5, 4.0, 3.0], "heights_m": [0.8, 2.9, 1.7],
                        "fov_deg": [50.0, 75.0, 62.0], "azimuths_deg": [0.0, 100.0, 230.0]}
    perf.card = {"card": "family", "salsa": {"beats": 6}}
    out = take.write_take(perf, tmp_path / "t", preset=preset, seed=7,
                          rng=np.random.default_rng(0), workers=1, progress=False)
    assert json.loads((out / "body.json").read_text()) == spec
    rig = load_take(out).cameras
    assert rig.names == ["cam00", "cam01", "cam02"] and rig[0].size == (48, 32)
    assert np.allclose(rig[1].center, [4.0 * np.cos(np.deg2rad(100.0)),
                                       4.0 * np.sin(np.deg2rad(100.0)), 2.9])
    assert json.loads((out / "take.json").read_text())["cameras"] == rig.names
    world = _world(out)
    assert world["card"] == "family" and world["world"] == perf.card and world["seed"] == 7
    # joints truth is MuJoCo's for the dancer's own proportions
    assert np.allclose(load_truth(out)["joints3d"], Humanoid(Skeleton(spec)).positions(
        perf.angles)[0])
