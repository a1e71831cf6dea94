"""Regression gates over worlds: a run's ``metrics.json`` against thresholds from report seeds.

A bench run writes ``metrics.json`` schema :data:`METRICS_SCHEMA` (see
:mod:`dancebench.bench.report`): its ``preset``, ``card``, ``config`` and ``seeds``
(report seeds, :mod:`dancebench.bench.seeds`), the flat ``metrics`` (the mean over the
worlds), ``worlds`` (every world's own metrics, keyed by its seed as a string) and,
optionally, ``paper`` (the metrics of the one ``paper``-card world). The gate reads the
worlds themselves; a file of an older bench (schema 1, one world) is refused for gating
with that said.

Baseline format (``reports/baseline.json``, schema :data:`BASELINE_SCHEMA`)::

    {"schema": 2, "preset": "smoke", "card": "family", "config": "reference",
     "seeds": [10000, 10001, 10002], "made_from": "reports/smoke/metrics.json",
     "k": 3, "rules": [[pattern, relative margin, absolute margin], ...],
     "gates": {"tracking.salsa-test.apf.mpjpe_mm":
                   {"direction": "lower", "n": 3, "mean": 4.1, "worst": 4.6,
                    "spread": 0.4, "margin": 0.21, "mean_threshold": 4.56,
                    "worst_threshold": 4.83, "worlds": ["10000", "10001", "10002"]},
               ...},
     "paper": {NAME: {...the same fields, n = 1, "worlds": ["paper"]...}}}
                                                      # when the run had a paper world

``direction`` is the better end of the metric (:func:`dancebench.bench.stats.direction`);
``mean`` and ``worst`` are :func:`dancebench.bench.stats.summarise` of the values over the
``n`` worlds (``worst`` at the worse end), ``spread`` their sample standard deviation (0
for one world), ``margin`` the rule's margin at the mean, ``worlds`` the worlds that
have the metric (a metric can be undefined in a world: a held-out take with fewer than
two repetitions of a figure has no Figure 5 fidelity). With a rule's relative and
absolute margins, ``margin(v) = max(rel * |v|, abs)``, and for a lower-is-better metric
(mirrored for higher-is-better)::

    mean_threshold  = mean  + max(margin(mean), k * spread / sqrt(n))
    worst_threshold = worst + margin(worst)

A run passes a gate when its mean over the worlds and its worst world both lie at or on
the good side of their thresholds. Thresholds are stored unrounded, so a byte-identical
re-run passes every gate. A gate whose threshold lies past the metric's worst possible
value (an F-measure of 0 everywhere) cannot fail on the value, only on the value going
missing or invalid; it stays a gate, so the metric is never silently unlisted.

Why the spread enters the mean and not the worst world. The rule margin stands for
honest numerical noise (another BLAS, another OpenCV build), which a re-run of the same
seeds may show. The spread over worlds is the scale on which the family's mean moves
when a change only reshuffles what each world draws: two means of ``n`` independent
worlds differ with standard deviation ``sqrt(2) * spread / sqrt(n)``, so ``k = 3``
standard errors allow about 2.1 of those, a one-sided false alarm rate near 2 % for
normal errors, while any systematic regression larger than that fails. The worst world
is one fixed seed, reproduced exactly by a re-run, so it gets the rule margin only: a
regression that the spread of a wide family hides in the mean (say every world's
tracking error 10 % worse) still fails there, since no rule margin on a gated error is
that loose.

What fails (exit 1):

- a gated metric missing in a world its gate covers, present in one it does not, or not
  a finite number (NaN, infinity, ``null``, a boolean or a string: booleans are not
  numbers);
- an impossible value of any metric, gated or not (:data:`RANGES`: an error, distance or
  delay below 0; an F-measure, accuracy, share, rate, recall or precision outside
  [0, 1]);
- a metric of the run that the baseline does not gate, unless an :data:`UNGATED` entry
  lists it with a reason (a new metric needs a rule or a reason, never silence).

What is refused (:class:`~dancebench.errors.InputError`, exit 2): a schema-1 metrics
file; a run on development seeds (:mod:`dancebench.bench.seeds`: no threshold is fitted
on, and no gate is passed on, a world any rule was tuned on); a baseline of the wrong
shape, of another schema or without gates; a run whose preset, card, config or seeds
differ from the baseline's (both values named); and, on ``--update``, a metric that
neither a rule nor :data:`UNGATED` covers and a gated value that is not finite or
impossible (each named with its world).

- :data:`GATE_RULES`, :data:`UNGATED`, :data:`RANGES`, :data:`K` -- the tables.
- :func:`load_run` -- read and validate a multi-world ``metrics.json``.
- :func:`make_baseline`, :func:`update_baseline` -- thresholds from a run's worlds.
- :func:`load_baseline` -- read and validate a baseline.
- :func:`check` -- gate a run: rows per gate, the ungated metrics, the unlisted ones.
- :func:`format_table` -- a fixed-width table of the rows.
"""

