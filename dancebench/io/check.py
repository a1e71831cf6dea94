"""``dancebench check``: every file of a take (or track) folder checked, every problem reported."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dancebench.errors import InputError
from dancebench.files import links_outside
from dancebench.io.meta import (
    FIELD_RULES,
    N_DOF,
    TAKE_FIELDS,
    describe_meta,
    listed_files,
    raw_meta,
    read_meta,
    relative,
    verify_hash,
)
from dancebench.io.parts import (
    check_audio,
    check_video,
    describe_audio,
    read_body,
    read_rig,
    read_segments,
    video_path,
)


@dataclass(frozen=True)
class Check:
    """The outcome of one check of :func:`check_take`.

    Attributes
    ----------
    file : str
        The file checked, relative to the folder (``"video/cam00.mp4"``).
    status : str
        ``"ok"``, ``"problem"`` (the file breaks the format), ``"skipped"`` (not checkable
        because a file it depends on has a problem) or ``"note"`` (``truth/``, not
        checked; keys of ``take.json`` the format does not have, which are not read).
    message : str
        What was found: a summary when ok, else the file, the value and what was expected.
    """

    file: str
    status: str
    message: str

    def __str__(self):
        return f"{self.status:<8} {self.file}: {self.message}"


def check_take(path, *, n_dof=N_DOF, allow_outside=False):
    """Check every file of a take (or music track) folder against the take format.

    The checks are those of :func:`load_take` with ``verify=True``, run one by one so that
    every problem is reported, not only the first: when ``take.json`` has a problem, each
    other file is checked against the fields of ``take.json`` it needs if those are valid,
    and skipped otherwise. ``truth/`` is never opened.

    Parameters
    ----------
    path : str or Path
        A take folder (``take.json``) or a music track folder (``track.json``).
    n_dof : int or None
        Expected DoF count of ``body.json``, as :func:`load_take`.
    allow_outside : bool
        Accept entries that lead outside the folder, as :func:`load_take`.

    Returns
    -------
    checks : list of Check
        In the order ``take.json``, ``body.json``, ``cameras.toml``, the videos,
        ``audio.wav``, ``segments.csv``, the sha256 of each listed file, the entries
        that lead outside the folder, ``truth/``. The
        folder follows the format when no check has status ``"problem"``.
    """
    path = Path(path)
    kind = "track" if (path / "track.json").exists() and not (path / "take.json").exists() \
        else "take"
    run = _Run(path, f"{kind}.json")
    meta = run.attempt(run.meta_name, read_meta, describe_meta, path, kind)
    if meta is None and not path.is_dir():
        return run.checks
    run.read_fields(meta)
    if kind == "take":
        run.attempt("body.json", read_body, repr, path, n_dof)
        _check_cameras_and_videos(run)
    run.attempt("audio.wav", check_audio, describe_audio, path,
                run.usable(["sample_rate"], ["n_samples"]))
    if kind == "take":
        _check_segments(run)
    if "files" in run.fields:
        for rel, digest in listed_files(run.fields):
            run.attempt(rel, verify_hash, lambda _: "sha256 matches", path, rel, digest)
    if not allow_outside:
        for entry, target in links_outside(path, skip=("truth",)):
            run.checks.append(Check(relative(path, entry), "problem",
                                    f"{entry}: leads outside the folder, to {target}; copy "
                                    "the file in, or pass --allow-outside"))
    if (path / "truth").exists():
        run.checks.append(Check("truth/", "note", "present, not checked (simulated take)"))
    return run.checks


class _Run:
    """The checks of one folder so far, and the fields of its metadata file they may use."""

    def __init__(self, path, meta_name):
        self.path, self.meta_name, self.checks = path, meta_name, []
        self.fields, self.broken = {}, set()

    def attempt(self, file, step, describe, *args):
        """Run ``step(*args)``; record ok with ``describe(value)``, or its problem."""
        try:
            value = step(*args)
        except InputError as err:
            self.checks.append(Check(file, "problem", str(err)))
            return None
        self.checks.append(Check(file, "ok", describe(value)))
        return value

    def skip(self, file, needs):
        """Record ``file`` as not checkable because ``needs`` has a problem."""
        self.checks.append(Check(file, "skipped", f"not checked: {needs} has a problem"))

    def read_fields(self, meta):
        """Note unknown keys; keep the valid fields even when the metadata has a problem."""
        raw = raw_meta(self.path, self.meta_name)
        extra = sorted(set(raw) - set(TAKE_FIELDS))
        if extra:
            self.checks.append(Check(self.meta_name, "note", f"keys not in the format, not "
                                     f"read: {', '.join(extra)} (a misspelt field?)"))
        self.fields = meta if meta is not None else {
            k: v for k, v in raw.items()
            if k in TAKE_FIELDS and (k not in FIELD_RULES or FIELD_RULES[k][0](v))}
        self.broken = {k for k in raw if k in TAKE_FIELDS} - set(self.fields)

    def usable(self, needed, read=()):
        """The fields if ``needed`` are valid and none of ``read`` is broken, else None."""
        return (self.fields if set(needed) <= set(self.fields) and not self.broken & set(read)
                else None)


def _check_cameras_and_videos(run):
    """``cameras.toml``, then every camera's video against it and the take's fields."""
    rig_fields = run.usable(["cameras"], ["size"])
    rig = run.attempt("cameras.toml", read_rig, lambda r: f"{len(r)} cameras "
                      f"({', '.join(r.names)})", run.path, rig_fields)
    video_fields = run.usable(["cameras", "n_frames"], ["videos", "size"])
    if video_fields is None:
        run.skip("video/", f"a field of {run.meta_name} they need")
    for name in (video_fields or {}).get("cameras", []):
        if rig is None or rig_fields is None:
            run.skip(f"video of {name}", "cameras.toml")
            continue
        camera = rig[rig.names.index(name)]
        run.attempt(relative(run.path, video_path(run.path, video_fields, camera)),
                    check_video, lambda v, c=camera: f"opens, {run.fields['n_frames']} "
                    f"frames of {c.size[0]}x{c.size[1]}", run.path, video_fields, camera)


def _check_segments(run):
    """``segments.csv`` against the take's frame count; absent is fine (labels are optional)."""
    segments = run.path / "segments.csv"
    if "n_frames" not in run.fields:
        run.skip("segments.csv", f"{run.meta_name}'s n_frames")
    elif segments.exists() or segments.is_symlink():
        run.attempt("segments.csv", read_segments, lambda s: f"{len(s)} segments",
                    segments, run.fields["n_frames"])
    else:
        run.checks.append(Check("segments.csv", "ok", "absent (labels are optional)"))
