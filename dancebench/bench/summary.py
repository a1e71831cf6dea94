"""The summary at the top of a bench report, and ``summary.json`` for dashboards.

One row per headline figure of each stage (:data:`HEADLINES`): its value in each world
of the family (the mean over the world's recordings, or a share over its models), then
over the worlds the mean with its 95 % interval and the 5th percentile from the worse
end (:func:`dancebench.bench.stats.summarise`), beside the paper's number where the paper
has one (:data:`dancebench.metrics.synthesis.PAPER`; it reports no tracking error in
mm nor beat or genre scores), the best peer's on the same worlds (librosa for beats and
tempo, the triangulation baseline for tracking) and the target.

The targets are those of issue 12 (the honest benchmark), in one table,
:data:`TARGETS`. A target is judged on the figure its wording names: "on every rig"
on the worst world, a share "on >= x of" on the mean over the worlds.

The change line compares the run with the previous one (:mod:`dancebench.bench.diff`'s
rule): by default the most recently written ``metrics.json`` of the same preset in a
sibling folder of the output root (e.g. the ``reports/smoke`` a new smoke run replaces);
``dancebench bench --against RUN`` names the run instead (:func:`restate`).

- :data:`TARGETS`, :data:`HEADLINES` -- what the summary shows.
- :func:`summary_rows` -- the rows, from a bench's ``metrics.json`` content.
- :func:`previous_run` -- the default run to compare with.
- :func:`summary` -- ``summary.json``'s content; :func:`summary_section` its table.
- :func:`restate` -- rewrite a written report's summary against another run.
"""

from __future__ import annotations

import fnmatch
import json
from dataclasses import dataclass
from pathlib import Path

from dancebench.bench import diff
from dancebench.bench.formats import fmt, fmt_interval
from dancebench.bench.gate_rules import is_finite
from dancebench.bench.report_html import (
    SUMMARY_BEGIN,
    SUMMARY_END,
    Section,
    Table,
    markdown_section,
    replace_block,
    section_html,
)
from dancebench.bench.stats import direction, summarise
from dancebench.errors import InputError
from dancebench.files import atomic_write, read_json
from dancebench.metrics.synthesis import PAPER
from dancebench.outdir import MARKER

SUMMARY_SCHEMA = 1

#: Issue 12's targets: ``key: (comparison, value, judged on, wording)``.
TARGETS = {
    "mpjpe": ("<=", 10.0, "worst", "<= 10 mm on every rig"),
    "beat_f": (">=", 0.90, "mean", ">= 0.90"),
    "acc1": (">=", 0.95, "mean", ">= 0.95"),
    "genre": (">=", 0.95, "mean", ">= 0.95"),
    "unknown": (">=", 0.90, "mean", ">= 0.90 of windows"),
    "states": (">=", 0.90, "mean", "within 2 on >= 90 % of HMMs"),
    "beats": (">=", 0.95, "mean", "exact on >= 95 % of figures"),
}


@dataclass(frozen=True)
class Headline:
    """One summary row: which metrics make a world's value, and how."""

    stage: str
    label: str
    metric: str  # fnmatch pattern of the metric names averaged in a world
    unit: str  # a name whose unit formats the row (dancebench.bench.formats)
    exclude: str = ""  # pattern of names left out (the peers' rows, under the same stem)
    peer: str = ""  # pattern of the best peer's metric names
    peer_name: str = ""
    share_within: float | None = None  # a share of |value| <= this instead of the mean
    target: str = ""  # key of TARGETS
    paper: str = "-"


def _paper_states():
    return ", ".join(f"{g} {p['torso']}/{p['upper']}/{p['lower']}" for g, p in PAPER.items())


