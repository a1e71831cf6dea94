import numpy as np
import pytest
from motion_fixtures import default_body, make_take

from dancebench.cli import main
from dancebench.errors import InputError
from dancebench.motion.figures import fit_figures, save_figures
from dancebench.motion.pipeline import _genre_runs, load_angles
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.timing import figure_timing


def test_train_needs_one_capture_per_take(capsys):
    assert main(["train", "--take", "a", "--take", "b", "--capture", "c", "--out", "m"]) == 2
    assert "2 --take but 1 --capture" in capsys.readouterr().err
    assert main(["train", "--take", "a", "--capture", "c", "--music", "song.wav",
                 "--out", "m"]) == 2
    assert "expected GENRE=AUDIO" in capsys.readouterr().err


def test_synthesize_names_a_missing_or_foreign_model(tmp_path, capsys):
    wav = tmp_path / "music.wav"
    wav.write_bytes(b"")
    assert main(["synthesize", str(wav), "--model", str(tmp_path / "nomodel"),
                 "--out", str(tmp_path / "out")]) == 2
    assert "nomodel/body.json: body file not found" in capsys.readouterr().err
    # a model trained for another layout is refused before any audio is read
    body = default_body()
    angles, segments, beats = make_take(body, n_reps=2)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = {(f, g): 3 for f in reps for g in ("torso", "upper", "lower")}
    model = tmp_path / "model"
    save_figures(fit_figures(reps, body, states, figure_timing(beats, segments, 30)), body, model)
    spec = body.to_dict()
    other = dict(spec, dofs=[dict(d, name=d["name"] + "_x") for d in spec["dofs"]])
    import json

    (model / "body.json").write_text(json.dumps(other))
    assert main(["synthesize", str(wav), "--model", str(model), "--out",
                 str(tmp_path / "out")]) == 2
    assert "differs from" in capsys.readouterr().err


def test_captured_angles_are_checked(tmp_path):
    with pytest.raises(InputError, match="angles.npy: captured angles not found; run"):
        load_angles(tmp_path, 10, 22)
    np.save(tmp_path / "angles.npy", np.zeros((9, 22)))
    with pytest.raises(InputError, match="shape \\(9, 22\\), the take needs \\(10, 22\\)"):
        load_angles(tmp_path, 10, 22)
    np.save(tmp_path / "angles.npy", np.array([{"a": 1}], dtype=object))
    with pytest.raises(InputError, match="not a plain .npy array"):
        load_angles(tmp_path, 10, 22)


def test_genre_runs_join_consecutive_segments():
    samples = np.arange(160.0)
    segments = [("s", "salsa", 0, 3), ("s", "salsa", 3, 6), ("b", "belly", 6, 9),
                ("s", "salsa", 12, 15)]
    arrays, labels = _genre_runs(samples, 10, segments, fps=1.0)
    assert labels == ["salsa", "belly", "salsa"]
    assert [len(a) for a in arrays] == [60, 30, 30]
    assert arrays[2][0] == 120.0


@pytest.fixture(scope="module")
def world_takes(tmp_path_factory):
    """Two short training takes from the world: audio, segments and noisy angles."""
    import soundfile as sf

    from synth_data.scenarios import get, get_preset

    root = tmp_path_factory.mktemp("world")
    preset = get_preset("smoke").replace(duration_s=12.0)  # 8 s of belly: tempo at 3/2
    takes = {}
    for genre in ("salsa", "belly"):
        perf = get(f"{genre}-train").factory(preset, np.random.default_rng(0))
        sf.write(root / f"{genre}.wav", perf.audio, perf.sample_rate, subtype="PCM_16")
        (root / f"{genre}-capture").mkdir()
        noisy = perf.angles + np.random.default_rng(1).normal(0, 0.01, perf.angles.shape)
        np.save(root / f"{genre}-capture" / "angles.npy", noisy)
        takes[genre] = (perf, root / f"{genre}.wav")
    mixed = get("mixed").factory(preset.replace(duration_s=10.0), np.random.default_rng(2))
    sf.write(root / "mixed.wav", mixed.audio, mixed.sample_rate, subtype="PCM_16")
    music = get("belly-music").factory(preset.replace(duration_s=6.0), np.random.default_rng(0))
    sf.write(root / "belly-music.wav", music.audio, music.sample_rate, subtype="PCM_16")
    return root, takes


@pytest.mark.smoke
def test_train_and_synthesize_end_to_end(world_takes, monkeypatch, tmp_path):
    pytest.importorskip("dancebench.audio.genre")  # the audio stage's classifier
    import json
    from types import SimpleNamespace

    import dancebench.io

    root, takes = world_takes
    body = default_body()

    def fake_load_take(path, **options):  # a take as dancebench.io presents it, no videos
        perf, wav = takes[path]
        return SimpleNamespace(body=body, segments=perf.segments, n_frames=len(perf.angles),
                               fps=perf.fps, audio_path=wav)

    monkeypatch.setattr(dancebench.io, "load_take", fake_load_take)
    model = tmp_path / "model"
    assert main(["train", "--take", "salsa", "--capture", str(root / "salsa-capture"),
                 "--take", "belly", "--capture", str(root / "belly-capture"),
                 "--music", f"belly={root / 'belly-music.wav'}",
                 "--out", str(model), "--max-states", "5", "--quiet"]) == 0
    summary = json.loads((model / "model.json").read_text())
    assert summary["music"] == [{"genre": "belly", "audio": str(root / "belly-music.wav")}]
    assert summary["figures"]["salsa"]["beats"] == 8 and summary["figures"]["belly"]["beats"] == 3
    assert abs(summary["figures"]["salsa"]["bpm"] / takes["salsa"][0].config["bpm"] - 1) < 0.02
    assert sorted(p.name for p in model.iterdir()) == [
        ".dancebench", "body.json", "figures.json", "figures.npz", "genre", "model.json",
        "selection.json", "states.png"]
    out = tmp_path / "dance"
    assert main(["synthesize", str(root / "mixed.wav"), "--model", str(model),
                 "--out", str(out), "--quiet"]) == 0
    motion = np.load(out / "motion.npy")
    assert motion.shape == (300, 22)
    assert (out / "timeline.csv").read_text().startswith("start_s,end_s,figure,genre,bpm\n")
    assert (out / "motion.bvh").read_text().startswith("HIERARCHY")
    assert (out / "animation.mp4").stat().st_size > 10_000
