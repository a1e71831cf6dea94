"""Two bench runs side by side: every metric, its change, and whether it left the spread.

``dancebench diff RUN_A RUN_B`` reads two ``metrics.json`` (a run folder or the file) and
lists every metric of either run with both means, the change ``B - A`` (also relative to
A) and a mark where the change lies outside the run-to-run spread.

The rule (documented here, used by the summary's change line too): the spread of a run's
mean is its standard error over the run's worlds, ``s / sqrt(n)``; a change is *marked*
when ``|mean_B - mean_A| > 3 * sqrt(SE_A**2 + SE_B**2)`` (:data:`K_SE`). A metric whose
worlds all agree has no spread, so any change of it is marked; so is every change of a
run of one world (a schema-1 ``metrics.json``), which has no spread to measure. A metric
present in one run only is marked ``new`` or ``gone``. Runs of different presets, cards
or seeds are compared all the same, and the header says they differ.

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
from dancebench.bench.report_html import Table, page, table_html
from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json

#: A change is marked when it exceeds this many combined standard errors.
K_SE = 3.0
HEADER = ["metric", "A", "B", "change", "change %", f"{K_SE:g} SE", "outside spread"]


def load_run(path):
    """Read a run's ``metrics.json`` (the file, or a run folder holding it).

    Returns
    -------
    dict
        ``path``, ``meta`` (preset, card, config, seeds) and ``worlds``: ``{name: [value
        per world]}`` (one value for a schema-1 file).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "metrics.json"
    doc = read_json(path, "run metrics")
    if not isinstance(doc, dict) or not isinstance(doc.get("metrics"), dict):
        raise InputError(f"{path}: expected a bench metrics.json with a 'metrics' mapping")
    blocks = list(doc["worlds"].values()) if isinstance(doc.get("worlds"), dict) else [
        doc["metrics"]]
    names = sorted({n for b in blocks for n in b} | set(doc["metrics"]))
    worlds = {n: [float(b[n]) for b in blocks if _finite(b.get(n))] for n in names}
    meta = {k: doc.get(k) for k in ("preset", "card", "config", "seeds", "seed")}
    return {"path": str(path), "meta": meta, "worlds": worlds}


def _finite(v):
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _mean_se(values):
    if not values:
        return math.nan, math.nan
    x = np.asarray(values, dtype=float)
    se = float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan
    return float(x.mean()), se


def compare(a, b):
    """One row per metric of either run (sorted by name).

    Parameters
    ----------
    a, b : dict
        :func:`load_run` results; ``a`` is the reference.

    Returns
    -------
    list of dict
        ``name``, ``a``, ``b`` (means, NaN where absent), ``delta``, ``rel`` (delta over
        ``|a|``, NaN when ``a`` is 0), ``limit`` (``K_SE`` combined SE, NaN when a run
        has no spread), ``mark``: ``"changed"``, ``"new"``, ``"gone"`` or ``""``.
    """
    rows = []
    for name in sorted(set(a["worlds"]) | set(b["worlds"])):
        ma, sa = _mean_se(a["worlds"].get(name, []))
        mb, sb = _mean_se(b["worlds"].get(name, []))
        delta = mb - ma
        rel = delta / abs(ma) if math.isfinite(ma) and ma != 0 else math.nan
        limit = K_SE * math.hypot(sa, sb)
        if math.isnan(ma) and math.isnan(mb):
            mark = ""
        elif math.isnan(ma) or math.isnan(mb):
            mark = "new" if math.isnan(ma) else "gone"
        elif math.isnan(limit):
            mark = "changed" if delta != 0 else ""
        else:
            mark = "changed" if abs(delta) > limit else ""
        rows.append({"name": name, "a": ma, "b": mb, "delta": delta, "rel": rel,
                     "limit": limit, "mark": mark})
    return rows


def changed(rows):
    """The rows whose change lies outside the spread (or that one run lacks)."""
    return [r for r in rows if r["mark"]]


def _cells(r):
    n = r["name"]
    rel = "n/a" if math.isnan(r["rel"]) else f"{100 * r['rel']:+.1f} %"
    limit = "-" if math.isnan(r["limit"]) else fmt(r["limit"], n)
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
    lines.append(f"{len(changed(rows))} of {len(rows)} metrics changed beyond the spread "
                 f"(|B - A| > {K_SE:g} SE of the two runs' worlds; see dancebench.bench.diff).")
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

