import numpy as np
import pytest

from dancebench.errors import InputError
from dancebench.metrics import detection

#: Slots 0 and 1 share a colour (left and right); slot 2 has its own.
COLOUR = np.array([0, 0, 1])


def _truth(C=2, T=4):
    rng = np.random.default_rng(0)
    uv = rng.uniform(20, 300, (C, T, 3, 2))
    return uv, np.ones((C, T, 3), dtype=bool)


def test_perfect_detections_score_one():
    uv, vis = _truth()
    s = detection.evaluate(uv, vis, uv, COLOUR)
    assert s["recall"] == 1.0 and s["precision"] == 1.0 and s["px_error_median"] == 0.0
    assert s["n_visible"] == 24 and s["n_detections"] == 24 and s["n_ignored"] == 0


def test_shared_colour_slots_are_matched_in_either_order():
    uv, vis = _truth()
    est = uv[:, :, [1, 0, 2]] + [3.0, 4.0]          # left and right swapped, 5 px off
    s = detection.evaluate(uv, vis, est, COLOUR)
    assert s["recall"] == 1.0 and s["precision"] == 1.0
    assert np.isclose(s["px_error_median"], 5.0)
    # the same swap across colours is two misses and two false alarms per frame
    wrong = uv[:, :, [2, 1, 0]]
    s = detection.evaluate(uv, vis, wrong, COLOUR, tolerance_px=1.0)
    assert np.isclose(s["recall"], 1 / 3) and np.isclose(s["precision"], 1 / 3)


def test_misses_false_alarms_and_tolerance_known_answer():
    uv, vis = _truth(C=1, T=2)
    est = uv.copy()
    est[0, 0, 2] = np.nan                           # a miss
    est[0, 1, 0] += [6.0, 0.0]                      # beyond 5 px: a miss and a false alarm
    s = detection.evaluate(uv, vis, est, COLOUR)
    assert np.isclose(s["recall"], 4 / 6) and np.isclose(s["precision"], 4 / 5)
    s = detection.evaluate(uv, vis, est, COLOUR, tolerance_px=6.5)
    assert np.isclose(s["recall"], 5 / 6) and s["precision"] == 1.0
    assert np.isclose(s["px_error_p95"], 0.8 * 6.0)  # linear 95th percentile of 0,0,0,0,6


def test_detection_of_an_occluded_marker_is_ignored():
    uv, vis = _truth(C=1, T=1)
    vis[0, 0, 2] = False                            # occluded, yet found where it is
    s = detection.evaluate(uv, vis, uv, COLOUR)
    assert s["recall"] == 1.0 and s["precision"] == 1.0 and s["n_ignored"] == 1
    est = uv.copy()
    est[0, 0, 2] += 50.0                            # far from every marker: a false alarm
    s = detection.evaluate(uv, vis, est, COLOUR)
    assert s["n_ignored"] == 0 and np.isclose(s["precision"], 2 / 3)


def test_degenerate_inputs_give_nan():
    uv, vis = _truth(C=1, T=1)
    none = np.full_like(uv, np.nan)
    s = detection.evaluate(uv, vis, none, COLOUR)
    assert s["recall"] == 0.0 and np.isnan(s["precision"]) and np.isnan(s["px_error_median"])
    s = detection.evaluate(uv, np.zeros_like(vis), none, COLOUR)
    assert np.isnan(s["recall"]) and np.isnan(s["precision"])


def test_bad_input_is_named():
    uv, vis = _truth()
    with pytest.raises(InputError, match="do not match the true projections"):
        detection.evaluate(uv, vis, uv[:, :3], COLOUR)
    with pytest.raises(InputError, match="visibility of shape"):
        detection.evaluate(uv, vis[:1], uv, COLOUR)
    with pytest.raises(InputError, match="2 slot colours for 3 markers"):
        detection.evaluate(uv, vis, uv, COLOUR[:2])
    with pytest.raises(InputError, match="with T >= 1"):
        detection.evaluate(uv[:, :0], vis[:, :0], uv[:, :0], COLOUR)
    bad = uv.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(InputError, match="visible marker 0 is not finite \\(camera 1, frame 2\\)"):
        detection.evaluate(bad, vis, uv, COLOUR)
    with pytest.raises(InputError, match="must be positive"):
        detection.evaluate(uv, vis, uv, COLOUR, tolerance_px=0)
