"""``take.json`` and ``track.json``: the documented fields, their types and ranges, hashes."""

from __future__ import annotations

import math
import re
from pathlib import Path, PurePosixPath, PureWindowsPath

from dancebench.errors import InputError, TakeError
from dancebench.files import (
    check_input_file,
    read_json,
    refuse_links_outside,
    sha256_file,
    short_repr,
)

N_DOF = 22
TAKE_SCHEMA = 1
SEGMENT_COLUMNS = ["figure", "genre", "start_frame", "end_frame"]
#: Fields each kind of folder's metadata file must have.
REQUIRED = {"take": ("fps", "n_frames", "sample_rate", "cameras"),
            "track": ("sample_rate", "n_samples")}
#: The fields of ``take.json`` a recording documents (docs/take-format.md); others are
#: not read.
TAKE_FIELDS = ("schema", "kind", "fps", "sample_rate", "n_frames", "n_samples", "size",
               "cameras", "videos", "files")
#: Largest ``take.json`` / ``track.json`` accepted (bytes); real ones are a few kB.
MAX_META_BYTES = 2**20
#: Largest ``segments.csv`` accepted (bytes).
MAX_SEGMENTS_BYTES = 16 * 2**20
_SHA256 = re.compile(r"[0-9a-f]{64}")


def whole(value):
    """Whether a value is an integer (a boolean is not)."""
    return isinstance(value, int) and not isinstance(value, bool)


def inside(rel):
    """A path relative to the take that stays inside it (no root, drive or ``..``)."""
    return (isinstance(rel, str) and rel != "" and "\0" not in rel
            and not PurePosixPath(rel).is_absolute() and not PureWindowsPath(rel).drive
            and ".." not in PurePosixPath(rel.replace("\\", "/")).parts)


#: Type and range of each documented metadata field: (test, what is expected).
FIELD_RULES = {
    "schema": (lambda v: whole(v) and v == TAKE_SCHEMA, f"{TAKE_SCHEMA} (the format version)"),
    "fps": (lambda v: isinstance(v, int | float) and not isinstance(v, bool)
            and math.isfinite(v) and v > 0, "a finite number > 0 (frames per second)"),
    "n_frames": (lambda v: whole(v) and v >= 1, "an integer >= 1"),
    "sample_rate": (lambda v: whole(v) and v >= 1, "an integer >= 1 (Hz)"),
    "n_samples": (lambda v: whole(v) and v >= 1, "an integer >= 1"),
    "size": (lambda v: isinstance(v, list) and len(v) == 2
             and all(whole(x) and x >= 1 for x in v), "[width, height], integers >= 1"),
    "cameras": (lambda v: isinstance(v, list) and len(v) >= 1
                and all(isinstance(c, str) and c for c in v) and len(set(v)) == len(v),
                "a non-empty list of distinct camera names"),
    "videos": (lambda v: isinstance(v, dict) and all(inside(p) for p in v.values()),
               "an object of camera name -> video path relative to the take, inside it"),
    "files": (lambda v: isinstance(v, dict) and all(inside(p) for p in v)
              and all(isinstance(h, str) and _SHA256.fullmatch(h) for h in v.values()),
              "an object of path relative to the take (inside it) -> sha256 "
              "(64 lowercase hex digits)"),
}


def raw_meta(path, name):
    """The metadata file's object as parsed, or an empty one when it does not parse."""
    try:
        raw = read_json(path / name, name, max_bytes=MAX_META_BYTES)
    except InputError:
        return {}
    return raw if isinstance(raw, dict) else {}


def relative(path, file):
    """``file`` relative to the folder ``path`` for messages (as it is when outside)."""
    try:
        return str(Path(file).relative_to(path))
    except ValueError:
        return str(file)


def describe_meta(meta):
    """One line saying what a valid ``take.json`` / ``track.json`` holds."""
    if meta.get("kind", "take") == "track" or "fps" not in meta:
        return f"{meta['n_samples']} samples at {meta['sample_rate']} Hz"
    return (f"{meta['n_frames']} frames at {meta['fps']} fps, {len(meta['cameras'])} "
            f"cameras, audio at {meta['sample_rate']} Hz")


def read_meta(path, kind="take"):
    """``take.json`` (or ``track.json``): its documented fields, type- and range-checked."""
    meta_path = path / f"{kind}.json"
    if not path.is_dir():
        raise TakeError(f"{path}: not a {kind} directory (no such folder)")
    if not meta_path.exists():
        other = "a music track has track.json instead" if kind == "take" else \
            "a take has take.json instead"
        raise TakeError(f"{meta_path}: missing; is {path} a {kind} directory? ({other})")
    try:
        meta = read_json(meta_path, f"{kind}.json", max_bytes=MAX_META_BYTES)
    except TakeError:
        raise
    except InputError as err:
        raise TakeError(str(err)) from None
    if not isinstance(meta, dict):
        raise TakeError(f"{meta_path}: a JSON {type(meta).__name__}, expected an object with "
                        f"the fields {list(TAKE_FIELDS)}")
    lacking = [k for k in REQUIRED[kind] if k not in meta]
    if lacking:
        raise TakeError(f"{meta_path}: lacks {lacking}; expected fields {list(REQUIRED[kind])}")
    if meta.get("kind", kind) != kind:
        raise TakeError(f"{meta_path}: kind = {short_repr(meta['kind'])}, expected {kind!r}")
    for key, (test, expected) in FIELD_RULES.items():
        if key in meta and not test(meta[key]):
            raise TakeError(f"{meta_path}: {key} = {short_repr(meta[key])}, expected {expected}")
    return {k: meta[k] for k in TAKE_FIELDS if k in meta}


def take_id(path):
    """16 hex digits of the sha256 of ``take.json``: which take (and which files) it is.

    ``take.json`` lists the sha256 of every file of the take, so two takes share this id
    only when their files do; a capture records it and ``train`` compares it with the
    take it is given (:func:`dancebench.io.capture.check_capture`).
    """
    return sha256_file(Path(path) / "take.json")[:16]


def refuse_outside(path, what="take"):
    """Refuse a folder with an entry that leads outside it (its ``truth/`` is not looked at).

    Paths in ``take.json`` are checked to be relative and inside (:func:`inside`); this
    catches the symbolic links that leave the folder all the same. A user who means to
    read files from elsewhere passes ``--allow-outside`` and this is not called.
    """
    refuse_links_outside(path, what, "copy the file into the folder, or pass --allow-outside "
                         "to read it from there", skip=("truth",), error=TakeError)


def listed_files(meta):
    """``(path, sha256)`` of every file ``take.json`` lists, but those of ``truth/``."""
    return [(rel, digest) for rel, digest in meta.get("files", {}).items()
            if not PurePosixPath(rel).parts[0] == "truth"]


def verify_hash(path, rel, expected):
    """Refuse a listed file that is missing, not a regular file or whose sha256 differs."""
    file = path / rel
    if not file.exists():
        raise TakeError(f"{file}: listed in take.json but missing")
    try:
        check_input_file(file, "listed file")
    except InputError as err:
        raise TakeError(str(err)) from None
    if sha256_file(file) != expected:
        raise TakeError(f"{file}: sha256 differs from take.json (file modified, or replaced "
                        "by another?); restore it or regenerate the take")
