"""The benchmark report: ``report.md``, a self-contained ``report.html`` and ``metrics.json``.

A report is a list of :class:`Section` (a heading, prose, tables as rows, figures as
PNG files) plus the flat metrics and an environment record. The Markdown links the
figures beside it; the HTML embeds them (base64), so the one file can be mailed or
attached to a CI run.

A bench over N worlds (:func:`write_bench_report`) writes each world's own report into
``worlds/LABEL/`` and, at the top, the summary (:mod:`dancebench.bench.summary`: one
row per stage against the paper, the peers and the targets, and what changed since the
previous run; also written as ``summary.json``), every metric's distribution over the
worlds (mean, 95 % interval, 5th percentile from the worse end, worst;
:mod:`dancebench.bench.stats`) beside the paper card world, then each world's tables
folded. Rendering is :mod:`dancebench.bench.report_html`, number formats
:mod:`dancebench.bench.formats`. Its ``metrics.json`` (schema :data:`BENCH_SCHEMA`) is::

    {"schema": 2, "preset": "smoke", "card": "family", "config": "reference",
     "seeds": [10000, 10001, 10002],
     "metrics": {name: mean over the worlds},
     "worlds": {"10000": {name: value}, ...},
     "paper": {name: value}}                  # only when the paper card world ran

- :class:`Section`, :class:`Table` -- the report's content.
- :class:`StageMonitor` -- wall time and peak memory (process + children) of a stage.
- :func:`environment` -- versions, machine, seed and config hash.
- :func:`write_report` -- one world's three files, written atomically.
- :func:`bench_metrics` -- the schema-2 ``metrics.json`` content of a bench.
- :func:`write_bench_report` -- the report of a bench over N worlds.
- :func:`write_bench_pages` -- its top files from the metrics and the world sections.
"""

from __future__ import annotations

import json
import math
import os
import platform
import threading
import time
from importlib import metadata
from pathlib import Path

import psutil

from dancebench.bench.formats import fmt, fmt_interval
from dancebench.bench.report_html import Section, Table, html_report, markdown
from dancebench.bench.stats import direction, summarise
from dancebench.bench.summary import previous_run, write_summary
from dancebench.files import atomic_write

__all__ = ["Section", "Table", "StageMonitor", "environment", "write_report", "bench_metrics",
           "write_bench_report"]

METRICS_SCHEMA = 1
BENCH_SCHEMA = 2
PACKAGES = ("numpy", "scipy", "mujoco", "pyrender", "opencv-contrib-python-headless",
            "hmmlearn", "librosa", "mir_eval", "dask", "distributed")


def write_report(out, sections, metrics, *, title, preset, seed, env):
    """Write ``report.md``, ``report.html`` and ``metrics.json`` into ``out``.

    Parameters
    ----------
    out : path-like
        Report directory; figures named in the sections must already be in it.
    sections : list of Section
    metrics : dict
        Flat ``{name: number}``.
    title : str
    preset : str
    seed : int
    env : dict
        The environment record (:func:`environment` plus per-stage timings).
    """
    out = Path(out)
    env_section = Section("Environment", tables=[Table(["key", "value"],
                                                       [[k, v] for k, v in _flatten(env)])])
    sections = list(sections) + [env_section]
    atomic_write(out / "metrics.json", json.dumps(
        {"schema": METRICS_SCHEMA, "preset": preset, "seed": seed,
         "metrics": dict(sorted(metrics.items()))}, indent=1, allow_nan=True))
    atomic_write(out / "environment.json", json.dumps(env, indent=1, default=str))
    atomic_write(out / "report.md", markdown(sections, title))
    atomic_write(out / "report.html", html_report(sections, title, out))


def bench_metrics(worlds, *, preset, card, config):
    """The ``metrics.json`` content of a bench over N worlds (schema :data:`BENCH_SCHEMA`).

    Parameters
    ----------
    worlds : dict
        ``{label: flat metrics}`` in seed order; the label ``"paper"`` is the paper card
        world, kept apart from the family.
    preset, card, config : str
        Bench preset, world card of the family, bench config name.

    Returns
    -------
    dict
        ``metrics`` holds each metric's mean over the family's worlds with a finite value
        (NaN where none has one), ``worlds`` every family world's own metrics, ``paper``
        the paper card world's (absent when it did not run).
    """
    family = {w: m for w, m in worlds.items() if w != "paper"}
    names = sorted({n for m in family.values() for n in m})
    mean = {}
    for name in names:
        values = [float(m[name]) for m in family.values() if _finite(m.get(name))]
        mean[name] = sum(values) / len(values) if values else float("nan")
    doc = {"schema": BENCH_SCHEMA, "preset": preset, "card": card, "config": config,
           "seeds": [int(w) for w in family], "metrics": mean,
           "worlds": {w: dict(sorted(m.items())) for w, m in family.items()}}
    if "paper" in worlds:
        doc["paper"] = dict(sorted(worlds["paper"].items()))
    return doc