from __future__ import annotations

import fnmatch
import json
import math

import numpy as np

from dancebench.bench import seeds as bench_seeds
from dancebench.bench import stats
from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json

BASELINE_SCHEMA = 2
METRICS_SCHEMA = 2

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

_GATE_FIELDS = ("direction", "n", "mean", "worst", "spread", "margin", "mean_threshold",
                "worst_threshold", "worlds")


def _first(name, table):
    for entry in table:
        if fnmatch.fnmatchcase(name, entry[0]):
            return entry
    return None


def ungated_reason(name):
    """Why a metric is not gated, or None when :data:`UNGATED` does not list it."""
    entry = _first(name, UNGATED)
    return None if entry is None else entry[1]


def gate_rule(name):
    """The :data:`GATE_RULES` entry gating a metric, or None (also for an ungated one)."""
    return None if ungated_reason(name) is not None else _first(name, GATE_RULES)


def _is_number(value):
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(value):
    try:
        return _is_number(value) and math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False


def impossible(name, value):
    """Why a finite value of a metric cannot be, or None (:data:`RANGES`)."""
    entry = _first(name, RANGES)
    if entry is None or not _finite(value):
        return None
    _, lo, hi = entry
    if lo <= value <= hi:
        return None
    return f"{value!r} outside [{lo:g}, {hi:g}]"


def _describe(value):
    return "a boolean" if isinstance(value, bool) else repr(value)


def _world_block(path, where, block):
    if not isinstance(block, dict):
        raise InputError(f"{path}: {where} should map metric names to numbers, got "
                         f"{type(block).__name__}")
    for name, value in block.items():
        if value is not None and not _is_number(value):
            raise InputError(f"{path}: {where}: metric {name!r} is {_describe(value)}; "
                             "expected a number")
    return block


def load_run(path):
    """Read a multi-world ``metrics.json`` (schema :data:`METRICS_SCHEMA`) for gating.

    Parameters
    ----------
    path : path-like
        ``metrics.json`` of ``dancebench bench``.

    Returns
    -------
    run : dict
        ``preset``, ``card``, ``config``, ``seeds`` (list of int), ``metrics`` (flat),
        ``worlds`` (``{seed string: {name: value}}``, one per seed), ``paper`` (or None).
        Values are numbers or None (JSON ``null``); finiteness is the gate's business.

    Raises
    ------
    InputError
        Not a metrics file, a schema-1 file of an older (single-world) bench, or a world
        block that does not match the seeds or holds something other than numbers.
    """
    data = read_json(path, "metrics file (written by `dancebench bench`)")
    if not isinstance(data, dict) or not isinstance(data.get("metrics"), dict):
        raise InputError(f"{path}: expected a JSON object with 'metrics', 'worlds' and "
                         "'seeds' as written by `dancebench bench`")
    schema = data.get("schema")
    if schema == 1 or (schema is None and "worlds" not in data):
        raise InputError(f"{path}: a single-world metrics file (schema 1, seed "
                         f"{data.get('seed')!r}: from an older bench, or one world's file "
                         "inside a bench report); the gate needs the multi-world metrics.json "
                         f"(schema {METRICS_SCHEMA}) at the top of a current `dancebench "
                         "bench` report: re-run the bench")
    if schema != METRICS_SCHEMA:
        raise InputError(f"{path}: metrics schema {schema!r}; this version reads schema "
                         f"{METRICS_SCHEMA}")
    seeds, worlds = data.get("seeds"), data.get("worlds")
    if (not isinstance(seeds, list) or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)):
        raise InputError(f"{path}: 'seeds' should be a non-empty list of whole numbers, "
                         f"got {seeds!r}")
    if not isinstance(worlds, dict) or sorted(worlds) != sorted(str(s) for s in seeds):
        keys = sorted(worlds) if isinstance(worlds, dict) else worlds
        raise InputError(f"{path}: 'worlds' should hold one block per seed {seeds}, got "
                         f"{keys!r}")
    paper = data.get("paper")
    return {"preset": data.get("preset"), "card": data.get("card"),
            "config": data.get("config"), "seeds": list(seeds),
            "metrics": _world_block(path, "metrics", data["metrics"]),
            "worlds": {str(s): _world_block(path, f"world {s}", worlds[str(s)])
                       for s in seeds},
            "paper": None if paper is None else _world_block(path, "paper", paper)}


