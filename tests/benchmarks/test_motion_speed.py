import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the motion fixtures

from motion_fixtures import default_body, make_take  # noqa: E402

from dancebench.animate.bvh import bvh_text  # noqa: E402
from dancebench.motion.figures import fit_figures  # noqa: E402
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.selection import select_states  # noqa: E402
from dancebench.motion.synthesis import synthesize  # noqa: E402
from dancebench.motion.timing import figure_timing  # noqa: E402

FIGURE_STATES = {("salsa_basic", "torso"): 14, ("salsa_basic", "upper"): 12,
                 ("salsa_basic", "lower"): 13, ("belly_hips", "torso"): 5,
                 ("belly_hips", "upper"): 8, ("belly_hips", "lower"): 6}


@pytest.fixture(scope="module")
def trained():
    body = default_body()
    angles, segments, beats = make_take(body, n_reps=7)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    return body, reps, fit_figures(reps, body, FIGURE_STATES, figure_timing(beats, segments, 30))


@pytest.mark.benchmark(group="motion-synthesis")
def test_synthesise_a_minute(benchmark, trained):
    body, _, figures = trained
    beats = np.arange(0.4, 60.0, 60 / 180)
    windows = [(s, s + 3.0, "salsa" if s < 30 else "belly") for s in np.arange(0, 57, 0.5)]
    syn = benchmark(lambda: synthesize(figures, body, beats, windows, 60.0))
    assert syn.motion.shape == (1800, 22)


@pytest.mark.benchmark(group="motion-synthesis")
def test_bvh_of_a_minute(benchmark, trained):
    body = trained[0]
    motion = np.repeat(body.rest_pose()[None], 1800, axis=0)
    text = benchmark(lambda: bvh_text(body, motion, 30.0))
    assert text.count("\n") > 1800


@pytest.mark.benchmark(group="motion-training")
def test_state_sweep_of_one_figure(benchmark, trained):
    body, reps, _ = trained
    belly = {"belly_hips": (reps["belly_hips"][0], reps["belly_hips"][1][:4])}
    chosen, _ = benchmark.pedantic(lambda: select_states(belly, body), rounds=1, iterations=1)
    assert len(chosen) == 3
