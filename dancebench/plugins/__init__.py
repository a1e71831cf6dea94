"""Plugins: users' trackers, beat trackers, genre classifiers and dance models, and the field's.

The bench scores the system's stages against the world's truth; a plugin is a peer of
one stage that the bench scores the same way, beside ours (docs/plugins.md).

- :mod:`~dancebench.plugins.base` -- the four interfaces (:class:`Tracker`,
  :class:`BeatTracker`, :class:`GenreClassifier`, :class:`DanceModel`), the output checks
  and :class:`PluginError`;
- :mod:`~dancebench.plugins.registry` -- where plugins come from: the shipped peers,
  Python entry points, command templates of a bench config;
- :mod:`~dancebench.plugins.run` -- running them in a child process with a timeout,
  their outputs checked (:mod:`~dancebench.plugins.worker` is the child of a Python
  plugin);
- :mod:`~dancebench.plugins.beats` and :mod:`~dancebench.plugins.anipose` -- the shipped
  peers: librosa's and essentia's beat trackers, aniposelib's triangulation.

This is harness code: the system under test imports none of it (import-linter contract).
"""

from dancebench.plugins.base import (
    Beats,
    BeatTracker,
    DanceModel,
    GenreClassifier,
    Outcome,
    PluginError,
    Tracker,
)

__all__ = ["BeatTracker", "Beats", "DanceModel", "GenreClassifier", "Outcome", "PluginError",
           "Tracker"]
