from pathlib import Path

import pytest

from dancebench.capture.config import CaptureConfig, config_from_dict, load_config
from dancebench.errors import InputError

CONFIGS = Path(__file__).resolve().parents[1] / "dancebench" / "configs"


def test_defaults_and_example_files():
    assert load_config() == CaptureConfig()
    assert load_config(CONFIGS / "capture-default.toml") == CaptureConfig()
    assert load_config(CONFIGS / "capture-triangulate.toml").tracker == "triangulate"
    four = load_config(CONFIGS / "capture-4cams.toml")
    assert len(four.cameras) == 4


def test_partial_tables_override_defaults(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('seed = 3\n[apf]\nn_particles = 50\nsurvival = 0.6\n'
                    '[likelihood]\nvariant = "reprojection"\n')
    cfg = load_config(path, tracker="triangulate")
    assert (cfg.seed, cfg.apf.n_particles, cfg.apf.survival) == (3, 50, 0.6)
    assert cfg.apf.n_layers == CaptureConfig().apf.n_layers
    assert cfg.likelihood.variant == "reprojection"
    assert cfg.tracker == "triangulate"
    assert config_from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize("data, message", [
    ({"particles": 10}, r"unknown keys \['particles'\]"),
    ({"apf": {"n_particle": 10}}, r"\[apf\]: unknown keys \['n_particle'\]"),
    ({"apf": {"n_particles": 2.5}}, "n_particles = 2.5, expected an integer"),
    ({"apf": {"n_particles": -4}}, "n_particles = -4 out of range, expected a finite number > 0"),
    ({"apf": {"survival": 1.5}}, "survival = 1.5 out of range, expected a finite number > 0 "
                                 "and < 1.0"),
    ({"apf": {"estimate": "median"}}, r"\[apf\]: estimate 'median' not one of"),
    ({"apf": {"partitioned": "yes"}}, "partitioned = 'yes', expected true or false"),
    ({"likelihood": {"epipolar_weight": -1}}, "epipolar_weight = -1.0 out of range, "
                                              "expected a finite number >= 0"),
    ({"apf": {"velocity": 1e308}}, "velocity = 1e\\+308 out of range, expected a finite number "
                                   ">= 0 and <= 1"),
    ({"apf": {"sigma_torso_rad": float("inf")}}, "sigma_torso_rad = inf out of range"),
    ({"apf": {"sigma_upper_rad": 4.0}}, "sigma_upper_rad = 4.0 out of range, expected a "
                                        r"finite number > 0 and <= 3.14159"),
    ({"likelihood": {"sigma_reprojection_px": float("nan")}}, "sigma_reprojection_px = nan"),
    ({"triangulate": {"refit_m": float("inf")}}, "refit_m = inf out of range"),
    ({"tracker": "kalman"}, "tracker = 'kalman', expected one of"),
    ({"cameras": "cam00"}, "expected a list of camera names"),
    ({"seed": -1}, "expected a non-negative integer"),
    ({"detector": 3}, "expected a table of settings"),
])
def test_bad_values_are_named(data, message):
    with pytest.raises(InputError, match=message):
        config_from_dict(data, source="my.toml")


def test_bad_files_are_named(tmp_path):
    with pytest.raises(InputError, match="capture config not found"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[apf\n")
    with pytest.raises(InputError, match="bad.toml: not valid TOML"):
        load_config(bad)
