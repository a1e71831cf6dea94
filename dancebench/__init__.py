"""dancebench: the system under test and the harness.

Stages: :mod:`dancebench.capture` (markers, cameras, annealed particle filter),
:mod:`dancebench.audio` (onsets, tempo, beats, genre), :mod:`dancebench.motion` (figure
HMMs, state selection, synthesis), :mod:`dancebench.animate` (BVH, stick-figure video),
:mod:`dancebench.metrics` (scores against the world's truth) and :mod:`dancebench.bench`
(the end-to-end benchmark). :mod:`dancebench.io` reads a take as a real recording.
"""

__version__ = "0.1.0"
