"""The whole benchmark on the smoke preset: it runs, reports, and is reproducible."""

import json
import shutil
from pathlib import Path

import pytest

from dancebench.bench.executor import make_executor
from dancebench.bench.pipeline import run_bench

pytestmark = pytest.mark.smoke

#: The repository's stage cache: `.ci/run`'s smoke bench after the tests reuses it.
REPO_CACHE = Path(__file__).resolve().parent.parent / ".cache" / "bench"


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke1")
    with make_executor("local", workers=2, progress=False) as ex:
        metrics = run_bench("smoke", 0, out, cache_root=REPO_CACHE, executor=ex,
                            say=lambda msg: None)
    return out, metrics


def test_report_has_every_stage(first_run):
    out, metrics = first_run
    md = (out / "report.md").read_text()
    for section in ("## Tracking", "## Tempo, beats and genre",
                    "## Motion models (paper reproduction)", "## Synthesis", "## Environment"):
        assert section in md
    for prefix in ("tracking.salsa-test.apf.", "tracking.belly-test.triangulate.",
                   "audio.tempo-ramp.", "audio.mixed.librosa.", "genre.mixed.",
                   "motion.salsa.", "synthesis.tempo-ramp."):
        assert any(k.startswith(prefix) for k in metrics), prefix
    for png in ("figure3_beats.png", "figure4_states.png", "tracking_salsa-test.png",
                "tempo_ramp.png", "genre_mixed.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert "data:image/png;base64," in (out / "report.html").read_text()
    env = json.loads((out / "environment.json").read_text())
    assert set(env["stages"]) == {"generate", "capture", "train", "audio", "synthesize",
                                  "score"}


def test_same_seed_same_metrics(first_run, tmp_path):
    """Every system stage recomputed from scratch on the same world gives the same numbers."""
    out, _ = first_run
    cache = tmp_path / "cache"
    shutil.copytree(REPO_CACHE / "generate", cache / "generate")
    with make_executor("serial", progress=False) as ex:
        run_bench("smoke", 0, tmp_path / "again", cache_root=cache, executor=ex,
                  say=lambda msg: None)
    assert sorted(p.name for p in (cache / "capture").iterdir()) != []
    assert (tmp_path / "again" / "metrics.json").read_bytes() == \
        (out / "metrics.json").read_bytes()
