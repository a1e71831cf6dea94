"""Regression gates over worlds: a run's ``metrics.json`` against thresholds from report seeds.

A bench run writes ``metrics.json`` schema :data:`METRICS_SCHEMA` (see
:mod:`dancebench.bench.report`): its ``preset``, ``card``, ``config`` and ``seeds``
(report seeds, :mod:`dancebench.bench.seeds`), the flat ``metrics`` (the mean over the
worlds), ``worlds`` (every world's own metrics, keyed by its seed as a string) and,
optionally, ``paper`` (the metrics of the one ``paper``-card world). The gate reads the
worlds themselves; a file of an older bench (schema 1, one world) is refused for gating
with that said.

A run passes a gate when its mean over the worlds and its worst world both lie at or on
the good side of their thresholds. Thresholds are stored unrounded, so a byte-identical
re-run passes every gate. A gate whose threshold lies past the metric's worst possible
value (an F-measure of 0 everywhere) cannot fail on the value, only on the value going
missing or invalid; it stays a gate, so the metric is never silently unlisted.

What fails (exit 1):

- a gated metric missing in a world its gate covers, present in one it does not, or not
  a finite number (NaN, infinity, ``null``, a boolean or a string: booleans are not
  numbers);
- an impossible value of any metric, gated or not (``RANGES``: an error, distance or
  delay below 0; an F-measure, accuracy, share, rate, recall or precision outside
  [0, 1]);
- a metric of the run that the baseline does not gate, unless an ``UNGATED`` entry lists
  it with a reason (a new metric needs a rule or a reason, never silence).

What is refused (:class:`~dancebench.errors.InputError`, exit 2): a schema-1 metrics
file; a run on development seeds (:mod:`dancebench.bench.seeds`: no threshold is fitted
on, and no gate is passed on, a world any rule was tuned on); a baseline of the wrong
shape, of another schema or without gates; a run whose preset, card, config or seeds
differ from the baseline's (both values named); and, on ``--update``, a metric that
neither a rule nor ``UNGATED`` covers and a gated value that is not finite or
impossible (each named with its world).

The thresholds come from :mod:`dancebench.bench.baseline`, the rules and possible values
from :mod:`dancebench.bench.gate_rules`.

- :func:`load_run` -- read and validate a multi-world ``metrics.json``.
- :func:`update_baseline` -- write a baseline made from a run's ``metrics.json``.
- :func:`check` -- gate a run: rows per gate, the ungated metrics, the unlisted ones.
- :func:`format_table` -- a fixed-width table of the rows.
"""

from __future__ import annotations

import json

from dancebench.bench import seeds as bench_seeds
from dancebench.bench import stats
from dancebench.bench.baseline import make_baseline
from dancebench.bench.gate_rules import (
    describe,
    impossible,
    invalid_values,
    is_finite,
    is_number,
    run_names,
    ungated_reason,
)
from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json

METRICS_SCHEMA = 2


def _world_block(path, where, block):
    if not isinstance(block, dict):
        raise InputError(f"{path}: {where} should map metric names to numbers, got "
                         f"{type(block).__name__}")
    for name, value in block.items():
        if value is not None and not is_number(value):
            raise InputError(f"{path}: {where}: metric {name!r} is {describe(value)}; "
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


def update_baseline(metrics_path, baseline_path):
    """Write a baseline made from a run's ``metrics.json``; returns it."""
    base = make_baseline(load_run(metrics_path), made_from=str(metrics_path))
    atomic_write(baseline_path, json.dumps(base, indent=1, allow_nan=False) + "\n")
    return base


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
        elif not is_finite(value):
            row["note"] = f"not a finite number in world {label} ({describe(value)})"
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
        ``ungated``: ``{name: reason}`` of the run's metrics that ``UNGATED`` lists;
        ``unlisted``: names the baseline does not gate and ``UNGATED`` does not list;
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
    blocks = [("family", run_names(run), baseline["gates"])]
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
    bad = invalid_values(run, baseline["gates"], paper or ())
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
