"""Beat alignment of synthesis against the dancers' own, on world takes without rendering.

Offers :func:`measure_beat_alignment` (the numbers of
``docs/decisions/0007-synthesis-path-and-alignment.md``).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from dancebench.body import GROUPS, Body
from dancebench.metrics.beat_alignment import beat_align
from dancebench.metrics.synthesis import PAPER
from dancebench.motion.figures import fit_figures
from dancebench.motion.kinematics import motion_beats
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.synthesis import synthesize
from dancebench.motion.timing import figure_timing
from synth_data.bodies import default_body_spec
from synth_data.scenarios import build


def measure_beat_alignment(*, seeds=range(8), preset="default", angle_noise=0.02, align=True):
    """Beat Align Score of synthesis beside the dancers' own, on world takes and tracks.

    For each seed and genre, figures are learnt (:func:`~dancebench.motion.figures.fit_figures`,
    the paper's state counts, :data:`PAPER`) from the ``{genre}-train`` take's angles plus
    Gaussian noise of ``angle_noise`` rad or m (a stand-in for capture, so that no video
    needs rendering) and its true beats; the avatar then dances to the ``{genre}-test``
    track's true beats. Scenarios are built in memory as ``dancebench generate`` seeds them.

    Parameters
    ----------
    seeds : sequence of int
        Root seeds.
    preset : str
        World preset of the takes.
    angle_noise : float
        Standard deviation of the noise added to the training angles.
    align : bool
        Beat alignment of the synthesis (:func:`~dancebench.motion.synthesis.synthesize`).

    Returns
    -------
    rows : list of OrderedDict
        Per seed and genre: ``genre``, ``seed``, the harmonic-mean BAS of the training
        take's true motion (``truth``) and of the synthesis (``synthesis``), and the
        largest frame-to-frame step of the synthesis (rad or m).
    """
    body = Body(default_body_spec(), source="default body")
    rows = []
    for seed in seeds:
        for genre in ("salsa", "belly"):
            take, track = (build(f"{genre}-{split}", preset=preset, seed=seed)
                           for split in ("train", "test"))
            noise = np.random.default_rng([int(seed), 1]).normal(0.0, angle_noise,
                                                                 take.angles.shape)
            reps = merge_repetitions([(repetitions(take.angles + noise, take.segments), "take")])
            name = take.segments[0][0]
            figures = fit_figures(reps, body, {(name, g): PAPER[genre][g] for g in GROUPS},
                                  figure_timing(take.beats[:, 0], take.segments, take.fps))
            duration = track.n_frames / track.fps
            syn = synthesize(figures, body, track.beats[:, 0], [(0.0, duration, genre)],
                             duration, fps=track.fps, align=align)
            truth = beat_align(take.beats[:, 0], motion_beats(body.fk(take.angles), take.fps))
            ours = beat_align(track.beats[:, 0], motion_beats(body.fk(syn.motion), track.fps))
            rows.append(OrderedDict([
                ("genre", genre), ("seed", int(seed)), ("truth", truth["harmonic_mean"]),
                ("synthesis", ours["harmonic_mean"]),
                ("max_step", float(np.abs(np.diff(syn.motion, axis=0)).max()))]))
    return rows
