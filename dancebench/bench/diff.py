"""Two bench runs side by side: every metric, its change, and whether it left the spread.

``dancebench diff RUN_A RUN_B`` reads two ``metrics.json`` (a run folder or the file) and
lists every metric of either run with both means, the change ``B - A`` (also relative to
A) and a mark where the change lies outside the run-to-run spread.

The rule (documented here, used by the summary's change line too), with ``K = 3``
(:data:`K_SE`):

- *Paired*, when the two runs share worlds (the same seeds, the usual case): the change
  of each shared world ``d_i = B_i - A_i``; the change is ``mean(d)`` and it is *marked*
  when ``|mean(d)| > K * SE(d)``, ``SE(d) = s_d / sqrt(n)``. A bench is deterministic per
  seed, so this asks whether the change is consistent over the worlds rather than the
  spread of one world to another (which a different rig per world makes wide).
- *Unpaired*, when they share none: ``|mean_B - mean_A| > K * sqrt(SE_A**2 + SE_B**2)``,
  each ``SE`` over its run's worlds.
- With no spread to measure (all changes equal, or one world) any change larger than
  rounding (:data:`TOLERANCE` relative) is marked. A metric present in one run only is
  marked ``new`` or ``gone``. Runs of different presets, cards or seeds are compared all
  the same, and the header says they differ.

- :func:`load_run` -- a run's metrics and its per-world values.
- :func:`compare` -- one row per metric.
- :func:`changed` -- the marked rows.
- :func:`diff_markdown`, :func:`write_diff_html` -- the two renderings.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from dancebench.bench.formats import fmt, fmt_delta
from dancebench.bench.gate_rules import is_finite
from dancebench.bench.report_html import Table, page, table_html
from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json

#: A change is marked when it exceeds this many standard errors.
K_SE = 3.0
#: Relative size of a change taken as rounding, never marked.
TOLERANCE = 1e-9
HEADER = ["metric", "A", "B", "change", "change %", f"{K_SE:g} SE", "outside spread"]


def load_run(path):
    """Read a run's ``metrics.json`` (the file, or a run folder holding it).

    Returns
    -------
    dict
        ``path``, ``meta`` (preset, card, config, seeds) and ``worlds``: ``{name: {world
        label: value}}`` with the finite values only (a schema-1 file is one world,
        labelled by its seed).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "metrics.json"
    doc = read_json(path, "run metrics")
    if not isinstance(doc, dict) or not isinstance(doc.get("metrics"), dict):
        raise InputError(f"{path}: expected a bench metrics.json with a 'metrics' mapping")
    blocks = doc["worlds"] if isinstance(doc.get("worlds"), dict) else {
        str(doc.get("seed")): doc["metrics"]}
    worlds = run_worlds(blocks)
    worlds.update({n: {} for n in doc["metrics"] if n not in worlds})
    meta = {k: doc.get(k) for k in ("preset", "card", "config", "seeds", "seed")}
    return {"path": str(path), "meta": meta, "worlds": worlds}


def run_worlds(blocks):
    """``{name: {label: value}}`` from ``{label: {name: value}}``, finite values only."""
    names = sorted({n for b in blocks.values() for n in b})
    return {n: {w: float(b[n]) for w, b in blocks.items() if is_finite(b.get(n))}
            for n in names}


def _mean_se(values):
    if not values:
        return math.nan, math.nan
    x = np.asarray(values, dtype=float)
    se = float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan
    return float(x.mean()), se


def _change(wa, wb):
    """``(delta, limit)`` of one metric's world values: paired when they share worlds."""
    ma, sa = _mean_se(list(wa.values()))
    mb, sb = _mean_se(list(wb.values()))
    shared = sorted(set(wa) & set(wb))
    if shared:
        delta, se = _mean_se([wb[w] - wa[w] for w in shared])
    else:
        delta, se = mb - ma, math.hypot(sa, sb)
    return ma, mb, delta, K_SE * se


def _mark(ma, mb, delta, limit):
    if math.isnan(ma) and math.isnan(mb):
        return ""
    if math.isnan(ma) or math.isnan(mb):
        return "new" if math.isnan(ma) else "gone"
    if abs(delta) <= TOLERANCE * max(1.0, abs(ma)):
        return ""
    if math.isnan(limit) or limit == 0:
        return "changed"
    return "changed" if abs(delta) > limit else ""


