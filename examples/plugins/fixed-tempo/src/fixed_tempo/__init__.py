"""A beat tracker that hears nothing: a beat every 60 / BPM seconds from the first sample.

The smallest dancebench beat-tracker plugin, to copy: subclass
``dancebench.plugins.BeatTracker``, return ``dancebench.plugins.Beats`` from ``beats``,
list the class under the entry-point group ``dancebench.beat_trackers``. It is the
floor a real tracker must beat (any clip at 120 BPM with a beat at 0 scores well).
"""

import numpy as np

from dancebench.plugins import Beats, BeatTracker


class FixedTempo(BeatTracker):
    """Beats at a fixed tempo, whatever the audio."""

    name = "fixed-tempo"
    BPM = 120.0

    def beats(self, samples, sr):
        """Beats every ``60 / BPM`` s over the clip."""
        duration = len(samples) / sr
        return Beats(np.arange(0.0, duration, 60.0 / self.BPM), self.BPM)
