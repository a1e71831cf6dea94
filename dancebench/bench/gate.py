"""Regression gates: compare a run's ``metrics.json`` with committed thresholds.

A baseline file (``reports/baseline.json``, schema :data:`BASELINE_SCHEMA`) holds, per
gated metric, the value measured when it was made and a threshold derived from it with
a stated margin::

    {"schema": 1, "preset": "smoke", "seed": 0, "made_from": "reports/smoke/metrics.json",
     "gates": {"tracking.salsa-test.apf.mpjpe_mm":
                   {"direction": "max", "measured": 8.1, "threshold": 9.8}, ...}}

``direction = "max"`` means lower is better and the value must stay at or below the
threshold; ``"min"`` the opposite. Margins (:data:`GATE_RULES`) are relative with an
absolute floor, so a threshold is never looser than needed to absorb honest noise and
never so tight that a bit-identical re-run could fail.

- :func:`make_baseline`, :func:`update_baseline` -- thresholds from measured metrics.
- :func:`check` -- the rows of the comparison (metric, value, threshold, margin, ok).
- :func:`format_table` -- a fixed-width table of those rows.
"""

from __future__ import annotations

import fnmatch
import json

from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json

BASELINE_SCHEMA = 1

#: (pattern, direction, relative margin, absolute margin): which metrics are gated and how.
#: Patterns are fnmatch patterns over the dotted metric names; ``*`` spans dots.
GATE_RULES = (
    ("tracking.*.apf.mpjpe_mm", "max", 0.25, 1.0),
    ("tracking.*.apf.angle_error_deg_*", "max", 0.25, 0.3),
    ("tracking.*.apf.frames_over_50mm", "max", 0.0, 0.02),
    ("tracking.*.triangulate.mpjpe_mm", "max", 0.25, 1.0),
    ("audio.*.acc1", "min", 0.0, 0.05),
    ("audio.*.f_measure", "min", 0.05, 0.02),
    ("audio.*.local_tempo_within", "min", 0.05, 0.02),
    ("genre.*.window_accuracy", "min", 0.05, 0.02),
    ("motion.*.state_count_error_*", "max", 0.0, 1.0),
    ("motion.*.beats_per_figure_error", "max", 0.0, 0.0),
    ("motion.*.bpm_rel_error", "max", 0.5, 0.005),
    ("synthesis.*.figure_accuracy", "min", 0.05, 0.02),
    ("synthesis.*.tempo_following_share", "min", 0.05, 0.02),
    ("synthesis.*.beat_align_harmonic_mean", "min", 0.15, 0.03),
)
#: Metrics never gated though a rule matches: the librosa comparison and the training
#: takes' true motion (not our system).
NOT_GATED = ("*.librosa.*", "*-truth.*")


def _read_metrics_file(path):
    data = read_json(path, "metrics file (written by `dancebench bench`)")
    if not isinstance(data, dict) or not isinstance(data.get("metrics"), dict):
        raise InputError(f"{path}: expected {{'schema', 'preset', 'seed', 'metrics': {{name: "
                         "number}}}} as written by `dancebench bench`")
    return data


def load_metrics(path):
    """The flat ``{name: number}`` mapping of a bench run's ``metrics.json``."""
    return _read_metrics_file(path)["metrics"]


def update_baseline(metrics_path, baseline_path):
    """Write a baseline made from a run's ``metrics.json``; returns it."""
    data = _read_metrics_file(metrics_path)
    base = make_baseline(data["metrics"], preset=data.get("preset"), seed=data.get("seed"),
                         made_from=str(metrics_path))
    atomic_write(baseline_path, json.dumps(base, indent=1) + "\n")
    return base


def load_baseline(path):
    """Read and validate a baseline file."""
    data = read_json(path, "baseline (make one with `dancebench gate METRICS --update`)")
    if data.get("schema") != BASELINE_SCHEMA:
        raise InputError(f"{path}: baseline schema {data.get('schema')!r}, this version reads "
                         f"schema {BASELINE_SCHEMA}; regenerate it with `dancebench gate "
                         "METRICS --update`")
    for name, gate in data.get("gates", {}).items():
        if gate.get("direction") not in ("max", "min") or "threshold" not in gate:
            raise InputError(f"{path}: gate {name!r} needs direction 'max'/'min' and a threshold")
    return data


def _rule(name):
    if any(fnmatch.fnmatchcase(name, p) for p in NOT_GATED):
        return None
    for pattern, direction, rel, absolute in GATE_RULES:
        if fnmatch.fnmatchcase(name, pattern):
            return direction, rel, absolute
    return None


def make_baseline(metrics, *, preset, seed, made_from=""):
    """A baseline whose thresholds are the measured values plus the rules' margins.

    Parameters
    ----------
    metrics : dict
        Flat metric mapping of a run.
    preset, seed : str, int
        Recorded for the reader.
    made_from : str
        Path of the metrics file, recorded.

    Returns
    -------
    baseline : dict
    """
    gates = {}
    for name in sorted(metrics):
        rule = _rule(name)
        value = metrics[name]
        if rule is None or not isinstance(value, int | float) or value != value:
            continue
        direction, rel, absolute = rule
        margin = max(abs(value) * rel, absolute)
        threshold = value + margin if direction == "max" else value - margin
        if direction == "min" and threshold <= 0:
            continue  # a share or score of 0 cannot fall: such a gate could never fail
        gates[name] = {"direction": direction, "measured": value,
                       "threshold": round(threshold, 6), "margin": round(margin, 6)}
    if not gates:
        raise InputError("no gated metric found in the metrics file; gated patterns: "
                         + ", ".join(p for p, *_ in GATE_RULES))
    return {"schema": BASELINE_SCHEMA, "preset": preset, "seed": seed, "made_from": made_from,
            "rules": [list(r) for r in GATE_RULES], "gates": gates}


def check(metrics, baseline):
    """Compare metrics with a baseline.

    Returns
    -------
    rows : list of dict
        ``name, value, threshold, margin, ok`` per gate; ``margin`` is how far the value
        is on the good side of the threshold (negative = regression). A gated metric that
        is missing or not a number fails.
    """
    rows = []
    for name, gate in sorted(baseline["gates"].items()):
        value = metrics.get(name)
        threshold = gate["threshold"]
        if not isinstance(value, int | float) or value != value:
            rows.append({"name": name, "value": value, "threshold": threshold,
                         "margin": None, "ok": False})
            continue
        margin = threshold - value if gate["direction"] == "max" else value - threshold
        rows.append({"name": name, "value": value, "threshold": threshold,
                     "margin": margin, "ok": margin >= 0})
    return rows


def format_table(rows):
    """A fixed-width text table of :func:`check` rows."""
    width = max([len(r["name"]) for r in rows] + [6])
    lines = [f"{'metric':<{width}}  {'value':>10}  {'threshold':>10}  {'margin':>10}  status"]
    for r in rows:
        value = "missing" if r["margin"] is None else f"{r['value']:10.4g}"
        margin = "" if r["margin"] is None else f"{r['margin']:10.4g}"
        lines.append(f"{r['name']:<{width}}  {value:>10}  {r['threshold']:10.4g}  {margin:>10}  "
                     + ("ok" if r["ok"] else "REGRESSION"))
    return "\n".join(lines)
