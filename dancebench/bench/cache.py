"""A content-addressed cache of stage outputs, verified on every reuse.

Each stage output is a directory ``ROOT/STAGE/KEY/`` whose ``KEY`` is the sha256 of the
stage name, a fingerprint of the source code that computes it (:func:`code_fingerprint`:
editing that code invalidates the entry) and a canonical JSON of the stage's inputs and
settings (upstream entries enter by their own keys, so a change anywhere upstream
changes every key below it). An entry is an output folder
(:class:`dancebench.outdir.OutputDir`): built in a hidden sibling directory and renamed
into place only when the build returned, with ``manifest.json`` recording the sha256 of
every file; the leftovers of a killed build are removed by the next build beside it.
On reuse every file is hashed again: an entry with a missing or modified file is
reported, deleted and rebuilt, so a report is never built from stale or partial
results.

- :func:`code_fingerprint` -- hash of the source files a stage runs.
- :func:`stage_key` -- the key of a stage run.
- :class:`StageCache` -- ``run(stage, key, build)`` returns the entry directory.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import dancebench
from dancebench.files import sha256_file
from dancebench.outdir import OutputDir

MANIFEST = "manifest.json"
_COMMON = ("dancebench/body.py", "dancebench/rotations.py", "dancebench/errors.py",
           "dancebench/files.py", "dancebench/outdir.py")
_SYSTEM = (*_COMMON, "dancebench/io", "dancebench/bench/units.py")
#: Source each stage runs (relative to the folder holding the packages): editing a
#: package re-runs only the stages that use it (a new HMM rule keeps the captures).
STAGE_CODE = {
    "generate": ("synth_data", *_COMMON, "dancebench/capture/cameras.py"),
    "capture": (*_SYSTEM, "dancebench/capture"),
    "train": (*_SYSTEM, "dancebench/audio", "dancebench/motion"),
    "audio": (*_SYSTEM, "dancebench/audio"),
    "synthesize": (*_SYSTEM, "dancebench/audio", "dancebench/motion", "dancebench/animate"),
    # the shipped peers and their runner; an external plugin's own code is not hashed
    # (its name, source and target are in the key: --fresh after upgrading it)
    "plugins": (*_SYSTEM, "dancebench/capture", "dancebench/plugins",
                "dancebench/bench/plugin_units.py"),
}


#: Suffixes of the files :func:`code_fingerprint` hashes.
SOURCE_SUFFIXES = (".py", ".vert", ".frag", ".toml")


def code_fingerprint(sources):
    """16 hex digits of the sha256 over the source files of ``sources``.

    The source files are the ``.py`` files and the package data the code reads at run time
    (:data:`SOURCE_SUFFIXES`: the world's GLSL shaders, the default configs), so an edit
    to any of them invalidates the stages that run it.

    Parameters
    ----------
    sources : sequence of str
        Files or folders relative to the folder that holds the ``dancebench`` package.
    """
    top = Path(dancebench.__file__).resolve().parent.parent
    h = hashlib.sha256()
    for source in sources:
        path = top / source
        if not path.exists():
            raise FileNotFoundError(f"{path}: a source of a stage's code fingerprint "
                                    "(STAGE_CODE) is missing; was it moved?")
        files = sorted(f for f in path.rglob("*") if f.suffix in SOURCE_SUFFIXES
                       and f.is_file()) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(top)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def stage_key(stage, **parts):
    """The cache key of one stage run.

    Parameters
    ----------
    stage : str
        Stage name (``generate``, ``capture``, ...).
    **parts
        JSON-serialisable inputs and settings; upstream entries by their keys.

    Returns
    -------
    key : str
        24 hex digits of the sha256 of the canonical JSON of stage, version, the code
        fingerprint of the stage's source (:data:`STAGE_CODE`) and parts.
    """
    if stage not in STAGE_CODE:
        raise KeyError(f"stage {stage!r} has no code fingerprint; known: {sorted(STAGE_CODE)}")
    code = code_fingerprint(STAGE_CODE[stage])
    blob = json.dumps({"stage": stage, "version": dancebench.__version__, "code": code, **parts},
                      sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


class StageCache:
    """Stage outputs under ``root``.

    Parameters
    ----------
    root : path-like
        Cache directory (created on demand).
    fresh : bool
        Rebuild every entry this run touches, ignoring what is cached.
    log : callable
        Where to report rebuilt corrupt entries (default: stderr).
    """

    def __init__(self, root, *, fresh=False, log=None):
        self.root = Path(root)
        self.fresh = fresh
        self.log = log or (lambda msg: print(msg, file=sys.stderr))
        self.hits, self.builds = [], []

    def path(self, stage, key):
        """Where the entry of ``stage``/``key`` lives."""
        return self.root / stage / key

    def verify(self, entry):
        """Whether an entry directory matches its manifest; the reason if not.

        Returns
        -------
        ok : bool
        reason : str
        """
        manifest = entry / MANIFEST
        try:
            files = json.loads(manifest.read_text())["files"]
        except (OSError, ValueError, KeyError):
            return False, "manifest missing or unreadable"
        for rel, digest in files.items():
            f = entry / rel
            if not f.is_file():
                return False, f"{rel} is missing"
            if sha256_file(f) != digest:
                return False, f"{rel} does not match its recorded sha256"
        return True, ""

    def run(self, stage, key, build):
        """The entry of ``stage``/``key``, built by ``build(directory)`` when needed.

        Parameters
        ----------
        stage, key : str
        build : callable
            Called with an empty directory to fill; its return value is ignored.

        Returns
        -------
        entry : pathlib.Path
        """
        entry = self.path(stage, key)
        if entry.exists() and not self.fresh:
            ok, reason = self.verify(entry)
            if ok:
                self.hits.append((stage, key))
                return entry
            self.log(f"cache: {stage}/{key} is corrupt ({reason}); rebuilding")
        with OutputDir(entry, force=True, what=f"{stage} cache entry") as tmp:
            build(tmp)
            files = {str(p.relative_to(tmp)): sha256_file(p)
                     for p in sorted(tmp.rglob("*")) if p.is_file()}
            (tmp / MANIFEST).write_text(json.dumps({"stage": stage, "key": key,
                                                    "files": files}, indent=1))
        self.builds.append((stage, key))
        return entry
