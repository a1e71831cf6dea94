import json
import shutil

import pytest

from dancebench.cli import main
from dancebench.errors import TakeError
from dancebench.metrics.truth import load_truth, load_world
from synth_data.scenarios import generate

WORLD = {"schema": 1, "generator": {"package": "synth_data", "version": "0"},
         "scenario": "random", "card": "family", "preset": {"fps": 30.0}, "seed": 2,
         "config": {"bpm": 120.0}, "world": {}}


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return generate("random", preset="smoke", seed=2, out=tmp_path_factory.mktemp("truth") / "t",
                    workers=1, progress=False, duration_s=0.2, width=64, height=48,
                    n_cameras=2)


@pytest.fixture
def copy(source, tmp_path):
    return shutil.copytree(source, tmp_path / "take")


def test_load_world_reads_the_generator_record(copy):
    world = load_world(copy)  # as the generator wrote it
    assert (world["scenario"], world["seed"]) == ("random", 2) and "tempo_bpm" in world["config"]
    (copy / "truth" / "world.json").write_text(json.dumps(WORLD))
    assert load_world(copy)["config"]["bpm"] == 120.0
    assert load_world(copy / "truth")["seed"] == 2


def test_load_world_problems_are_named(copy):
    (copy / "truth" / "world.json").unlink()
    with pytest.raises(TakeError, match="world.json: missing; takes written before"):
        load_world(copy)
    (copy / "truth" / "world.json").write_text("{")
    with pytest.raises(TakeError, match="world.json: not valid JSON"):
        load_world(copy)
    (copy / "truth" / "world.json").write_text(json.dumps({"scenario": "random"}))
    with pytest.raises(TakeError, match=r"lacks \['seed', 'config'\]"):
        load_world(copy)


def test_a_take_without_truth_cannot_be_scored(copy, tmp_path, capsys):
    shutil.rmtree(copy / "truth")
    for read in (load_truth, load_world):
        with pytest.raises(TakeError, match="truth: missing; scoring compares with the world's"):
            read(copy)
    for argv in (["score", "capture", str(copy), str(tmp_path / "capture")],
                 ["score", "audio", str(copy), str(tmp_path / "analysis")],
                 ["score", "synthesis", str(copy), str(tmp_path / "dance"), "--model",
                  str(tmp_path / "model")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("dancebench score: error:")
        assert "truth: missing" in err and "only takes and tracks simulated by" in err
