"""What the gate gates: the rules, the ungated metrics with their reasons, possible values.

- :data:`GATE_RULES` -- which metrics are gated and their margins;
- :data:`UNGATED` -- metrics that are not gated, each with its reason (a new metric needs
  a rule or a reason, never silence);
- :data:`RANGES` -- the possible values of a metric (an error below 0 or an F-measure
  above 1 is impossible and fails, gated or not);
- :data:`K` -- standard errors of the family mean a run's mean may move
  (:mod:`dancebench.bench.baseline`).

Offers those and the checks over them: :func:`gate_rule`, :func:`ungated_reason`,
:func:`impossible`, :func:`is_number`, :func:`is_finite`, :func:`describe`,
:func:`run_names` and :func:`invalid_values`.
"""

from __future__ import annotations

import fnmatch
import math

#: Standard errors of the family mean a run's mean may move (module docstring).
K = 3.0

#: ``(pattern, relative margin, absolute margin)``: which metrics are gated and the margin
#: ``max(rel * |value|, abs)`` that absorbs honest numerical noise. Patterns are fnmatch
#: patterns over the dotted names (``*`` spans dots); the first match wins; the better
#: end comes from :func:`dancebench.bench.stats.direction`. Tracking and detection errors
#: get relative margins well under 10 %, so a 10 % regression fails; counts get one unit.
GATE_RULES = (
    # capture: error of the estimate against the world's markers and angles
    ("tracking.*.apf.mpjpe_mm", 0.05, 0.05),
    ("tracking.*.apf.angle_error_deg_*", 0.05, 0.02),
    ("tracking.*.apf.frames_over_50mm", 0.0, 0.02),
    ("tracking.*.triangulate.mpjpe_mm", 0.05, 0.05),
    # capture: marker detection in the images against the world's projections
    ("detection.*.recall", 0.0, 0.01),
    ("detection.*.precision", 0.0, 0.01),
    ("detection.*.px_error_median", 0.05, 0.02),
    # audio: tempo, beats, genre
    ("audio.*.acc1", 0.0, 0.05),
    ("audio.*.f_measure", 0.05, 0.02),
    ("audio.*.local_tempo_within", 0.05, 0.02),
    ("genre.*.window_accuracy", 0.05, 0.02),
    ("genre.mixed.max_change_delay_s", 0.1, 0.5),  # about one hop of the genre windows
    # motion models: state counts, figure timing, Figure 5 fidelity
    ("motion.*.state_count_error_*", 0.0, 1.0),
    ("motion.*.beats_per_figure_error", 0.0, 0.0),
    ("motion.*.bpm_rel_error", 0.5, 0.005),
    ("motion.*.model_rms_deg", 0.05, 0.1),
    # synthesis: the dance against the music
    ("synthesis.*.figure_accuracy", 0.05, 0.02),
    ("synthesis.*.boundary_offset_median_ms", 0.1, 5.0),
    ("synthesis.*.boundary_offset_p95_ms", 0.1, 5.0),
    ("synthesis.*.tempo_following_share", 0.05, 0.02),
    ("synthesis.*.beat_align_harmonic_mean", 0.15, 0.03),
    ("synthesis.*.beat_align_aist", 0.15, 0.03),
)

