import numpy as np
import pytest

from dancebench.errors import InputError
from dancebench.motion.kinematics import beat_warp, motion_beats

FPS = 30.0
#: Kinematic beats of a clean sinusoid are found within one frame.
BEAT_TOL_S = 1 / FPS


def test_motion_beats_of_a_sinusoid():
    t = np.arange(int(6 * FPS)) / FPS
    f = 1.0  # Hz: speed minima at the turning points t = 0.25 + k / 2
    positions = np.zeros((len(t), 2, 3))
    positions[:, :, 0] = np.sin(2 * np.pi * f * t)[:, None] * [1.0, 0.5]
    beats = motion_beats(positions, FPS)
    expected = 0.25 + np.arange(12) / 2
    expected = expected[(expected > 0.1) & (expected < 5.9)]
    assert len(beats) == len(expected)
    assert np.abs(beats - expected).max() <= BEAT_TOL_S
    with pytest.raises(InputError, match="not \\(T >= 3, J, 3\\)"):
        motion_beats(np.zeros((10, 3)), FPS)


def test_beat_warp_moves_near_kinematic_beats_onto_the_beats_only():
    music = np.arange(0.5, 10.0, 0.5)  # 120 BPM
    near = music[::2] + 0.06           # within a quarter beat (0.125 s): moved
    off_beat = music[1::2] + 0.2       # 0.4 beat off: left alone at reach 0.25 ...
    kinematic = np.sort(np.r_[near, off_beat])
    warp = beat_warp(kinematic, music, 10.0, reach=0.25)
    assert np.allclose(warp(music[::2]), near)  # the motion at a beat is that of its kin. beat
    assert not np.isclose(warp(music[1::2]), off_beat).any()
    # ... and moved onto its beat at the default, half a beat
    assert np.allclose(beat_warp(kinematic, music, 10.0)(music[1::2]), off_beat)
    t = np.linspace(0.0, 10.0, 2001)
    assert warp(0.0) == 0.0 and np.isclose(warp(10.0), 10.0)
    rate = np.diff(warp(t)) / np.diff(t)
    assert rate.min() > 0  # never backwards ...
    assert 1 / 1.5 - 0.1 < rate.min() and rate.max() < 1.5 + 0.1  # ... nor much faster


def test_beat_warp_refuses_anchors_that_would_rush_or_stall_the_motion():
    music = np.array([1.0, 1.5, 2.0])
    # 1.0 -> 1.1 is taken; 1.5 -> 1.3 would then play 0.2 s of motion in 0.5 s
    warp = beat_warp([1.1, 1.3], music, 3.0, reach=0.5, max_rate=1.5)
    assert np.isclose(warp(1.0), 1.1)
    assert not np.isclose(warp(1.5), 1.3)
    # no kinematic beats, or no music beats: the identity
    t = np.linspace(0, 3, 31)
    assert np.allclose(beat_warp([], music, 3.0)(t), t)
    assert np.allclose(beat_warp([1.0], [], 3.0)(t), t)
