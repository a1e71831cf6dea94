import subprocess
import sys

import pytest

from dancebench.bench import cache as cache_module
from dancebench.bench.cache import STAGE_CODE, StageCache, stage_key
from dancebench.outdir import MARKER


def _writer(text, calls):
    def build(d):
        calls.append(text)
        (d / "out.txt").write_text(text)
        (d / "sub").mkdir()
        (d / "sub" / "a.bin").write_bytes(b"\x00\x01")
    return build


def test_key_depends_on_every_part():
    base = stage_key("capture", take="abc", config={"particles": 200})
    assert base == stage_key("capture", config={"particles": 200}, take="abc")
    assert base != stage_key("capture", take="abc", config={"particles": 201})
    assert base != stage_key("audio", take="abc", config={"particles": 200})


def test_editing_a_package_rekeys_only_the_stages_that_run_it(monkeypatch):
    before = {stage: stage_key(stage, x=1) for stage in STAGE_CODE}
    real = cache_module.code_fingerprint

    def edited(sources):  # as if a file of dancebench/motion had changed
        return real(sources) + ("!" if "dancebench/motion" in sources else "")

    monkeypatch.setattr(cache_module, "code_fingerprint", edited)
    changed = {stage for stage in STAGE_CODE if stage_key(stage, x=1) != before[stage]}
    assert changed == {"train", "synthesize"}
    with pytest.raises(KeyError, match="no code fingerprint"):
        stage_key("dance", x=1)


def test_hit_miss_corrupt_and_fresh(tmp_path):
    calls, logs = [], []
    cache = StageCache(tmp_path, log=logs.append)
    entry = cache.run("gen", "k1", _writer("hello", calls))
    assert (entry / "out.txt").read_text() == "hello" and calls == ["hello"]
    assert cache.run("gen", "k1", _writer("hello", calls)) == entry and calls == ["hello"]
    (entry / "sub" / "a.bin").write_bytes(b"tampered")
    cache.run("gen", "k1", _writer("hello", calls))
    assert calls == ["hello", "hello"] and "does not match its recorded sha256" in logs[0]
    assert (entry / "sub" / "a.bin").read_bytes() == b"\x00\x01"
    StageCache(tmp_path, fresh=True).run("gen", "k1", _writer("again", calls))
    assert (entry / "out.txt").read_text() == "again"


def test_failed_build_leaves_nothing(tmp_path):
    cache = StageCache(tmp_path)

    def broken(d):
        (d / "half.txt").write_text("partial")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        cache.run("gen", "k2", broken)
    assert not cache.path("gen", "k2").exists()
    assert list((tmp_path / "gen").iterdir()) == []


def test_leftovers_of_a_killed_build_are_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    stale = tmp_path / "gen" / f".k3.tmp-{int(dead.stdout)}-deadbeef"
    stale.mkdir(parents=True)
    (stale / "half.txt").write_text("partial")
    (stale / MARKER).write_text("{}")
    StageCache(tmp_path).run("gen", "k3", _writer("whole", []))
    assert sorted(p.name for p in (tmp_path / "gen").iterdir()) == ["k3"]
    assert (tmp_path / "gen" / "k3" / MARKER).is_file()


def test_code_fingerprint_covers_shaders_and_configs(tmp_path, monkeypatch):
    import dancebench

    (tmp_path / "dancebench").mkdir()
    monkeypatch.setattr(dancebench, "__file__", str(tmp_path / "dancebench" / "__init__.py"))
    world = tmp_path / "world"
    world.mkdir()
    (world / "a.py").write_text("x = 1\n")
    (world / "mesh.frag").write_text("void main() {}\n")
    (world / "notes.txt").write_text("not code\n")
    before = cache_module.code_fingerprint(["world"])
    (world / "notes.txt").write_text("still not code\n")
    assert cache_module.code_fingerprint(["world"]) == before
    (world / "mesh.frag").write_text("void main() { discard; }\n")
    assert cache_module.code_fingerprint(["world"]) != before


def test_every_stage_source_exists():
    """A module moved or split without updating STAGE_CODE would go unhashed."""
    for stage, sources in STAGE_CODE.items():
        assert cache_module.code_fingerprint(sources), stage