#: ``(pattern, reason)``: metrics reported but not gated, each with why. Checked before
#: :data:`GATE_RULES` (the librosa peer's F-measure is not ours to gate).
UNGATED = (
    ("*.librosa.*", "librosa's beat tracker on the same audio: a peer to read ours "
                    "against, not dancebench"),
    ("audio.*.*.*", "a beat-tracker plugin on the same audio (essentia, or a user's): a peer "
                    "to read ours against in the leaderboard, not dancebench"),
    ("*-truth.*", "the world's own true motion of the training takes: the level to reach, "
                  "not the system"),
    ("*.n_frames", "a count of the frames scored, not a quality"),
    ("detection.*.n_*", "counts of visible, detected and ignored markers: tallies of the "
                        "world and the detector that recall and precision (gated) score"),
    ("detection.*.px_error_p95", "the tail of the matched pixel errors, bounded by the "
                                 "matching tolerance; the median (gated) moves with it"),
    ("*.n_windows", "a count of the genre windows scored, not a quality"),
    ("*.n_changes", "the number of genre changes of the reference, a property of the track"),
    ("*.frames_held", "frames the tracker held its pose: a diagnostic, whose right value "
                      "depends on the take; the errors are gated"),
    ("*.states_*", "the state counts chosen; their distance to the world's key poses is "
                   "gated (state_count_error_*)"),
    ("*.beats_per_figure", "the beats per figure found; beats_per_figure_error is gated"),
    ("*.bpm", "the figure tempo found; bpm_rel_error is gated"),
    ("*.train_repetitions", "repetitions in the training take, a property of the world"),
    ("*.reference_bpm", "the true tempo of the recording, from truth/"),
    ("*.estimated_bpm", "the tempo estimate itself; acc1 (gated) scores it"),
    ("*.tempo_error_bpm", "signed tempo error, NaN without an estimate; acc1 (gated) "
                          "scores the tempo"),
    ("*.acc2", "Acc1 with octave errors forgiven, never below Acc1 (gated)"),
    ("*.cmlt", "beat continuity at the right metrical level, read beside the gated "
               "F-measure and Acc1"),
    ("*.amlt", "beat continuity at any metrical level, read beside the gated F-measure"),
    ("*.cemgil", "Gaussian beat accuracy, another view of the beats the gated F-measure "
                 "scores"),
    ("*.trim_s", "seconds skipped at the start before beat scoring: a setting"),
    ("genre.*.unknown_rate", "windows labelled unknown: right on unknown music, wrong on "
                             "known music; window_accuracy (gated) scores both"),
    ("genre.*-test.max_change_delay_s", "undefined (NaN) on a track whose genre never "
                                        "changes; gated on mixed"),
    ("genre.tempo-ramp.max_change_delay_s", "undefined (NaN) on a track whose genre never "
                                            "changes; gated on mixed"),
    ("genre.unknown*.max_change_delay_s", "undefined (NaN) on a track whose genre never "
                                          "changes; gated on mixed"),
    ("tracking.*.mpjpe_median_mm", "the mean error and the share over 50 mm are gated"),
    ("tracking.*.mpjpe_max_mm", "a single frame's error, too noisy to gate; the share of "
                                "frames over 50 mm gates the tail"),
    ("tracking.*.root_translation_mm", "a part of the marker error, which is gated"),
    ("tracking.*.angle_error_deg", "the mean of the group angle errors, which are gated"),
    ("tracking.*.triangulate.angle_error_deg_*", "the triangulation baseline tracker: its "
                                                 "marker error is gated, its angles are read "
                                                 "beside the APF's"),
    ("tracking.*.triangulate.frames_over_*", "the triangulation baseline tracker: its "
                                             "marker error is gated, its tail is read beside "
                                             "the APF's"),
    ("tracking.*.root_yaw_error*", "the root's heading error, a part of the torso angle "
                                   "error (gated); read beside the turns of the take"),
    ("tracking.*.lost_run_max_s", "one run of lost frames, too noisy to gate; the share of "
                                  "lost frames (frames_over_50mm) is gated"),
    ("tracking.*.n_turns", "the number of turns of the true motion, a property of the take"),
    ("tracking.*.turn_recovery_max_s", "undefined (NaN) on a take without turns; the share "
                                       "of lost frames (frames_over_50mm) is gated"),
    ("motion.*.spread_rms_deg", "Figure 5's reference: the held-out repetitions' spread "
                                "among themselves, a property of the dance, not the model"),
    ("synthesis.unknown*.boundary_offset_*", "defined only when the avatar dances a "
                                             "figure to unknown music, which "
                                             "figure_accuracy (gated) counts as wrong"),
    ("synthesis.unknown*.tempo_following_share", "defined only when the avatar dances a "
                                                 "figure to unknown music, which "
                                                 "figure_accuracy (gated) counts as wrong"),
    ("synthesis.unknown*.beat_align_*", "the avatar should stand idle to unknown music: no "
                                        "dance whose beats to align (NaN without kinematic "
                                        "beats); figure_accuracy (gated) scores the idling"),
    ("synthesis.*.tempo_ratio_median", "danced over true beat period, good near 1 from "
                                       "both sides; tempo_following_share (gated) scores it"),
    ("synthesis.*.beat_align_motion_to_music", "one half of the gated harmonic mean"),
    ("synthesis.*.beat_align_music_to_motion", "one half of the gated harmonic mean"),
)

