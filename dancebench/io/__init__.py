"""The system's reader of a take: a recording as the studio left it, never its truth.

A take directory (``docs/take-format.md``) holds ``take.json``, ``body.json``,
``cameras.toml``, ``video/camNN.*``, ``audio.wav`` and ``segments.csv``; :func:`load_take`
reads and cross-checks all of them and never opens ``truth/``, so a real recording laid
out the same way runs through the same code. Checks: ``take.json`` is an object whose
documented fields have the documented types and ranges (``fps``, ``n_frames``,
``sample_rate`` and ``cameras`` required; paths relative and inside the take); the body
parses and has the expected number of DoF; ``cameras.toml`` parses and holds every
camera of ``take.json``; every camera has a video whose frame count and frame size agree
with ``take.json`` and ``cameras.toml``; the audio file decodes, at ``take.json``'s
sample rate and length; ``segments.csv`` (optional) has the columns ``figure, genre,
start_frame, end_frame`` with ``0 <= start < end <= n_frames``. With ``verify=True`` the
sha256 of every file listed in ``take.json`` (but ``truth/``) is checked too. Every input
must be a regular file (:func:`dancebench.files.check_input_file`) before it is opened.

:func:`check_take` runs the same checks one by one and reports each instead of stopping
at the first problem (``dancebench check``); it accepts a music track folder
(``track.json``, ``audio.wav``) too. A take folder passes it exactly when :func:`load_take`
with ``verify=True`` accepts it.

A take holds only what a real recording has. Of ``take.json`` the reader keeps the
documented fields (:data:`TAKE_FIELDS`: ``schema``, ``kind``, ``fps``, ``sample_rate``,
``n_frames``, ``n_samples``, ``size``, ``cameras``, ``videos``, ``files``) and drops any
other key unread, so nothing a generator might leave there (its scenario, seed or
options, which belong in ``truth/world.json``) reaches system code.

Frames are decoded with OpenCV as BGR ``uint8`` arrays of shape (H, W, 3), frame ``k``
at ``t = k / fps``. Audio is returned as float32 mono in [-1, 1], resampled (soxr) to
the requested rate.

This package offers :func:`load_take` (a :class:`Take`, :mod:`~dancebench.io.take`),
:func:`check_take` (a list of :class:`Check`, :mod:`~dancebench.io.check`) and
:func:`load_audio` (:mod:`~dancebench.io.audio`); the fields of ``take.json`` are
:mod:`~dancebench.io.meta`, the other files :mod:`~dancebench.io.parts`.
"""

from dancebench.io.audio import load_audio
from dancebench.io.check import Check, check_take
from dancebench.io.meta import N_DOF, TAKE_FIELDS
from dancebench.io.take import Take, load_take

__all__ = ["N_DOF", "TAKE_FIELDS", "Check", "Take", "check_take", "load_audio", "load_take"]