HEADLINES = (
    Headline("tracking", "MPJPE, APF (mm)", "tracking.*.apf.mpjpe_mm", "x.mpjpe_mm",
             peer="tracking.*.triangulate.mpjpe_mm", peer_name="triangulation",
             target="mpjpe"),
    Headline("beats/tempo", "beat F-measure", "audio.*.f_measure", "x.f_measure",
             exclude="audio.*.*.*", peer="audio.*.librosa.f_measure",
             peer_name="librosa", target="beat_f"),
    Headline("beats/tempo", "tempo Acc1", "audio.*.acc1", "x.acc1",
             exclude="audio.*.*.*", peer="audio.*.librosa.acc1", peer_name="librosa",
             target="acc1"),
    Headline("genre", "window accuracy", "genre.*.window_accuracy", "x.accuracy",
             target="genre"),
    Headline("genre", "unknown rejected", "genre.unknown*.unknown_rate", "x.rate",
             target="unknown"),
    Headline("motion models", "state counts within 2 (share)",
             "motion.*.state_count_error_*", "x.share", share_within=2.0, target="states",
             paper=_paper_states() + " (torso/upper/lower)"),
    Headline("motion models", "beats per figure exact (share)",
             "motion.*.beats_per_figure_error", "x.share", share_within=0.0, target="beats",
             paper=", ".join(f"{g} {p['beats']}" for g, p in PAPER.items())),
    Headline("synthesis", "right figure (share of windows)", "synthesis.*.figure_accuracy",
             "x.share"),
    Headline("synthesis", "beat alignment, BAS AIST++", "synthesis.*.beat_align_aist",
             "x.score", exclude="synthesis.*-truth.*"),
)


def _world_value(metrics, pattern, exclude="", share_within=None):
    values = [float(v) for n, v in metrics.items() if fnmatch.fnmatchcase(n, pattern)
              and not (exclude and fnmatch.fnmatchcase(n, exclude)) and is_finite(v)]
    if not values:
        return None
    if share_within is not None:
        return sum(abs(v) <= share_within for v in values) / len(values)
    return sum(values) / len(values)


def _over_worlds(worlds, pattern, exclude="", share_within=None, which="higher"):
    values = [_world_value(m, pattern, exclude, share_within) for m in worlds.values()]
    values = [v for v in values if v is not None]
    return summarise(values, which) if values else None


def _met(target, st):
    if not target or st is None:
        return None
    op, value, judged, _ = TARGETS[target]
    x = st["worst"] if judged == "worst" else st["mean"]
    return bool(x <= value) if op == "<=" else bool(x >= value)


def summary_rows(doc):
    """The summary's rows from a bench's ``metrics.json`` content (schema 2).

    Returns
    -------
    list of dict
        ``stage``, ``label``, ``n`` (worlds), ``mean``, ``lo``, ``hi``, ``p5``, ``worst``
        (``None`` when no world has the metric), ``peer``/``peer_name`` (the peer's mean),
        ``paper`` (text), ``target`` (wording), ``met`` (``True``/``False``/``None``)
        and, when the paper card world ran, ``paper_card`` (its value, or ``None``).
    """
    rows = []
    for h in HEADLINES:
        which = "higher" if h.share_within is not None else direction(h.metric)
        st = _over_worlds(doc["worlds"], h.metric, h.exclude, h.share_within, which)
        peer = _over_worlds(doc["worlds"], h.peer, which=which) if h.peer else None
        row = {"stage": h.stage, "label": h.label, "unit": h.unit,
               "n": 0 if st is None else st["n"], "paper": h.paper,
               "peer_name": h.peer_name, "peer": None if peer is None else peer["mean"],
               "target": TARGETS[h.target][3] if h.target else "-",
               "met": _met(h.target, st)}
        for key in ("mean", "lo", "hi", "p5", "worst"):
            row[key] = None if st is None else st[key]
        if "paper" in doc:
            row["paper_card"] = _world_value(doc["paper"], h.metric, h.exclude, h.share_within)
        rows.append(row)
    return rows


def previous_run(out, preset):
    """The most recent other run of ``preset`` beside ``out`` (its folder), or ``None``.

    Sibling folders of ``out`` that dancebench made (they hold the output-folder marker,
    :data:`dancebench.outdir.MARKER`), whose name does not start with a dot and whose
    ``metrics.json`` is a regular file of a bench run with ``"preset": preset``; the
    newest by modification time. Anything else beside ``out`` is never opened.
    """
    out = Path(out).resolve()
    found = []
    for path in out.parent.glob("*/metrics.json"):
        if (path.parent == out or path.parent.name.startswith(".")
                or not (path.parent / MARKER).is_file()):
            continue
        try:
            doc = read_json(path, "metrics file")
        except InputError:  # not a regular file, too large or not JSON: not a bench run
            continue
        if isinstance(doc, dict) and doc.get("preset") == preset and "worlds" in doc:
            found.append((path.stat().st_mtime, path.parent))
    return max(found)[1] if found else None


