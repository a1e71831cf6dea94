"""The other files of a take: ``body.json``, ``cameras.toml``, the videos, the audio, the labels."""

from __future__ import annotations

import csv
import io

import cv2
import soundfile as sf

from dancebench.body import Body
from dancebench.capture.cameras import CameraGroup
from dancebench.errors import InputError, TakeError
from dancebench.files import check_input_file, short_repr
from dancebench.io.audio import check_container_length
from dancebench.io.meta import MAX_SEGMENTS_BYTES, SEGMENT_COLUMNS


def describe_audio(audio):
    """One line saying what a valid audio file holds."""
    info = sf.info(str(audio))
    return f"decodes, {info.frames} samples at {info.samplerate} Hz, {info.channels} channel(s)"


def read_body(path, n_dof):
    """``body.json``, with the expected number of DoF (any with ``n_dof=None``)."""
    body = Body.load(path / "body.json")
    if n_dof is not None and body.n_dof != n_dof:
        raise TakeError(f"{path / 'body.json'}: {body.n_dof} DoF, expected {n_dof} "
                        "(torso 6, upper 8, lower 8; is this the paper's body layout?)")
    return body


def read_rig(path, meta):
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


def video_path(path, meta, camera):
    """A camera's video: the file ``take.json`` lists, else ``video/NAME.*``."""
    listed = meta.get("videos", {}).get(camera.name)
    if listed is not None:
        return path / listed
    found = sorted((path / "video").glob(f"{camera.name}.*"))
    return found[0] if found else path / "video" / f"{camera.name}.mp4"


def check_video(path, meta, camera):
    """The camera's video opens, with ``take.json``'s frame count and the camera's size."""
    video = video_path(path, meta, camera)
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


def check_audio(path, meta):
    """``audio.wav`` decodes, whole, at the rate and length ``take.json`` states."""
    audio = path / "audio.wav"
    if not audio.exists():
        raise TakeError(f"{audio}: audio file missing")
    try:
        check_input_file(audio, "audio file")
        info = sf.info(str(audio))
        with open(audio, "rb") as f:
            check_container_length(audio, f.read(8), audio.stat().st_size)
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


def read_segments(path, n_frames):
    """``segments.csv`` rows ``(figure, genre, start, end)`` (none without the file)."""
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