def _names(run):
    names = set(run["metrics"])
    for block in run["worlds"].values():
        names |= set(block)
    return names


def _margin(value, rel, absolute):
    return max(rel * abs(value), absolute)


def _gate(name, values, rule):
    """Thresholds of one metric from its values over worlds (module docstring)."""
    which = stats.direction(name)
    if which is None:
        raise InputError(f"gate rule {rule[0]!r} matches {name!r}, which has no better end "
                         "(dancebench.bench.stats.direction); fix GATE_RULES or DIRECTIONS")
    _, rel, absolute = rule
    summary = stats.summarise(values, which)
    n, mean, worst = summary["n"], summary["mean"], summary["worst"]
    spread = float(np.std(values, ddof=1)) if n > 1 else 0.0
    sign = 1.0 if which == "lower" else -1.0
    margin = _margin(mean, rel, absolute)
    return {"direction": which, "n": n, "mean": mean, "worst": worst, "spread": spread,
            "margin": margin,
            "mean_threshold": mean + sign * max(margin, K * spread / math.sqrt(n)),
            "worst_threshold": worst + sign * _margin(worst, rel, absolute)}


def _gates(names, worlds):
    """Gates of ``names`` over the ``worlds`` (``{label: {name: value}}``) that have them.

    A metric a world does not have is not defined there (a held-out take with fewer than
    two repetitions has no Figure 5 fidelity); the gate covers the worlds that have it,
    listed. A value that is there must be a possible finite number, else this refuses.
    """
    gates, bad = {}, []
    for name in sorted(names):
        rule = gate_rule(name)
        if rule is None:
            continue
        defined = {label: block[name] for label, block in worlds.items() if name in block}
        problems = []
        for label, v in defined.items():
            why = impossible(name, v) if _finite(v) else f"not a finite number ({_describe(v)})"
            if why:
                problems.append(f"{name} in world {label}: {why}")
        if problems:
            bad += problems
        elif defined:
            gates[name] = dict(_gate(name, list(defined.values()), rule),
                               worlds=list(defined))
    if bad:
        raise InputError("cannot gate these values: " + "; ".join(bad) + "; fix the system "
                         "or the metric, or list the metric in UNGATED with a reason")
    return gates


def _invalid(run, gated, paper_gated=()):
    """``"name (where): why"`` of impossible values, and of non-finite gated means.

    Gated values of the worlds are left to the rows of :func:`check`.
    """
    out = []
    for name, value in sorted(run["metrics"].items()):
        if name in gated and not _finite(value):
            out.append(f"{name} (mean): not a finite number ({_describe(value)})")
        elif why := impossible(name, value):
            out.append(f"{name} (mean): {why}")
    for where, block, skip in [*((f"world {s}", b, gated) for s, b in run["worlds"].items()),
                               ("paper", run["paper"] or {}, paper_gated)]:
        out += [f"{name} ({where}): {why}" for name, value in sorted(block.items())
                if name not in skip and (why := impossible(name, value))]
    return out


