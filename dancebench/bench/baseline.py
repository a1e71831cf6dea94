"""Baselines: gate thresholds from the spread of a run over its report-seed worlds.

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

Offers :func:`make_baseline` (thresholds from a run's worlds) and :func:`load_baseline`
(read and validate a baseline).
"""

from __future__ import annotations

import math

import numpy as np

from dancebench.bench import seeds as bench_seeds
from dancebench.bench import stats
from dancebench.bench.gate_rules import (
    GATE_RULES,
    K,
    describe,
    gate_rule,
    impossible,
    invalid_values,
    is_finite,
    run_names,
    ungated_reason,
)
from dancebench.errors import InputError
from dancebench.files import read_json

BASELINE_SCHEMA = 2
GATE_FIELDS = ("direction", "n", "mean", "worst", "spread", "margin", "mean_threshold",
               "worst_threshold", "worlds")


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
            why = impossible(name, v) if is_finite(v) else f"not a finite number ({describe(v)})"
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
        a metric is covered by neither a rule nor ``UNGATED``; a gated value is not
        finite or impossible in some world; no metric is gated at all.
    """
    bench_seeds.check_report_seeds(run["seeds"])
    names = run_names(run) | set(run["paper"] or {})
    unlisted = sorted(n for n in names if gate_rule(n) is None and ungated_reason(n) is None)
    if unlisted:
        raise InputError(f"{len(unlisted)} metric(s) neither gated nor listed as ungated: "
                         + ", ".join(unlisted) + "; add a GATE_RULES rule or an UNGATED "
                         "reason in dancebench/bench/gate_rules.py")
    gates = _gates(run_names(run), run["worlds"])
    paper = None if run["paper"] is None else _gates(set(run["paper"]), {"paper": run["paper"]})
    bad = invalid_values(run, gates, paper or ())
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


def _gate_ok(gate):
    return (isinstance(gate, dict) and gate.get("direction") in ("lower", "higher")
            and all(is_finite(gate.get(f)) for f in GATE_FIELDS[1:-1])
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
                             + ", ".join(GATE_FIELDS[2:-1]) + " (spread and margin >= 0) "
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