def _finite(v):
    return isinstance(v, int | float) and math.isfinite(v)


def _distribution_row(name, doc):
    values = [m[name] for m in doc["worlds"].values() if _finite(m.get(name))]
    which = direction(name)
    if not values:
        return [name, 0, "n/a", "-", "-", "-"]
    st = summarise(values, which)
    best = st["max"] if which == "higher" else st["min"] if which == "lower" else None
    return [name, st["n"], fmt_interval(st["mean"], st["lo"], st["hi"], name),
            *("-" if v is None else fmt(v, name) for v in (st["p5"], st["worst"], best))]


def _distribution_sections(doc):
    """One folded section per stage: every metric's distribution over the worlds."""
    paper = doc.get("paper")
    header = ["metric", "worlds", "mean [95 % interval]", "p5 (worse end)", "worst", "best"]
    header += ["paper card"] if paper is not None else []
    tables = {}
    for name in doc["metrics"]:
        row = _distribution_row(name, doc)
        if paper is not None:
            row.append(fmt(paper[name], name) if name in paper else "-")
        tables.setdefault(name.split(".")[0], []).append(row)
    return [Section(f"Distributions: {stage}", tables=[Table(header, rows, f"{stage} metrics")],
                    folded=True) for stage, rows in tables.items()]


def bench_title(doc, *, dev=False):
    """The title of a bench report: preset, number of worlds, card, seeds, their kind."""
    seeds, card = doc["seeds"], doc["card"]
    span = f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}-{seeds[-1]}"
    what = "development seeds, not a report" if dev else "report seeds"
    family = f"the {card} card" if card else "the world's default card"
    return f"dancebench {doc['preset']}: {len(seeds)} worlds of {family} ({span}, {what})"


def write_bench_report(out, worlds, *, preset, card, config, env, dev=False, against=None):
    """Write the report of a bench over N worlds into ``out``.

    Each world's report (with its figures) goes to ``out/worlds/LABEL/report.md`` and
    ``report.html``; the top report (:func:`write_bench_pages`) opens on the summary,
    then gives every metric's distribution over the family's worlds beside the paper
    card value, then each world's tables folded. Figures named by a world's sections
    must already be in its folder.

    Parameters
    ----------
    out : path-like
    worlds : dict
        ``{label: (world, metrics, sections)}`` in seed order, the paper card world under
        ``"paper"``; ``world`` has ``seed`` and ``card``.
    preset, card, config : str
    env : dict
        The environment record.
    dev : bool
        Development seeds: the title says this is not a report.
    against : path-like, optional
        The run the summary's change line compares with (default: the previous run,
        :func:`dancebench.bench.summary.previous_run`).
    """
    out = Path(out)
    doc = bench_metrics({w: m for w, (_, m, _) in worlds.items()}, preset=preset, card=card,
                        config=config)
    folded = []
    for label, (world, _, sections) in worlds.items():
        name = "the paper card" if label == "paper" else f"seed {world.seed}"
        wtitle = f"dancebench {preset}, world {label} ({world.card or 'default'} card, seed " \
                 f"{world.seed})"
        _write_pages(out / "worlds" / label, sections, wtitle)
        tables = [Table(t.header, t.rows, f"{s.title}: {t.caption}" if t.caption else s.title)
                  for s in sections for t in s.tables]
        folded.append(Section(f"World {label} ({name})",
                              "Its full report, with the figures, is linked above.", tables,
                              folded=True, link=f"worlds/{label}/report.html"))
    paper_seed = worlds["paper"][0].seed if "paper" in worlds else None
    write_bench_pages(out, doc, folded, title=bench_title(doc, dev=dev), env=env,
                      against=against, paper_seed=paper_seed)


