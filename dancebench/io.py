"""The system's reader of a take: a recording as the studio left it, never its truth.

A take directory (``docs/take-format.md``) holds ``take.json``, ``body.json``,
``cameras.toml``, ``video/camNN.*``, ``audio.wav`` and ``segments.csv``; :func:`load_take`
reads and cross-checks all of them and never opens ``truth/``, so a real recording laid
out the same way runs through the same code. Checks: ``take.json`` is an object whose
documented fields have the documented types and ranges (``fps``, ``n_frames``,
``sample_rate`` and ``cameras`` required; paths relative and inside the take); the body
parses and has the expected number of DoF; ``cameras.toml`` parses and holds every
camera of ``take.json``; every camera has a video whose frame count and frame size agree
with ``take.json`` and ``cameras.toml``; the audio file decodes, at ``take.json``'s
sample rate and length; ``segments.csv`` (optional) has the columns ``figure, genre,
start_frame, end_frame`` with ``0 <= start < end <= n_frames``. With ``verify=True`` the
sha256 of every file listed in ``take.json`` (but ``truth/``) is checked too. Every input
must be a regular file (:func:`dancebench.files.check_input_file`) before it is opened.

:func:`check_take` runs the same checks one by one and reports each instead of stopping
at the first problem (``dancebench check``); it accepts a music track folder
(``track.json``, ``audio.wav``) too. A take folder passes it exactly when :func:`load_take`
with ``verify=True`` accepts it.

A take holds only what a real recording has. Of ``take.json`` the reader keeps the
documented fields (:data:`TAKE_FIELDS`: ``schema``, ``kind``, ``fps``, ``sample_rate``,
``n_frames``, ``n_samples``, ``size``, ``cameras``, ``videos``, ``files``) and drops any
other key unread, so nothing a generator might leave there (its scenario, seed or
options, which belong in ``truth/world.json``) reaches system code.

Frames are decoded with OpenCV as BGR ``uint8`` arrays of shape (H, W, 3), frame ``k``
at ``t = k / fps``. Audio is returned as float32 mono in [-1, 1], resampled (soxr) to
the requested rate.

This module offers :func:`load_take` (a :class:`Take`), :func:`check_take` (a list of
:class:`Check`) and :func:`load_audio`.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath

import cv2
import numpy as np
import soundfile as sf

from dancebench.body import Body
from dancebench.capture.cameras import CameraGroup
from dancebench.errors import InputError, TakeError
from dancebench.files import check_input_file, read_json, sha256_file, short_repr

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


def _whole(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _inside(rel):
    """A path relative to the take that stays inside it (no root, drive or ``..``)."""
    return (isinstance(rel, str) and rel != "" and "\0" not in rel
            and not PurePosixPath(rel).is_absolute() and not PureWindowsPath(rel).drive
            and ".." not in PurePosixPath(rel.replace("\\", "/")).parts)


#: Type and range of each documented metadata field: (test, what is expected).
FIELD_RULES = {
    "schema": (lambda v: _whole(v) and v == TAKE_SCHEMA, f"{TAKE_SCHEMA} (the format version)"),
    "fps": (lambda v: isinstance(v, int | float) and not isinstance(v, bool)
            and math.isfinite(v) and v > 0, "a finite number > 0 (frames per second)"),
    "n_frames": (lambda v: _whole(v) and v >= 1, "an integer >= 1"),
    "sample_rate": (lambda v: _whole(v) and v >= 1, "an integer >= 1 (Hz)"),
    "n_samples": (lambda v: _whole(v) and v >= 1, "an integer >= 1"),
    "size": (lambda v: isinstance(v, list) and len(v) == 2
             and all(_whole(x) and x >= 1 for x in v), "[width, height], integers >= 1"),
    "cameras": (lambda v: isinstance(v, list) and len(v) >= 1
                and all(isinstance(c, str) and c for c in v) and len(set(v)) == len(v),
                "a non-empty list of distinct camera names"),
    "videos": (lambda v: isinstance(v, dict) and all(_inside(p) for p in v.values()),
               "an object of camera name -> video path relative to the take, inside it"),
    "files": (lambda v: isinstance(v, dict) and all(_inside(p) for p in v)
              and all(isinstance(h, str) and _SHA256.fullmatch(h) for h in v.values()),
              "an object of path relative to the take (inside it) -> sha256 "
              "(64 lowercase hex digits)"),
}


@dataclass
class Take:
    """A validated take, as the system sees it.

    Attributes
    ----------
    path : Path
    meta : dict
        The documented fields of ``take.json`` (:data:`TAKE_FIELDS`) it has.
    fps : float
    n_frames : int
    sample_rate : int
    body : dancebench.body.Body
    cameras : CameraGroup
        In the order of ``take.json``'s ``cameras``.
    video_paths : dict of str to Path
        Camera name to its video file.
    audio_path : Path
    segments : list of tuple
        ``(figure, genre, start_frame, end_frame)``, end exclusive; empty without labels.
    """

    path: Path
    meta: dict
    fps: float
    n_frames: int
    sample_rate: int
    body: Body
    cameras: CameraGroup
    video_paths: dict
    audio_path: Path
    segments: list

    def frames(self, camera_name):
        """Decode one camera's video frame by frame.

        Parameters
        ----------
        camera_name : str

        Yields
        ------
        frame : np.ndarray [shape=(H, W, 3), dtype=uint8]
            BGR.

        Raises
        ------
        TakeError
            The video ends before ``n_frames`` frames.
        """
        if camera_name not in self.video_paths:
            raise TakeError(f"{self.path}: no camera {camera_name!r}; cameras: "
                            f"{', '.join(self.video_paths)}")
        path = self.video_paths[camera_name]
        capture = cv2.VideoCapture(str(path))
        try:
            for k in range(self.n_frames):
                ok, frame = capture.read()
                if not ok:
                    raise TakeError(f"{path}: decoding stopped after {k} frames, take.json says "
                                    f"{self.n_frames} (is the video truncated?)")
                yield frame
        finally:
            capture.release()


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


def load_take(path, *, n_dof=N_DOF, verify=False):
    """Read and validate a take directory (everything but ``truth/``).

    Parameters
    ----------
    path : str or Path
    n_dof : int or None
        Expected DoF count of ``body.json`` (22 for the paper's body); None accepts any.
    verify : bool
        Also check the sha256 of every file listed in ``take.json``.

    Returns
    -------
    Take

    Raises
    ------
    TakeError
        A file is missing or disagrees with ``take.json``.
    InputError
        ``body.json`` or ``cameras.toml`` is malformed.
    """
    path = Path(path)
    meta = _read_meta(path, "take")
    body = _read_body(path, n_dof)
    rig = _read_rig(path, meta)
    videos = {cam.name: _check_video(path, meta, cam) for cam in rig}
    audio_path = _check_audio(path, meta)
    segments = _read_segments(path / "segments.csv", meta["n_frames"])
    if verify:
        for rel, digest in _listed_files(meta):
            _verify_hash(path, rel, digest)
    return Take(path=path, meta=meta, fps=float(meta["fps"]), n_frames=meta["n_frames"],
                sample_rate=meta["sample_rate"], body=body, cameras=rig,
                video_paths=videos, audio_path=audio_path, segments=segments)


def check_take(path, *, n_dof=N_DOF):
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

    Returns
    -------
    checks : list of Check
        In the order ``take.json``, ``body.json``, ``cameras.toml``, the videos,
        ``audio.wav``, ``segments.csv``, the sha256 of each listed file, ``truth/``. The
        folder follows the format when no check has status ``"problem"``.
    """
    path = Path(path)
    checks = []

    def attempt(file, step, describe, *args):
        try:
            value = step(*args)
        except InputError as err:
            checks.append(Check(file, "problem", str(err)))
            return None
        checks.append(Check(file, "ok", describe(value)))
        return value

    def skip(file, needs):
        checks.append(Check(file, "skipped", f"not checked: {needs} has a problem"))

    kind = "track" if (path / "track.json").exists() and not (path / "take.json").exists() \
        else "take"
    meta_name = f"{kind}.json"
    meta = attempt(meta_name, _read_meta, _describe_meta, path, kind)
    if meta is None and not path.is_dir():
        return checks
    raw = _raw_meta(path, meta_name)
    extra = sorted(set(raw) - set(TAKE_FIELDS))
    if extra:
        checks.append(Check(meta_name, "note", f"keys not in the format, not read: "
                            f"{', '.join(extra)} (a misspelt field?)"))
    # with a problem in take.json, each file is still checked against the fields it needs
    # when those are valid
    fields = meta if meta is not None else {
        k: v for k, v in raw.items()
        if k in TAKE_FIELDS and (k not in FIELD_RULES or FIELD_RULES[k][0](v))}
    broken = {k for k in raw if k in TAKE_FIELDS} - set(fields)

    def usable(needed, read=()):
        """The fields if ``needed`` are valid and none of ``read`` is broken, else None."""
        return fields if set(needed) <= set(fields) and not broken & set(read) else None

    if kind == "take":
        attempt("body.json", _read_body, repr, path, n_dof)
        rig_fields = usable(["cameras"], ["size"])
        rig = attempt("cameras.toml", _read_rig, lambda r: f"{len(r)} cameras "
                      f"({', '.join(r.names)})", path, rig_fields)
        video_fields = usable(["cameras", "n_frames"], ["videos", "size"])
        if video_fields is None:
            skip("video/", f"a field of {meta_name} they need")
        for name in (video_fields or {}).get("cameras", []):
            if rig is None or rig_fields is None:
                skip(f"video of {name}", "cameras.toml")
                continue
            camera = rig[rig.names.index(name)]
            attempt(_relative(path, _video_path(path, video_fields, camera)), _check_video,
                    lambda v, c=camera: f"opens, {fields['n_frames']} frames of "
                    f"{c.size[0]}x{c.size[1]}", path, video_fields, camera)
    attempt("audio.wav", _check_audio, _describe_audio, path,
            usable(["sample_rate"], ["n_samples"]))
    if kind == "take":
        if "n_frames" not in fields:
            skip("segments.csv", f"{meta_name}'s n_frames")
        elif (path / "segments.csv").exists() or (path / "segments.csv").is_symlink():
            attempt("segments.csv", _read_segments, lambda s: f"{len(s)} segments",
                    path / "segments.csv", fields["n_frames"])
        else:
            checks.append(Check("segments.csv", "ok", "absent (labels are optional)"))
    if "files" in fields:
        for rel, digest in _listed_files(fields):
            attempt(rel, _verify_hash, lambda _: "sha256 matches", path, rel, digest)
    if (path / "truth").exists():
        checks.append(Check("truth/", "note", "present, not checked (simulated take)"))
    return checks


def _raw_meta(path, name):
    """The metadata file's object as parsed, or an empty one when it does not parse."""
    try:
        raw = read_json(path / name, name, max_bytes=MAX_META_BYTES)
    except InputError:
        return {}
    return raw if isinstance(raw, dict) else {}


def _relative(path, file):
    try:
        return str(Path(file).relative_to(path))
    except ValueError:
        return str(file)


def _describe_audio(audio):
    info = sf.info(str(audio))
    return f"decodes, {info.frames} samples at {info.samplerate} Hz, {info.channels} channel(s)"


def _describe_meta(meta):
    if meta.get("kind", "take") == "track" or "fps" not in meta:
        return f"{meta['n_samples']} samples at {meta['sample_rate']} Hz"
    return (f"{meta['n_frames']} frames at {meta['fps']} fps, {len(meta['cameras'])} "
            f"cameras, audio at {meta['sample_rate']} Hz")


def _read_meta(path, kind="take"):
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


def _read_body(path, n_dof):
    body = Body.load(path / "body.json")
    if n_dof is not None and body.n_dof != n_dof:
        raise TakeError(f"{path / 'body.json'}: {body.n_dof} DoF, expected {n_dof} "
                        "(torso 6, upper 8, lower 8; is this the paper's body layout?)")
    return body


def _read_rig(path, meta):
    """``cameras.toml``, reduced to ``take.json``'s cameras in its order (all without meta)."""
    rig = CameraGroup.load(path / "cameras.toml")
    if meta is None:
        return rig
    missing = [n for n in meta["cameras"] if n not in rig.names]
    if missing:
        raise TakeError(f"{path / 'cameras.toml'}: lacks cameras {missing} listed in take.json "
                        f"(has {rig.names})")
    rig = rig.subset(meta["cameras"])
    sizes = {tuple(cam.size) for cam in rig}
    if "size" in meta and sizes != {tuple(meta["size"])}:
        raise TakeError(f"{path}: take.json says frames of {meta['size']}, cameras.toml has "
                        f"sizes {sorted(sizes)}")
    return rig


def _video_path(path, meta, camera):
    listed = meta.get("videos", {}).get(camera.name)
    if listed is not None:
        return path / listed
    found = sorted((path / "video").glob(f"{camera.name}.*"))
    return found[0] if found else path / "video" / f"{camera.name}.mp4"


def _check_video(path, meta, camera):
    video = _video_path(path, meta, camera)
    n_frames = meta["n_frames"]
    if not video.exists():
        raise TakeError(f"{video}: video of camera {camera.name} missing")
    try:
        check_input_file(video, f"video of camera {camera.name}")
    except InputError as err:
        raise TakeError(str(err)) from None
    capture = cv2.VideoCapture(str(video))
    try:
        if not capture.isOpened():
            raise TakeError(f"{video}: OpenCV cannot open it (corrupt or unknown codec?)")
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
                int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    finally:
        capture.release()
    if count != n_frames:
        raise TakeError(f"{video}: {count} frames, take.json says {n_frames} "
                        "(truncated video or a different take?)")
    if size != tuple(camera.size):
        raise TakeError(f"{video}: frames of {size[0]}x{size[1]}, cameras.toml says "
                        f"{camera.size[0]}x{camera.size[1]} for {camera.name}")
    return video


def _check_audio(path, meta):
    """``audio.wav`` decodes, whole, at the rate and length ``take.json`` states."""
    audio = path / "audio.wav"
    if not audio.exists():
        raise TakeError(f"{audio}: audio file missing")
    try:
        check_input_file(audio, "audio file")
        info = sf.info(str(audio))
        _check_riff_length(audio)
    except (sf.LibsndfileError, RuntimeError) as err:
        raise TakeError(f"{audio}: cannot decode audio ({err}); expected WAV") from None
    except InputError as err:
        raise TakeError(str(err)) from None
    if meta is not None and info.samplerate != meta["sample_rate"]:
        raise TakeError(f"{audio}: sampled at {info.samplerate} Hz, take.json says "
                        f"{meta['sample_rate']} Hz")
    if meta is not None and "n_samples" in meta and info.frames != meta["n_samples"]:
        raise TakeError(f"{audio}: {info.frames} samples, take.json says {meta['n_samples']} "
                        "(truncated audio or a different take?)")
    return audio


def _read_segments(path, n_frames):
    if not path.exists() and not path.is_symlink():
        return []
    try:
        check_input_file(path, "segments file", max_bytes=MAX_SEGMENTS_BYTES)
        text = path.read_bytes().decode("utf-8")
        rows = [row for row in csv.reader(io.StringIO(text, newline="")) if row]
    except (UnicodeDecodeError, csv.Error) as err:
        raise TakeError(f"{path}: not a CSV text file ({err}); expected the columns "
                        f"{SEGMENT_COLUMNS}") from None
    except InputError as err:
        raise TakeError(str(err)) from None
    if not rows or rows[0] != SEGMENT_COLUMNS:
        header = short_repr(rows[0]) if rows else None
        raise TakeError(f"{path}: header {header}, expected {SEGMENT_COLUMNS}")
    segments = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            if len(row) != len(SEGMENT_COLUMNS):
                raise ValueError
            figure, genre, start, end = row[0], row[1], int(row[2]), int(row[3])
        except ValueError:
            raise TakeError(f"{path}:{line}: {short_repr(row)} is not figure, genre, start_frame, "
                            "end_frame (integers)") from None
        if not 0 <= start < end <= n_frames:
            raise TakeError(f"{path}:{line}: frames [{start}, {end}) outside [0, {n_frames}) "
                            "or empty")
        segments.append((figure, genre, start, end))
    return segments


def _listed_files(meta):
    """``(path, sha256)`` of every file ``take.json`` lists, but those of ``truth/``."""
    return [(rel, digest) for rel, digest in meta.get("files", {}).items()
            if not PurePosixPath(rel).parts[0] == "truth"]


def _verify_hash(path, rel, expected):
    file = path / rel
    if not file.exists():
        raise TakeError(f"{file}: listed in take.json but missing")
    try:
        check_input_file(file, "listed file")
    except InputError as err:
        raise TakeError(str(err)) from None
    if sha256_file(file) != expected:
        raise TakeError(f"{file}: sha256 differs from take.json (file modified?)")


def _check_riff_length(path):
    """A WAV's RIFF header states the file's length; fewer bytes means truncation."""
    with open(path, "rb") as f:
        header = f.read(8)
    if header[:4] == b"RIFF":
        stated, actual = int.from_bytes(header[4:8], "little") + 8, path.stat().st_size
        if actual < stated:
            raise InputError(f"{path}: WAV header states {stated} bytes, the file has {actual} "
                             "(truncated copy or interrupted download?)")


def load_audio(path, sr=16000):
    """Read a WAV or FLAC file as float32 mono at ``sr`` Hz.

    Parameters
    ----------
    path : str or Path
    sr : int
        Target sample rate; the file is resampled (soxr, high quality) when it differs.

    Returns
    -------
    samples : np.ndarray [shape=(N,), dtype=float32]
        Channels averaged, values in [-1, 1].
    sr : int

    Raises
    ------
    InputError
        The file is missing, not a regular file, unreadable, truncated or empty.
    """
    path = Path(path)
    check_input_file(path, "audio file")
    try:
        data, rate = sf.read(str(path), dtype="float32", always_2d=True)
    except (sf.LibsndfileError, RuntimeError) as err:
        raise InputError(f"{path}: cannot decode audio ({err}); expected WAV or FLAC") from None
    if data.shape[0] == 0:
        raise InputError(f"{path}: no audio samples (empty or truncated file)")
    _check_riff_length(path)
    mono = data.mean(axis=1)
    if int(rate) != int(sr):
        import librosa  # heavy import, only when resampling

        mono = librosa.resample(mono, orig_sr=int(rate), target_sr=int(sr), res_type="soxr_hq")
    return np.ascontiguousarray(mono, dtype=np.float32), int(sr)