#: ``(pattern, low, high)``: the possible values of a metric, first match wins; a value
#: outside is impossible and fails, gated or not. Names that match none are only
#: required to be numbers.
RANGES = (
    ("*.tempo_error_bpm", -math.inf, math.inf),  # signed
    ("*f_measure", 0.0, 1.0), ("*.acc1", 0.0, 1.0), ("*.acc2", 0.0, 1.0),
    ("*.cmlt", 0.0, 1.0), ("*.amlt", 0.0, 1.0), ("*.cemgil", 0.0, 1.0),
    ("*accuracy*", 0.0, 1.0), ("*share*", 0.0, 1.0), ("*rate", 0.0, 1.0),
    ("*recall", 0.0, 1.0), ("*precision", 0.0, 1.0), ("*frames_over_*", 0.0, 1.0),
    ("*local_tempo_within", 0.0, 1.0), ("*beat_align_*", 0.0, 1.0),
    ("*error*", 0.0, math.inf), ("*_mm", 0.0, math.inf), ("*_ms", 0.0, math.inf),
    ("*_deg", 0.0, math.inf), ("*_deg_*", 0.0, math.inf), ("*delay*", 0.0, math.inf),
    ("*offset*", 0.0, math.inf), ("*spread*", 0.0, math.inf), ("*.n_*", 0.0, math.inf),
    ("*.bpm", 0.0, math.inf),
)


def _first(name, table):
    for entry in table:
        if fnmatch.fnmatchcase(name, entry[0]):
            return entry
    return None


#: Our trackers; a tracking metric of any other tracker is a plugin's, not gated.
OUR_TRACKERS = ("apf", "triangulate")


def ungated_reason(name):
    """Why a metric is not gated, or None when :data:`UNGATED` does not list it.

    A tracking metric of a tracker plugin (any tracker but :data:`OUR_TRACKERS`) is not
    gated either: a peer read beside ours, whatever its name.
    """
    entry = _first(name, UNGATED)
    if entry is not None:
        return entry[1]
    parts = name.split(".")
    if parts[0] == "tracking" and len(parts) == 4 and parts[2] not in OUR_TRACKERS:
        return (f"tracker plugin {parts[2]!r} (aniposelib, or a user's): a peer read beside "
                "our trackers in the leaderboard, not dancebench")
    return None


def gate_rule(name):
    """The :data:`GATE_RULES` entry gating a metric, or None (also for an ungated one)."""
    return None if ungated_reason(name) is not None else _first(name, GATE_RULES)


def is_number(value):
    """Whether a value is an int or float (a boolean is not a number)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def is_finite(value):
    """Whether a value is a finite number (:func:`is_number`)."""
    try:
        return is_number(value) and math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False


def impossible(name, value):
    """Why a finite value of a metric cannot be, or None (:data:`RANGES`)."""
    entry = _first(name, RANGES)
    if entry is None or not is_finite(value):
        return None
    _, lo, hi = entry
    if lo <= value <= hi:
        return None
    return f"{value!r} outside [{lo:g}, {hi:g}]"


def describe(value):
    """A value as an error message names it."""
    return "a boolean" if isinstance(value, bool) else repr(value)


def run_names(run):
    """Every metric name of a run: its mean block and all its worlds."""
    names = set(run["metrics"])
    for block in run["worlds"].values():
        names |= set(block)
    return names


def invalid_values(run, gated, paper_gated=()):
    """``"name (where): why"`` of impossible values, and of non-finite gated means.

    Gated values of the worlds are left to the rows of :func:`check`.
    """
    out = []
    for name, value in sorted(run["metrics"].items()):
        if name in gated and not is_finite(value):
            out.append(f"{name} (mean): not a finite number ({describe(value)})")
        elif why := impossible(name, value):
            out.append(f"{name} (mean): {why}")
    for where, block, skip in [*((f"world {s}", b, gated) for s, b in run["worlds"].items()),
                               ("paper", run["paper"] or {}, paper_gated)]:
        out += [f"{name} ({where}): {why}" for name, value in sorted(block.items())
                if name not in skip and (why := impossible(name, value))]
    return out
