import numpy as np
import pytest
from motion_fixtures import FIGURES, default_body, make_take

from dancebench.errors import InputError
from dancebench.motion.figures import merge_repetitions, repetitions
from dancebench.motion.selection import plot_sweeps, saturation_point, select_states, sweep

#: The selected count must lie this close to the planted key-pose count (issue target).
STATE_TOL = 2


def test_saturation_rule_known_answer():
    states = np.arange(2, 8)
    curve = np.array([0.0, 5.0, 7.0, 9.0, 9.5, 10.0])  # gain 10; 80 % reached at n = 5
    assert saturation_point(states, curve) == 5
    assert saturation_point(states, curve, fraction=1.0) == 7
    assert saturation_point(states, np.full(6, 3.0)) == 2  # flat curve
    assert saturation_point(states, np.r_[curve[:5], np.nan]) == 5  # NaN = skipped count
    with pytest.raises(InputError, match="fraction 1.5 is not in \\(0, 1\\]"):
        saturation_point(states, curve, fraction=1.5)
    with pytest.raises(InputError, match="no finite log-likelihood"):
        saturation_point(states, np.full(6, np.nan))


@pytest.mark.smoke
def test_sweep_recovers_planted_key_pose_count(tmp_path):
    body = default_body()
    angles, segments, _ = make_take(body, figures=("belly_hips",), n_reps=10, noise=0.01)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = range(2, 13)
    chosen, curves = select_states(reps, body, states=states)
    planted = FIGURES["belly_hips"][3]["upper"]
    assert abs(chosen["belly_hips", "upper"] - planted) <= STATE_TOL
    curve = curves["belly_hips", "upper"]
    assert curve[-1] > curve[0]  # more states never fit the training data worse here
    plot_sweeps(list(states), curves, chosen, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 1000


def test_sweep_skips_counts_above_the_shortest_repetition():
    rng = np.random.default_rng(0)
    seqs = [rng.normal(size=(4, 2)), rng.normal(size=(6, 2))]
    curve = sweep(seqs, states=(2, 3, 5))
    assert np.isfinite(curve[:2]).all() and np.isnan(curve[2])
