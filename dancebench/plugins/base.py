"""The four plugin interfaces, and the checks every plugin output passes.

A plugin is a *peer* of one stage of the system: it reads what the system reads and
writes what the stage writes, so the harness scores it against the truth exactly as it
scores ours. Each interface is one small class with a ``name`` and one or two methods:

- :class:`Tracker` -- ``track(take, out, detections=None)``: a take folder (and, when the
  bench has them, the system's ``markers2d.npz`` detections) to ``OUT/angles.npy``,
  ``(T, n_dof)`` in the DoF order of the take's ``body.json``, optionally
  ``OUT/markers3d.npy`` ``(T, M, 3)`` in metres;
- :class:`BeatTracker` -- ``beats(samples, sr)``: mono audio to a :class:`Beats`;
- :class:`GenreClassifier` -- ``train(clips)`` then ``classify(samples, sr)``: windows
  ``(start_s, end_s, label)``, the label a genre or ``"unknown"``;
- :class:`DanceModel` -- ``train(pairs, out)`` (training takes and their captures to a
  model folder) then ``synthesize(audio, model, out)``: ``OUT/motion.npy``
  ``(T, n_dof)`` at 30 frames per second.

A plugin's output is checked like any input (:func:`check_angles`, :func:`check_beats`,
:func:`check_windows`): wrong shape, NaN or a missing file raise :class:`PluginError`,
which names the plugin and what is wrong. ``available()`` says whether the plugin's own
dependencies are importable (``(True, "")`` or ``(False, why)``), so that a peer whose
library is not installed is listed and skipped, not an error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dancebench.errors import InputError

#: The stages a plugin may serve, and the entry-point group of each.
STAGES = {"tracker": "dancebench.trackers", "beat_tracker": "dancebench.beat_trackers",
          "genre_classifier": "dancebench.genre_classifiers",
          "dance_model": "dancebench.dance_models"}


class PluginError(InputError):
    """A plugin is missing, failed, timed out or wrote output that fails its checks.

    Parameters
    ----------
    plugin : str
        The plugin's name.
    message : str
        What is wrong.
    """

    def __init__(self, plugin, message):
        self.plugin = plugin
        super().__init__(f"plugin {plugin!r}: {message}")


@dataclass
class Beats:
    """A beat tracker's result on one clip.

    Attributes
    ----------
    times : np.ndarray [shape=(B,)]
        Beat times in seconds, increasing (empty: no beat found).
    tempo_bpm : float or None
        Global tempo in BPM, ``None`` without one.
    curve : np.ndarray [shape=(W, 2)] or None
        Optional local tempo rows ``(time_s, bpm)``.
    """

    times: np.ndarray
    tempo_bpm: float | None = None
    curve: np.ndarray | None = None


class Plugin:
    """What every plugin has: a ``name``, a ``stage`` and :meth:`available`."""

    name = "plugin"
    stage = ""
    #: run by every bench; False: only when named (``dancebench compare NAME``)
    in_bench = True

    def available(self):
        """Whether the plugin can run here: ``(True, "")`` or ``(False, reason)``."""
        return True, ""

    def warm_up(self):
        """Pay once, untimed, what the first call would: imports, compiled kernels.

        The runner calls it before the timed jobs (:mod:`dancebench.plugins.worker`), so
        that a plugin's speed is that of its work, whichever job comes first. Default:
        nothing.
        """


class Tracker(Plugin):
    """A marker tracker: take folder -> ``OUT/angles.npy`` (and optional markers)."""

    stage = "tracker"

    def track(self, take, out, *, detections=None):
        """Write ``angles.npy`` (and optionally ``markers3d.npy``) into ``out``."""
        raise NotImplementedError


class BeatTracker(Plugin):
    """A beat tracker: mono samples -> :class:`Beats`."""

    stage = "beat_tracker"

    def beats(self, samples, sr):
        """Beats of a clip (:class:`Beats`)."""
        raise NotImplementedError


class GenreClassifier(Plugin):
    """A genre classifier: ``train`` on labelled clips, then windows of a clip."""

    stage = "genre_classifier"

    def train(self, clips):
        """Learn from ``clips``, a list of ``(genre, samples, sr)``."""
        raise NotImplementedError

    def classify(self, samples, sr):
        """Windows ``(start_s, end_s, label)``; the label a trained genre or ``"unknown"``."""
        raise NotImplementedError


class DanceModel(Plugin):
    """A dance model: training takes and captures -> model folder; audio -> motion."""

    stage = "dance_model"

    def train(self, pairs, out):
        """Learn from ``pairs`` of ``(take folder, capture folder)`` into folder ``out``."""
        raise NotImplementedError

    def synthesize(self, audio, model, out):
        """Write ``OUT/motion.npy`` (T, n_dof) at 30 fps dancing to the file ``audio``."""
        raise NotImplementedError


INTERFACES = {"tracker": Tracker, "beat_tracker": BeatTracker,
              "genre_classifier": GenreClassifier, "dance_model": DanceModel}


@dataclass
class Outcome:
    """What running one plugin on one input gave: its outputs or its error.

    Attributes
    ----------
    plugin : str
    ok : bool
    error : str
        The :class:`PluginError` message, empty when ``ok``.
    seconds, cpu_s : float
        Wall and CPU time of the run (CPU of the plugin's process and its children).
    data : dict
        JSON-ready outputs (beats, tempo, ...).
    """

    plugin: str
    ok: bool
    error: str = ""
    seconds: float = 0.0
    cpu_s: float = 0.0
    data: dict = field(default_factory=dict)


def load_array(plugin, path, what):
    """Load ``path`` (``.npy``) written by ``plugin``; PluginError if missing or unreadable."""
    path = Path(path)
    if not path.is_file():
        raise PluginError(plugin, f"wrote no {path.name} ({what}) into {path.parent}")
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as err:
        raise PluginError(plugin, f"{path}: not a .npy array ({err})") from None


def check_angles(plugin, angles, *, n_frames, n_dof, what="angles.npy"):
    """Check a tracker's or dance model's angles: ``(n_frames, n_dof)``, finite.

    ``n_frames`` None accepts any positive number of frames.
    """
    a = np.asarray(angles)
    if a.ndim != 2 or a.shape[1] != n_dof or (n_frames is not None and a.shape[0] != n_frames):
        want = f"({'T' if n_frames is None else n_frames}, {n_dof})"
        raise PluginError(plugin, f"{what} has shape {a.shape}, expected {want} "
                                  "(frames, DoF of body.json)")
    if not np.issubdtype(a.dtype, np.number) or a.shape[0] == 0:
        raise PluginError(plugin, f"{what}: expected a non-empty numeric array, got dtype "
                                  f"{a.dtype} and {a.shape[0]} frames")
    bad = ~np.isfinite(a)
    if bad.any():
        raise PluginError(plugin, f"{what}: {int(bad.sum())} NaN or infinite values "
                                  f"(first in frame {int(np.argwhere(bad)[0][0])})")
    return a.astype(float)


def check_beats(plugin, result, *, duration_s):
    """Check a :class:`Beats`: finite increasing times in ``[0, duration_s]``, tempo > 0."""
    if not isinstance(result, Beats):
        raise PluginError(plugin, f"beats() returned {type(result).__name__}, expected "
                                  "dancebench.plugins.Beats")
    times = np.asarray(result.times, dtype=float).reshape(-1) if np.size(result.times) \
        else np.zeros(0)
    if not np.all(np.isfinite(times)):
        raise PluginError(plugin, "beat times hold NaN or infinite values")
    if np.any(np.diff(times) <= 0) or (times.size and (times[0] < 0
                                                      or times[-1] > duration_s + 0.5)):
        raise PluginError(plugin, f"beat times must increase within the clip (0-"
                                  f"{duration_s:.2f} s); got {times[:5].tolist()}...")
    bpm = result.tempo_bpm
    if bpm is not None and not (np.isfinite(bpm) and 0 < bpm < 1000):
        raise PluginError(plugin, f"tempo {bpm!r} BPM: expected a finite number in 0-1000 "
                                  "or None")
    curve = None if result.curve is None else np.asarray(result.curve, dtype=float)
    if curve is not None and (curve.ndim != 2 or curve.shape[1] != 2
                              or not np.all(np.isfinite(curve))):
        raise PluginError(plugin, f"tempo curve of shape {curve.shape}: expected finite "
                                  "(W, 2) rows (time_s, bpm)")
    return Beats(times, None if bpm is None else float(bpm), curve)


def check_windows(plugin, windows, *, labels):
    """Check genre windows: ``(start_s, end_s, label)``, increasing, known labels."""
    out = []
    for w in windows:
        if len(w) != 3 or not (np.isfinite(w[0]) and np.isfinite(w[1]) and w[1] > w[0] >= 0):
            raise PluginError(plugin, f"genre window {w!r}: expected (start_s, end_s, label) "
                                      "with 0 <= start < end")
        if w[2] not in set(labels) | {"unknown"}:
            raise PluginError(plugin, f"genre window label {w[2]!r}: expected one of "
                                      f"{sorted(labels)} or 'unknown'")
        out.append((float(w[0]), float(w[1]), str(w[2])))
    return out
