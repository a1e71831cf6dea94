import pytest

from dancebench.bench.config import (
    BenchConfig,
    bench_config_from_dict,
    get_bench_preset,
    load_bench_config,
)
from dancebench.errors import InputError, UnknownNameError


def test_config_file_overrides_stage_settings(tmp_path):
    path = tmp_path / "four.toml"
    path.write_text('[world]\nn_cameras = 4\n[capture.apf]\nn_particles = 100\n')
    cfg = load_bench_config(path)
    assert cfg.name == "four" and cfg.world == {"n_cameras": 4}
    assert cfg.capture.apf.n_particles == 100
    assert cfg.hash != BenchConfig().hash


@pytest.mark.parametrize("data, message", [
    ({"wrold": {}}, r"unknown tables or keys \['wrold'\]"),
    ({"world": {"cameras": 3}}, r"\[world\]: unknown keys \['cameras'\]"),
    ({"world": {"marker_dropout": 1.5}}, "marker_dropout = 1.5, expected 0 <= x < 1"),
    ({"capture": {"apf": {"n_particls": 3}}}, "n_particls"),
    ({"motion": {"n_states": 0}}, r"state counts \[0\] must be integers in 1..40"),
    ({"motion": {"covariance": "diag"}}, r"\[motion\]: unknown keys \['covariance'\]"),
    ({"audio": {"states": 3}}, r"\[audio\]: unknown keys \['states'\]"),
    ({"motion": {"align": "yes"}}, r"\[motion\]: align = 'yes', expected true or false"),
])
def test_bad_config_is_refused(data, message):
    with pytest.raises(InputError, match=message):
        bench_config_from_dict(data, source="x.toml")


def test_unknown_preset_lists_known():
    with pytest.raises(UnknownNameError, match="known: default, paper, smoke"):
        get_bench_preset("huge")


def test_every_shipped_config_parses():
    from pathlib import Path

    import dancebench

    folder = Path(dancebench.__file__).parent / "configs"
    configs = [load_bench_config(p) for p in sorted(folder.glob("bench-*.toml"))]
    assert len(configs) >= 8
    assert len({c.hash for c in configs}) == len(configs)  # each one changes something
