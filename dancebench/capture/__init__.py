"""Capture: marker detection, camera geometry and pose tracking from the videos alone.

- :mod:`~dancebench.capture.markers` -- CbCr colour-marker detection, the detections container;
- :mod:`~dancebench.capture.cameras` -- cameras.toml, projection, fundamental matrices, DLT;
- :mod:`~dancebench.capture.likelihood` -- robust reprojection + symmetric epipolar likelihood;
- :mod:`~dancebench.capture.apf` -- the partitioned annealed particle filter (the paper's tracker);
- :mod:`~dancebench.capture.triangulate` -- triangulation + IK baseline, and the APF's initialiser;
- :mod:`~dancebench.capture.config` -- TOML settings with strict validation;
- :mod:`~dancebench.capture.run` -- :func:`capture_take`, what ``dancebench capture`` runs.
"""
