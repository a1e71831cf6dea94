"""The benchmark report: ``report.md``, a self-contained ``report.html`` and ``metrics.json``.

A report is a list of :class:`Section` (a heading, prose, tables as rows, figures as
PNG files) plus the flat metrics and an environment record. The Markdown links the
figures beside it; the HTML embeds them (base64), so the one file can be mailed or
attached to a CI run. ``metrics.json`` is ``{"schema", "preset", "seed", "metrics":
{name: number}}`` with every number of the tables.

- :class:`Section`, :class:`Table` -- the report's content.
- :class:`StageMonitor` -- wall time and peak memory (process + children) of a stage.
- :func:`environment` -- versions, machine, seed and config hash.
- :func:`write_report` -- write the three files atomically.
"""

from __future__ import annotations

import base64
import html
import json
import os
import platform
import threading
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import psutil

from dancebench.files import atomic_write

METRICS_SCHEMA = 1
PACKAGES = ("numpy", "scipy", "mujoco", "pyrender", "opencv-contrib-python-headless",
            "hmmlearn", "librosa", "mir_eval", "dask", "distributed")


@dataclass
class Table:
    """A table: header and rows of cells (numbers are formatted to 4 significant digits)."""

    header: list
    rows: list
    caption: str = ""


@dataclass
class Section:
    """One part of the report."""

    title: str
    text: str = ""
    tables: list = field(default_factory=list)
    figures: list = field(default_factory=list)  # paths of PNG files inside the report dir


def _fmt(cell):
    if isinstance(cell, float):
        return "n/a" if cell != cell else f"{cell:.4g}"
    return str(cell)


def _markdown(sections, title):
    out = [f"# {title}", ""]
    for s in sections:
        out += [f"## {s.title}", ""]
        if s.text:
            out += [s.text, ""]
        for t in s.tables:
            if t.caption:
                out += [f"*{t.caption}*", ""]
            out.append("| " + " | ".join(map(str, t.header)) + " |")
            out.append("|" + "---|" * len(t.header))
            out += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in t.rows]
            out.append("")
        for f in s.figures:
            out += [f"![{Path(f).stem}]({Path(f).name})", ""]
    return "\n".join(out)


def _html(sections, title, root):
    esc = html.escape
    out = ["<!doctype html><html><head><meta charset='utf-8'>", f"<title>{esc(title)}</title>",
           "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
           "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
           "padding:2px 8px;text-align:right}th{background:#eee}img{max-width:100%}"
           "pre{background:#f6f6f6;padding:1em}</style></head><body>", f"<h1>{esc(title)}</h1>"]
    for s in sections:
        out.append(f"<h2>{esc(s.title)}</h2>")
        if s.text:
            out.append(f"<pre>{esc(s.text)}</pre>")
        for t in s.tables:
            out.append("<table>")
            if t.caption:
                out.append(f"<caption>{esc(t.caption)}</caption>")
            out.append("<tr>" + "".join(f"<th>{esc(str(h))}</th>" for h in t.header) + "</tr>")
            for row in t.rows:
                out.append("<tr>" + "".join(f"<td>{esc(_fmt(c))}</td>" for c in row) + "</tr>")
            out.append("</table>")
        for f in s.figures:
            data = base64.b64encode((root / Path(f).name).read_bytes()).decode()
            out.append(f"<p><img alt='{esc(Path(f).stem)}' src='data:image/png;base64,{data}'></p>")
    out.append("</body></html>")
    return "\n".join(out)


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
    atomic_write(out / "report.md", _markdown(sections, title))
    atomic_write(out / "report.html", _html(sections, title, out))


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
    """Measure a stage's wall time and the peak resident memory of this process tree.

    Use as ``with StageMonitor() as m: ...``; then ``m.wall_s`` and ``m.peak_mb``. Memory
    is sampled every ``interval_s`` seconds over the process and all its children.
    """

    def __init__(self, interval_s=0.2):
        self.interval_s = interval_s
        self.wall_s = 0.0
        self.peak_mb = 0.0
        self._stop = threading.Event()

    def _rss(self):
        me = psutil.Process()
        total = me.memory_info().rss
        for child in me.children(recursive=True):
            try:
                total += child.memory_info().rss
            except psutil.Error:
                pass
        return total / 2**20

    def _sample(self):
        while not self._stop.wait(self.interval_s):
            self.peak_mb = max(self.peak_mb, self._rss())

    def __enter__(self):
        self._t0 = time.perf_counter()
        self.peak_mb = self._rss()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak_mb = max(self.peak_mb, self._rss())
        self.wall_s = time.perf_counter() - self._t0
