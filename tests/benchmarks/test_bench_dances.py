import numpy as np
import pytest

from synth_data import dances, music
from synth_data.scenarios import PRESETS
from synth_data.tempo import tempo_curve


@pytest.mark.benchmark(group="world-dance")
@pytest.mark.parametrize("name", ["salsa_train_take", "belly_train_take"])
def test_default_preset_performance(benchmark, name):
    factory = getattr(dances, name)
    perf = benchmark(lambda: factory(PRESETS["default"], np.random.default_rng(0)))
    assert perf.angles.shape == (PRESETS["default"].n_frames, 22)


@pytest.mark.benchmark(group="world-music")
def test_one_minute_of_salsa(benchmark):
    curve = tempo_curve("constant", 185.0, 60.0)
    audio, _ = benchmark(lambda: music.render("salsa", curve, duration_s=60.0, rng=0))
    assert audio.shape == (60 * 16000,)