def write_bench_pages(out, doc, world_sections, *, title, env, against=None, paper_seed=None):
    """Write a bench's ``metrics.json``, ``summary.json``, ``report.md`` and ``report.html``.

    Parameters
    ----------
    out : path-like
    doc : dict
        The :func:`bench_metrics` content.
    world_sections : list of Section
        Shown after the distributions (each world's tables, folded).
    title : str
    env : dict
    against : path-like, optional
        Run the summary compares with; default the previous run of the preset beside
        ``out`` (:func:`dancebench.bench.summary.previous_run`), if any.
    paper_seed : int, optional
        Seed of the paper card world, named in the text.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    against = previous_run(out, doc["preset"]) if against is None else against
    summary = write_summary(out, doc, against=against)
    seeds = doc["seeds"]
    paper_note = ("\n\nThe paper card column is the paper's own world (seed "
                  f"{paper_seed}), not part of the distribution." if paper_seed is not None
                  else "")
    intro = Section(
        "Distributions over the worlds",
        f"Every metric over the {len(seeds)} worlds: the mean with its 95 % t-interval, "
        "the 5th percentile from the worse end, the worst and the best world; p5 and worst "
        "are '-' for a count with no better end (dancebench.bench.stats). The interval is "
        "Student's t over the worlds, not clipped to the metric's range; a metric that "
        "some worlds lack (a figure with one repetition has no fidelity score) counts only "
        "the worlds that have it. One section per stage follows, folded." + paper_note)
    env_section = Section("Environment", tables=[Table(["key", "value"],
                                                       [[k, v] for k, v in _flatten(env)])],
                          folded=True)
    from dancebench.bench.leaderboard import leaderboard_section

    sections = [leaderboard_section(doc), intro, *_distribution_sections(doc), *world_sections,
                env_section]
    atomic_write(out / "metrics.json", json.dumps(doc, indent=1, allow_nan=True))
    atomic_write(out / "environment.json", json.dumps(env, indent=1, default=str))
    atomic_write(out / "report.md", markdown(sections, title, summary=summary))
    atomic_write(out / "report.html", html_report(sections, title, out, summary=summary))


def _write_pages(out, sections, title):
    """``report.md`` and ``report.html`` of sections whose figures are in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "report.md", markdown(sections, title))
    atomic_write(out / "report.html", html_report(sections, title, out))


def _flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def environment(*, seed, config_hash):
    """Versions, machine, seed and config hash of a run."""
    versions = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = "not installed"
    return {"seed": seed, "config_hash": config_hash, "python": platform.python_version(),
            "machine": f"{platform.machine()} {platform.system()} {os.cpu_count()} cores "
                       f"{psutil.virtual_memory().total / 2**30:.0f} GiB",
            "versions": versions}


class StageMonitor:
    """Measure a stage's wall time, CPU time and peak resident memory of this process tree.

    Use as ``with StageMonitor() as m: ...``; then ``m.wall_s``, ``m.cpu_s`` and
    ``m.peak_mb``. Memory and CPU time are sampled every ``interval_s`` seconds over the
    process and all its children (``psutil``); ``cpu_s`` is the user + system time the
    tree spent during the stage (a child's time after its last sample is missed), which
    unlike the wall time does not grow when other work shares the machine.
    """

    def __init__(self, interval_s=0.2):
        self.interval_s = interval_s
        self.wall_s = 0.0
        self.cpu_s = 0.0
        self.peak_mb = 0.0
        self._stop = threading.Event()
        self._cpu_first, self._cpu_last = {}, {}

    def _processes(self):
        me = psutil.Process()
        return [me, *me.children(recursive=True)]

    def _measure(self):
        """Update the CPU times seen per process; returns the resident MB of the tree."""
        total = 0
        for p in self._processes():
            try:
                with p.oneshot():
                    total += p.memory_info().rss
                    t = p.cpu_times()
            except psutil.Error:
                continue
            self._cpu_first.setdefault(p.pid, t.user + t.system)
            self._cpu_last[p.pid] = t.user + t.system
        return total / 2**20

    def _sample(self):
        while not self._stop.wait(self.interval_s):
            self.peak_mb = max(self.peak_mb, self._measure())

    def __enter__(self):
        self._t0 = time.perf_counter()
        self.peak_mb = self._measure()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak_mb = max(self.peak_mb, self._measure())
        self.wall_s = time.perf_counter() - self._t0
        self.cpu_s = sum(last - self._cpu_first[pid] for pid, last in self._cpu_last.items())