def _change(doc, against):
    if against is None:
        return {"against": None, "line": "No previous run of this preset in the output "
                                          "root to compare with."}
    a = diff.load_run(against)
    b = {"path": "this run", "meta": {}, "worlds": diff.run_worlds(doc["worlds"])}
    marked = diff.changed(diff.compare(a, b))
    shown = ", ".join(f"{r['name']} ({fmt(r['a'], r['name'])} -> {fmt(r['b'], r['name'])})"
                      if r["mark"] not in ("new", "gone") else f"{r['name']} ({r['mark']})"
                      for r in marked[:3])
    more = f" and {len(marked) - 3} more" if len(marked) > 3 else ""
    line = (f"Against {a['path']}: " + (f"{len(marked)} metric(s) changed beyond the "
            f"run-to-run spread: {shown}{more} (dancebench diff lists them all)."
            if marked else "no metric changed beyond the run-to-run spread."))
    return {"against": a["path"], "changed": [r["name"] for r in marked], "line": line}


def summary(doc, *, against=None):
    """``summary.json``'s content: the rows, the targets met, the change line."""
    rows = summary_rows(doc)
    return {"schema": SUMMARY_SCHEMA, "preset": doc["preset"], "card": doc["card"],
            "config": doc["config"], "seeds": doc["seeds"], "rows": rows,
            "targets_met": sum(r["met"] is True for r in rows),
            "targets": sum(r["met"] is not None for r in rows),
            "change": _change(doc, against)}


def summary_section(summ):
    """The summary as a report section: the table and the change line."""
    header = ["stage", "headline", "worlds", "mean [95 % interval]", "p5 (worse end)",
              "paper", "best peer", "target", "met"]
    card = any("paper_card" in r for r in summ["rows"])
    header[6:6] = ["paper card world"] if card else []
    rows = []
    for r in summ["rows"]:
        u = r["unit"]
        value = "n/a" if r["mean"] is None else fmt_interval(r["mean"], r["lo"], r["hi"], u)
        peer = "-" if r["peer"] is None else f"{fmt(r['peer'], u)} ({r['peer_name']})"
        met = {True: "yes", False: "NO", None: "-"}[r["met"]]
        row = [r["stage"], r["label"], r["n"], value,
               "-" if r["p5"] is None else fmt(r["p5"], u), r["paper"], peer, r["target"], met]
        if card:
            row.insert(6, "-" if r.get("paper_card") is None else fmt(r["paper_card"], u))
        rows.append(row)
    text = (f"{summ['targets_met']} of {summ['targets']} targets met over "
            f"{len(summ['seeds'])} worlds. {summ['change']['line']}\n\n"
            "Each world's value is the mean over its recordings (a share over its models "
            "for the motion rows); p5 is the 5th percentile from the worse end over the "
            "worlds; the paper's own world is not part of it. Targets are issue 12's "
            "(dancebench.bench.summary.TARGETS).")
    return Section("Summary", text, [Table(header, rows)])


def write_summary(out, doc, *, against=None):
    """Write ``summary.json`` into ``out``; returns its report section."""
    summ = summary(doc, against=against)
    atomic_write(Path(out) / "summary.json", json.dumps(summ, indent=1, allow_nan=True))
    return summary_section(summ)


def restate(out, against):
    """Rewrite the summary of the report in ``out`` against the run ``against``.

    ``summary.json`` and the summary block of ``report.md`` and ``report.html`` are
    replaced; the rest of the report is left as it is.
    """
    out = Path(out)
    doc = json.loads((out / "metrics.json").read_text())
    section = write_summary(out, doc, against=against)
    blocks = {"report.md": "\n".join([SUMMARY_BEGIN, "", *markdown_section(section),
                                      SUMMARY_END]),
              "report.html": "\n".join([SUMMARY_BEGIN, section_html(section, "summary", out),
                                        SUMMARY_END])}
    for name, block in blocks.items():
        text = replace_block((out / name).read_text(), block)
        if text is None:
            raise InputError(f"{out / name}: no summary block to restate; expected a report "
                             "written by dancebench bench")
        atomic_write(out / name, text)