def make_baseline(run, *, made_from=""):
    """A baseline whose thresholds come from the spread of a run over its worlds.

    Parameters
    ----------
    run : dict
        A multi-world run as :func:`load_run` returns it.
    made_from : str
        Path of the metrics file, recorded.

    Returns
    -------
    baseline : dict
        The format of the module docstring.

    Raises
    ------
    InputError
        The run's seeds are development seeds (thresholds come from report seeds only);
        a metric is covered by neither a rule nor :data:`UNGATED`; a gated value is not
        finite or impossible in some world; no metric is gated at all.
    """
    bench_seeds.check_report_seeds(run["seeds"])
    names = _names(run) | set(run["paper"] or {})
    unlisted = sorted(n for n in names if gate_rule(n) is None and ungated_reason(n) is None)
    if unlisted:
        raise InputError(f"{len(unlisted)} metric(s) neither gated nor listed as ungated: "
                         + ", ".join(unlisted) + "; add a GATE_RULES rule or an UNGATED "
                         "reason in dancebench/bench/gate.py")
    gates = _gates(_names(run), run["worlds"])
    paper = None if run["paper"] is None else _gates(set(run["paper"]), {"paper": run["paper"]})
    bad = _invalid(run, gates, paper or ())
    if bad:
        raise InputError("invalid metric values: " + "; ".join(bad))
    if not gates:
        raise InputError("no gated metric in the metrics file; gated patterns: "
                         + ", ".join(p for p, *_ in GATE_RULES))
    base = {"schema": BASELINE_SCHEMA, "preset": run["preset"], "card": run["card"],
            "config": run["config"], "seeds": list(run["seeds"]), "made_from": made_from,
            "k": K, "rules": [list(r) for r in GATE_RULES], "gates": gates}
    if paper is not None:
        base["paper"] = paper
    return base


def update_baseline(metrics_path, baseline_path):
    """Write a baseline made from a run's ``metrics.json``; returns it."""
    base = make_baseline(load_run(metrics_path), made_from=str(metrics_path))
    atomic_write(baseline_path, json.dumps(base, indent=1, allow_nan=False) + "\n")
    return base


def _gate_ok(gate):
    return (isinstance(gate, dict) and gate.get("direction") in ("lower", "higher")
            and all(_finite(gate.get(f)) for f in _GATE_FIELDS[1:-1])
            and isinstance(gate["n"], int) and gate["n"] >= 1
            and gate["spread"] >= 0 and gate["margin"] >= 0
            and isinstance(gate.get("worlds"), list) and len(gate["worlds"]) == gate["n"]
            and all(isinstance(w, str) for w in gate["worlds"])
            and len(set(gate["worlds"])) == gate["n"])


def _check_gates(path, where, gates):
    if not isinstance(gates, dict):
        raise InputError(f"{path}: '{where}' should map metric names to gates, got "
                         f"{type(gates).__name__}")
    for name, gate in gates.items():
        if not _gate_ok(gate):
            raise InputError(f"{path}: {where} gate {name!r} should have direction "
                             "'lower'/'higher', a count n >= 1, finite "
                             + ", ".join(_GATE_FIELDS[2:-1]) + " (spread and margin >= 0) "
                             "and the n world labels it covers; "
                             "regenerate the baseline with `dancebench gate METRICS --update`")


def load_baseline(path):
    """Read and validate a baseline file (format in the module docstring).

    Raises
    ------
    InputError
        Not a JSON object, another schema, no gates, or a gate of the wrong shape.
    """
    data = read_json(path, "baseline (make one with `dancebench gate METRICS --update`)")
    regen = "regenerate it with `dancebench gate METRICS --baseline B --update`"
    if not isinstance(data, dict):
        raise InputError(f"{path}: a baseline is a JSON object, got {type(data).__name__}; "
                         + regen)
    if data.get("schema") != BASELINE_SCHEMA:
        raise InputError(f"{path}: baseline schema {data.get('schema')!r}, this version reads "
                         f"schema {BASELINE_SCHEMA} (thresholds over worlds); " + regen)
    seeds = data.get("seeds")
    if not isinstance(seeds, list) or not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        raise InputError(f"{path}: 'seeds' should be a non-empty list of whole numbers, got "
                         f"{seeds!r}; " + regen)
    _check_gates(path, "gates", data.get("gates"))
    if not data["gates"]:
        raise InputError(f"{path}: the baseline gates nothing ('gates' is empty), so it "
                         "could never fail; " + regen)
    if data.get("paper") is not None:
        _check_gates(path, "paper", data["paper"])
    return data


def _refuse_mismatch(run, baseline):
    for key in ("preset", "card", "config", "seeds"):
        if run.get(key) != baseline.get(key):
            raise InputError(f"the metrics are of {key} {run.get(key)!r} but the baseline "
                             f"was made on {key} {baseline.get(key)!r}; gate a run of the "
                             "baseline's preset, card, config and seeds, or make a baseline "
                             "for this run with --update")


