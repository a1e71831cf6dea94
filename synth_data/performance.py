"""What a scenario produces before it is written to disk: a performance or a music track.

These two dataclasses are the interface between the choreography and music code
(figures, music, BVH) and the take writer (:mod:`synth_data.take`). Shapes:

- ``angles`` : (T, 22) DoF values per frame at ``fps``, DoF order of the body;
- ``audio`` : (N,) float samples in [-1, 1] at ``sample_rate`` Hz, t = 0 at frame 0;
- ``segments`` : list of ``(figure, genre, start_frame, end_frame)``, end exclusive;
- ``beats`` : (B, 2) rows of ``(time_s, bar_position)``, 1 = downbeat;
- ``tempo`` : (K, 2) rows of ``(time_s, bpm)``, the tempo curve;
- ``genres`` : list of ``(start_s, end_s, genre)``;
- ``keyposes`` : JSON-ready dict, key-pose counts per figure and group and beats per figure;
- ``body_spec`` : the dancer's ``body.json`` dict (``None``: the default body);
- ``rig_options`` : keyword arguments of :func:`synth_data.rig.make_rig` for this take's
  studio (``None``: the preset's rig);
- ``card`` : JSON-ready dict, the world drawn for this seed (written to ``truth/world.json``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Track:
    """Music with its known beats, tempo curve and genre intervals."""

    scenario: str
    audio: np.ndarray
    sample_rate: int
    beats: np.ndarray
    tempo: np.ndarray
    genres: list
    config: dict = field(default_factory=dict)
    card: dict = field(default_factory=dict)


@dataclass
class Performance(Track):
    """A dancer performing to a track: the track plus motion, labels and figure truth."""

    angles: np.ndarray = None
    fps: float = 30.0
    segments: list = field(default_factory=list)
    keyposes: dict = field(default_factory=dict)
    body_spec: dict = None
    rig_options: dict = None

    @property
    def n_frames(self):
        """Number of motion frames T."""
        return int(self.angles.shape[0])
