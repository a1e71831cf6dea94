"""The system's reader of a take: a recording as the studio left it, never its truth.

A take directory (DESIGN.md) holds ``take.json``, ``body.json``, ``cameras.toml``,
``video/camNN.*``, ``audio.wav`` and ``segments.csv``; :func:`load_take` reads and
cross-checks all of them and never opens ``truth/``, so a real recording laid out the
same way runs through the same code. Checks: ``take.json`` names ``fps``,
``n_frames``, ``sample_rate`` and ``cameras``; the body parses and has the expected
number of DoF; ``cameras.toml`` parses and holds every camera of ``take.json``; every
camera has a video whose frame count and frame size agree with ``take.json`` and
``cameras.toml``; the audio file exists; ``segments.csv`` (optional) has the columns
``figure, genre, start_frame, end_frame`` with ``0 <= start < end <= n_frames``. With
``verify=True`` the sha256 of every file listed in ``take.json`` is checked too.

A take holds only what a real recording has. Of ``take.json`` the reader keeps the
documented fields (:data:`TAKE_FIELDS`: ``schema``, ``kind``, ``fps``, ``sample_rate``,
``n_frames``, ``n_samples``, ``size``, ``cameras``, ``videos``, ``files``) and drops any
other key unread, so nothing a generator might leave there (its scenario, seed or
options, which belong in ``truth/world.json``) reaches system code.

Frames are decoded with OpenCV as BGR ``uint8`` arrays of shape (H, W, 3), frame ``k``
at ``t = k / fps``. Audio is returned as float32 mono in [-1, 1], resampled (soxr) to
the requested rate.

This module offers :func:`load_take` (a :class:`Take`) and :func:`load_audio`.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import soundfile as sf

from dancebench.body import Body
from dancebench.capture.cameras import CameraGroup
from dancebench.errors import InputError, TakeError
from dancebench.files import sha256_file

N_DOF = 22
SEGMENT_COLUMNS = ["figure", "genre", "start_frame", "end_frame"]
_REQUIRED = ("fps", "n_frames", "sample_rate", "cameras")
#: The fields of ``take.json`` a recording documents (DESIGN.md); others are not read.
TAKE_FIELDS = ("schema", "kind", "fps", "sample_rate", "n_frames", "n_samples", "size",
               "cameras", "videos", "files")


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
    meta = _read_meta(path)
    body = Body.load(path / "body.json")
    if n_dof is not None and body.n_dof != n_dof:
        raise TakeError(f"{path / 'body.json'}: {body.n_dof} DoF, expected {n_dof} "
                        "(torso 6, upper 8, lower 8; is this the paper's body layout?)")
    rig = CameraGroup.load(path / "cameras.toml")
    missing = [n for n in meta["cameras"] if n not in rig.names]
    if missing:
        raise TakeError(f"{path / 'cameras.toml'}: lacks cameras {missing} listed in take.json "
                        f"(has {rig.names})")
    rig = rig.subset(meta["cameras"])
    n_frames = int(meta["n_frames"])
    sizes = {tuple(cam.size) for cam in rig}
    if "size" in meta and sizes != {tuple(meta["size"])}:
        raise TakeError(f"{path}: take.json says frames of {meta['size']}, cameras.toml has "
                        f"sizes {sorted(sizes)}")
    videos = {cam.name: _check_video(path, meta, cam, n_frames) for cam in rig}
    audio_path = path / "audio.wav"
    if not audio_path.is_file():
        raise TakeError(f"{audio_path}: audio file missing")
    if verify:
        _verify_hashes(path, meta)
    return Take(path=path, meta=meta, fps=float(meta["fps"]), n_frames=n_frames,
                sample_rate=int(meta["sample_rate"]), body=body, cameras=rig,
                video_paths=videos, audio_path=audio_path,
                segments=_read_segments(path / "segments.csv", n_frames))


def _read_meta(path):
    meta_path = path / "take.json"
    if not path.is_dir():
        raise TakeError(f"{path}: not a take directory (no such folder)")
    try:
        meta = json.loads(meta_path.read_text())
    except FileNotFoundError:
        raise TakeError(f"{meta_path}: missing; is {path} a take directory? (a music track "
                        "has track.json instead)") from None
    except json.JSONDecodeError as err:
        raise TakeError(f"{meta_path}: not valid JSON ({err})") from None
    lacking = [k for k in _REQUIRED if k not in meta]
    if lacking:
        raise TakeError(f"{meta_path}: lacks {lacking}; expected fields {list(_REQUIRED)}")
    return {k: meta[k] for k in TAKE_FIELDS if k in meta}


def _check_video(path, meta, camera, n_frames):
    listed = meta.get("videos", {}).get(camera.name)
    if listed is not None:
        video = path / listed
    else:
        found = sorted((path / "video").glob(f"{camera.name}.*"))
        video = found[0] if found else path / "video" / f"{camera.name}.mp4"
    if not video.is_file():
        raise TakeError(f"{video}: video of camera {camera.name} missing")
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


def _read_segments(path, n_frames):
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != SEGMENT_COLUMNS:
        raise TakeError(f"{path}: header {rows[0] if rows else None}, expected {SEGMENT_COLUMNS}")
    segments = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            figure, genre, start, end = row[0], row[1], int(row[2]), int(row[3])
        except (IndexError, ValueError):
            raise TakeError(f"{path}:{line}: {row} is not figure, genre, start_frame, "
                            "end_frame (integers)") from None
        if not 0 <= start < end <= n_frames:
            raise TakeError(f"{path}:{line}: frames [{start}, {end}) outside [0, {n_frames}) "
                            "or empty")
        segments.append((figure, genre, start, end))
    return segments


def _verify_hashes(path, meta):
    for rel, expected in meta.get("files", {}).items():
        if rel.startswith("truth/"):
            continue
        try:
            digest = sha256_file(path / rel)
        except FileNotFoundError:
            raise TakeError(f"{path / rel}: listed in take.json but missing") from None
        if digest != expected:
            raise TakeError(f"{path / rel}: sha256 differs from take.json (file modified?)")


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
        The file is missing, unreadable, truncated or empty.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: audio file not found")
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