def _row(name, block, gate, worlds):
    """One gate of :func:`check`: the run's mean and worst world against the thresholds."""
    row = {"name": name, "block": block, "mean": None, "worst": None,
           "mean_threshold": gate["mean_threshold"],
           "worst_threshold": gate["worst_threshold"], "ok": False, "note": ""}
    values = []
    for label in gate["worlds"]:
        metrics = worlds.get(label, {})
        value = metrics.get(name)
        if name not in metrics:
            row["note"] = f"missing in world {label}"
        elif not _finite(value):
            row["note"] = f"not a finite number in world {label} ({_describe(value)})"
        elif why := impossible(name, value):
            row["note"] = f"impossible in world {label}: {why}"
        if row["note"]:
            return row
        values.append(value)
    extra = [label for label, metrics in worlds.items()
             if label not in gate["worlds"] and name in metrics]
    if extra:
        row["note"] = (f"present in world {', '.join(extra)}, where the baseline did not have "
                       "it; --update the baseline if that is right")
        return row
    summary = stats.summarise(values, gate["direction"])
    row["mean"], row["worst"] = summary["mean"], summary["worst"]
    sign = 1.0 if gate["direction"] == "lower" else -1.0
    row["mean_margin"] = sign * (gate["mean_threshold"] - row["mean"])
    row["worst_margin"] = sign * (gate["worst_threshold"] - row["worst"])
    row["ok"] = row["mean_margin"] >= 0 and row["worst_margin"] >= 0
    if not row["ok"]:
        row["note"] = " and ".join(w for w, m in (("mean", row["mean_margin"]),
                                                 ("worst world", row["worst_margin"]))
                                   if m < 0) + " past the threshold"
    return row


def check(run, baseline):
    """Gate a run against a baseline.

    Parameters
    ----------
    run : dict
        From :func:`load_run`.
    baseline : dict
        From :func:`load_baseline` (or :func:`make_baseline`).

    Returns
    -------
    result : dict
        ``rows``: one per gate (``name``, ``block`` "family"/"paper", ``mean``, ``worst``,
        their thresholds and margins, ``ok``, ``note`` saying why it failed);
        ``ungated``: ``{name: reason}`` of the run's metrics that :data:`UNGATED` lists;
        ``unlisted``: names the baseline does not gate and :data:`UNGATED` does not list;
        ``invalid``: ``"name (where): why"`` of impossible values outside the rows, and
        of gated means that are not finite numbers;
        ``ok``: every row passes and nothing is unlisted or impossible.

    Raises
    ------
    InputError
        The run's preset, card, config or seeds differ from the baseline's, or its seeds
        are development seeds.
    """
    _refuse_mismatch(run, baseline)
    bench_seeds.check_report_seeds(run["seeds"])
    rows = [_row(name, "family", gate, run["worlds"])
            for name, gate in sorted(baseline["gates"].items())]
    blocks = [("family", _names(run), baseline["gates"])]
    paper = baseline.get("paper")
    if paper:
        rows += [_row(name, "paper", gate, {"paper": run["paper"] or {}})
                 for name, gate in sorted(paper.items())]
    if run["paper"] is not None:
        blocks.append(("paper", set(run["paper"]), paper or {}))
    ungated, unlisted, bad = {}, [], []
    for block, names, gates in blocks:
        for name in sorted(names):
            if name in gates:
                continue
            reason = ungated_reason(name)
            if reason is None:
                unlisted.append(name if block == "family" else f"{name} (paper)")
                continue
            ungated[name] = reason
    bad = _invalid(run, baseline["gates"], paper or ())
    ok = all(r["ok"] for r in rows) and not unlisted and not bad
    return {"rows": rows, "ungated": ungated, "unlisted": unlisted, "invalid": bad,
            "ok": ok}


def format_table(rows):
    """A fixed-width text table of :func:`check` rows."""
    names = [r["name"] + (" (paper)" if r["block"] == "paper" else "") for r in rows]
    width = max([len(n) for n in names] + [6])
    lines = [f"{'metric':<{width}}  {'mean':>10}  {'threshold':>10}  {'worst':>10}  "
             f"{'threshold':>10}  status"]
    for name, r in zip(names, rows, strict=True):
        mean = "-" if r["mean"] is None else f"{r['mean']:10.4g}"
        worst = "-" if r["worst"] is None else f"{r['worst']:10.4g}"
        status = "ok" if r["ok"] else f"FAIL: {r['note']}"
        lines.append(f"{name:<{width}}  {mean:>10}  {r['mean_threshold']:10.4g}  "
                     f"{worst:>10}  {r['worst_threshold']:10.4g}  {status}")
    return "\n".join(lines)
