"""The whole benchmark on a tiny preset of two worlds: it runs, reports, and is reproducible."""

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from dancebench.bench.config import BenchConfig, get_bench_preset
from dancebench.bench.executor import make_executor
from dancebench.bench.pipeline import run_bench

pytestmark = pytest.mark.smoke

#: A stage cache of the tests in the repository (a re-run of the tests reuses the worlds).
REPO_CACHE = Path(__file__).resolve().parent.parent / ".cache" / "bench-test"
#: Two family worlds of short takes at 64x48 seen by two cameras: every stage runs, quickly.
TINY = dataclasses.replace(get_bench_preset("smoke"), name="tiny", train_s=13.0, test_s=3.0,
                           track_s=4.0, music=1, music_s=3.0, worlds=2, card="family",
                           paper_card=False)
CONFIG = BenchConfig(name="tiny", world={"width": 64, "height": 48, "n_cameras": 2})
SEEDS = [10000, 10001]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke1")
    with make_executor("local", workers=2, progress=False) as ex:
        metrics = run_bench(TINY, SEEDS, out, config=CONFIG, cache_root=REPO_CACHE,
                            executor=ex, say=lambda msg: None)
    return out, metrics


def test_report_has_every_stage_of_every_world(first_run):
    out, metrics = first_run
    md = (out / "report.md").read_text()
    for section in ("## Distributions over the worlds", "## World 10000 (seed 10000)",
                    "## World 10001 (seed 10001)", "## Environment"):
        assert section in md
    for seed in SEEDS:
        world = (out / "worlds" / str(seed) / "report.md").read_text()
        for section in ("## Tracking", "## Tempo, beats and genre",
                        "## Motion models (paper reproduction)", "## Synthesis"):
            assert section in world
        for png in ("figure3_beats.png", "figure4_states.png", "tracking_salsa-test.png",
                    "genre_mixed.png", "stills.png"):
            assert (out / "worlds" / str(seed) / png).read_bytes()[:4] == b"\x89PNG"
    for prefix in ("tracking.salsa-test.apf.", "tracking.belly-test.triangulate.",
                   "audio.tempo-ramp.", "audio.mixed.librosa.", "genre.mixed.",
                   "motion.salsa.", "synthesis.tempo-ramp."):
        assert any(k.startswith(prefix) for k in metrics), prefix
    assert "data:image/png;base64," in (out / "worlds" / "10000" / "report.html").read_text()
    env = json.loads((out / "environment.json").read_text())
    assert set(env["stages"]) == {"generate", "capture", "train", "audio", "plugins",
                                  "synthesize", "score"}
    assert "librosa" in env["plugins"]["run"]  # librosa is a dependency: always a peer
    assert env["worlds"] == ["10000", "10001"] and env["peak_mb"] > 0


def test_metrics_are_the_mean_over_the_worlds(first_run):
    out, metrics = first_run
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["schema"] == 2 and doc["seeds"] == SEEDS and doc["preset"] == "tiny"
    assert list(doc["worlds"]) == ["10000", "10001"] and "paper" not in doc
    assert doc["metrics"] == metrics
    name = "tracking.salsa-test.apf.mpjpe_mm"
    values = [doc["worlds"][w][name] for w in doc["worlds"]]
    assert values[0] != values[1]  # two different worlds
    assert metrics[name] == pytest.approx(np.mean(values))


def test_same_seeds_same_metrics(first_run, tmp_path):
    """Every system stage recomputed from scratch on the same worlds gives the same numbers."""
    out, _ = first_run
    cache = tmp_path / "cache"
    shutil.copytree(REPO_CACHE / "generate", cache / "generate")
    with make_executor("serial", progress=False) as ex:
        run_bench(TINY, SEEDS, tmp_path / "again", config=CONFIG, cache_root=cache,
                  executor=ex, say=lambda msg: None)
    assert sorted(p.name for p in (cache / "capture").iterdir()) != []
    assert (tmp_path / "again" / "metrics.json").read_bytes() == \
        (out / "metrics.json").read_bytes()
