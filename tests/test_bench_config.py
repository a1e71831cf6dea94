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
    ({"world": {"music_realism": "hifi"}}, "music_realism = .hifi., expected .studio., .lab."),
    ({"capture": {"apf": {"n_particls": 3}}}, "n_particls"),
    ({"motion": {"n_states": 0}}, r"state counts \[0\] must be integers in 1..40"),
    ({"motion": {"covariance": "diag"}}, r"\[motion\]: unknown keys \['covariance'\]"),
    ({"audio": {"states": 3}}, r"\[audio\]: unknown keys \['states'\]"),
    ({"audio": {"reject_share": 1.5}}, "reject_share = 1.5, expected 0 <= x < 1"),
    ({"motion": {"align": "yes"}}, r"\[motion\]: align = 'yes', expected true or false"),
])
def test_bad_config_is_refused(data, message):
    with pytest.raises(InputError, match=message):
        bench_config_from_dict(data, source="x.toml")


def test_presets_draw_worlds_of_the_family_beside_the_paper_card():
    smoke, default, paper = (get_bench_preset(n) for n in ("smoke", "default", "paper"))
    assert (smoke.worlds, default.worlds, paper.worlds) == (3, 8, 2)
    assert smoke.card == default.card == paper.card == "family"
    assert not smoke.paper_card and default.paper_card and paper.paper_card
    assert paper.train_s == 300.0  # the paper's two 5-minute performances stay
    assert get_bench_preset(smoke) is smoke


def test_bench_worlds_add_the_paper_world_and_refuse_development_seeds():
    import dataclasses

    from dancebench.bench.pipeline import World, bench_worlds

    assert bench_worlds("default", [10000, 10001]) == [
        World(10000, "family", "10000"), World(10001, "family", "10001"),
        World(10000, "paper", "paper")]
    assert bench_worlds("smoke", [10003]) == [World(10003, "family", "10003")]
    assert bench_worlds("default", [10000], paper=False) == [World(10000, "family", "10000")]
    bare = dataclasses.replace(get_bench_preset("default"), card=None)
    assert bench_worlds(bare, [10000]) == [World(10000, None, "10000")]  # no card, no paper
    with pytest.raises(InputError, match="seed 3 is a development seed"):
        bench_worlds("smoke", [3])
    assert bench_worlds("smoke", [3], dev=True) == [World(3, "family", "3")]
    with pytest.raises(InputError, match="each once"):
        bench_worlds("smoke", [10000, 10000])


def test_bench_command_refuses_development_seeds(capsys):
    from dancebench.cli import main

    assert main(["bench", "--preset", "smoke", "--seed", "0", "--out", "unused"]) == 2
    err = capsys.readouterr().err
    assert "seed 0 is a development seed" in err and "--dev" in err
    assert main(["compare", "a.toml", "--seed", "17"]) == 2
    assert "seed 17 is a development seed" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:  # a usage error, when the arguments are parsed
        main(["bench", "--preset", "smoke", "--worlds", "0", "--out", "unused"])
    assert exit_.value.code == 2
    assert "--worlds: '0': expected a whole number >= 1" in capsys.readouterr().err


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
