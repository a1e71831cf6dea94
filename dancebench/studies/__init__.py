"""Experiment drivers: the system measured over worlds built in memory, nothing rendered.

The harness layer between the pure scores of :mod:`dancebench.metrics` and the bench:
each driver builds recordings with their truth from the world (:mod:`synth_data`), runs a
stage of the system on them and scores it. Used by ``scripts/studies/`` and the tests.

- :mod:`~dancebench.studies.beats` -- beat and tempo tracking (ours and librosa's);
- :mod:`~dancebench.studies.genre` -- genre classifiers trained as the bench trains them;
- :mod:`~dancebench.studies.synthesis` -- beat alignment of synthesis.
"""
