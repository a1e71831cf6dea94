"""Helpers of the output-folder tests: marked folders, snapshots, a dead pid."""

import os
import subprocess
from pathlib import Path

from dancebench.outdir import MARKER

ROOT = Path(__file__).resolve().parents[1]
#: A take of 6 frames at 64x48 seen by two cameras: written in about a second.
TINY = dict(preset="smoke", workers=1, progress=False, duration_s=0.2, width=64, height=48,
            n_cameras=2)


def dead_pid():
    """The pid of a process that has ended (and been reaped)."""
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def folder(path, *, marked=True, text="old"):
    """A folder holding ``keep.txt`` (and the marker when ``marked``)."""
    path.mkdir(parents=True)
    (path / "keep.txt").write_text(text)
    if marked:
        (path / MARKER).write_text("{}")
    return path


def snapshot(path):
    """``{relative path: bytes}`` of every file below ``path``."""
    return {p.relative_to(path).as_posix(): p.read_bytes()
            for p in sorted(path.rglob("*")) if p.is_file()}


def hidden(parent):
    """Names of the hidden work folders (``.NAME.tmp-*``, ``.NAME.old-*``) in ``parent``."""
    return sorted(p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def env():
    """The environment of a subprocess that imports this tree, its output unbuffered."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"}