def compare(a, b):
    """One row per metric of either run (sorted by name).

    Parameters
    ----------
    a, b : dict
        :func:`load_run` results; ``a`` is the reference.

    Returns
    -------
    list of dict
        ``name``, ``a``, ``b`` (means over each run's worlds, NaN where absent),
        ``delta`` (the paired mean change over shared worlds, else ``b - a``), ``rel``
        (delta over ``|a|``, NaN when ``a`` is 0), ``limit`` (``K_SE`` standard errors,
        NaN when there is no spread), ``mark``: ``"changed"``, ``"new"``, ``"gone"`` or
        ``""``.
    """
    rows = []
    for name in sorted(set(a["worlds"]) | set(b["worlds"])):
        ma, mb, delta, limit = _change(a["worlds"].get(name, {}), b["worlds"].get(name, {}))
        rel = delta / abs(ma) if math.isfinite(ma) and ma != 0 else math.nan
        rows.append({"name": name, "a": ma, "b": mb, "delta": delta, "rel": rel,
                     "limit": limit, "mark": _mark(ma, mb, delta, limit)})
    return rows


def changed(rows):
    """The rows whose change lies outside the spread (or that one run lacks)."""
    return [r for r in rows if r["mark"]]


def _cells(r):
    n = r["name"]
    rel = "n/a" if math.isnan(r["rel"]) else "0 %" if r["rel"] == 0 else \
        f"{100 * r['rel']:+.1f} %"
    limit = "-" if math.isnan(r["limit"]) else "0" if r["limit"] == 0 else fmt(r["limit"], n)
    return [n, fmt(r["a"], n), fmt(r["b"], n), fmt_delta(r["delta"], n), rel, limit,
            r["mark"]]


def _describe(run):
    m = run["meta"]
    seeds = m["seeds"] if m["seeds"] is not None else [m["seed"]]
    return (f"{run['path']} (preset {m['preset']}, card {m['card']}, config {m['config']}, "
            f"{len(seeds)} worlds: seeds {', '.join(map(str, seeds))})")


def _intro(a, b, rows):
    lines = [f"A: {_describe(a)}", f"B: {_describe(b)}"]
    differ = [k for k in ("preset", "card", "config", "seeds") if a["meta"][k] != b["meta"][k]]
    if differ:
        lines.append(f"The runs differ in {', '.join(differ)}: their metrics are compared "
                     "all the same.")
    marked = changed(rows)
    lines.append(f"{len(marked)} of {len(rows)} metrics changed beyond the spread "
                 f"(|B - A| > {K_SE:g} SE of the change over the worlds; see "
                 "dancebench.bench.diff)" + (": " + ", ".join(
                     f"{r['name']} ({r['mark']})" for r in marked) if marked else "") + ".")
    return lines


def diff_markdown(a, b, rows=None):
    """The diff as Markdown: the two runs, the count marked, the table of every metric."""
    rows = compare(a, b) if rows is None else rows
    out = ["# dancebench diff", ""]
    for line in _intro(a, b, rows):
        out += [line, ""]
    out.append("| " + " | ".join(HEADER) + " |")
    out.append("|" + "---|" * len(HEADER))
    for r in rows:
        cells = _cells(r)
        if r["mark"]:
            cells = [f"**{c}**" if c else c for c in cells]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def write_diff_html(out, a, b, rows=None):
    """Write ``diff.html`` (and ``diff.md``) into ``out``; returns the HTML path."""
    rows = compare(a, b) if rows is None else rows
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    body = [f"<p>{html.escape(line)}</p>" for line in _intro(a, b, rows)]
    table = Table(HEADER, [_cells(r) for r in rows], "every metric; marked rows are bold")
    body.append(table_html(table, marked=[bool(r["mark"]) for r in rows]))
    atomic_write(out / "diff.md", diff_markdown(a, b, rows))
    atomic_write(out / "diff.html", page("dancebench diff", body))
    return out / "diff.html"

