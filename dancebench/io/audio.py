"""Audio files as the system reads them: any sound or video file, mono float32 at one rate.

Two decoders, chosen by the file's content rather than its name:

- **libsndfile** (through ``soundfile``) for the formats it recognises from their header:
  WAV (also RF64, W64), FLAC, OGG (Vorbis, Opus), MP3 and AIFF among others. A WAV
  written to a stream, whose header holds a placeholder length (``0xFFFFFFFF`` or ``0``),
  is read to its end;
- **ffmpeg**, the binary the ``imageio-ffmpeg`` package ships, for anything else it
  demuxes (m4a/AAC, video files with a sound track, ...): it decodes the first audio
  stream, mixes it down and resamples it (soxr) itself, and hands over raw float32
  samples through a pipe. It also takes the files libsndfile opens but finds empty
  (a WAV streamed with a data length of 0) or of unknown length (a streamed FLAC
  without a sample count, which libsndfile fails to seek at its end), and MP3s without
  a Xing/Info/VBRI header, whose length libsndfile estimates from the first frame's
  bit rate and stops decoding at (a variable-bit-rate file is cut short).

Both are read block by block: each block of libsndfile's frames is mixed down (the mean
of the channels) and resampled by a streaming soxr resampler (``HQ``, the quality
librosa's ``soxr_hq`` uses, with identical output), so memory holds the mono result at
the target rate and one block, never the whole file at its own rate and channel count.
ffmpeg's downmix keeps the power of the channels rather than averaging them (stereo
becomes ``(L + R) / sqrt(2)``); the rhythm analysis normalises its onset envelope by
its peak and does not see the gain.

A file is refused with an :class:`~dancebench.errors.InputError` naming it and the
reason: not a regular file, empty, text rather than sound, undecodable by either
decoder, no audio stream, no samples, NaN or infinite samples (with the time of the
first), shorter than its header says (a RIFF or AIFF container length, or a frame count
libsndfile read from the header, larger than what the file holds: truncated), or
damaged where a decoder says so (libsndfile fails mid-stream; ffmpeg, which decodes
around damage and exits normally, logs an error).

Offers :func:`load_audio` and :func:`check_container_length`.
"""

from __future__ import annotations

import codecs
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import soundfile as sf

from dancebench.errors import InputError
from dancebench.files import check_input_file, short_repr

BLOCK_FRAMES = 1 << 16
PLACEHOLDERS = (0, 0xFFFFFFFF)
UNKNOWN_LENGTH = 2**63 - 1  # libsndfile's frame count of a stream without one (SF_COUNT_MAX)
EXPECTED = ("expected a sound file (WAV, FLAC, OGG, MP3, AIFF, ...) or a file with an audio "
            "stream that ffmpeg decodes (m4a, mp4, mkv, ...)")


def load_audio(path, sr=16000):
    """Read a sound file as float32 mono at ``sr`` Hz, in bounded memory.

    Parameters
    ----------
    path : str or Path
        Any file libsndfile or ffmpeg decodes (see the module docstring).
    sr : int
        Target sample rate in Hz; the file is resampled (soxr, high quality) when it
        differs.

    Returns
    -------
    samples : np.ndarray [shape=(N,), dtype=float32]
        Channels mixed down, values in [-1, 1] for PCM sources.
    sr : int

    Raises
    ------
    InputError
        ``sr`` is not a positive integer; the file is missing, not a regular file,
        empty, not audio, undecodable, truncated or damaged, or holds NaN or infinite
        samples.
    """
    if not (isinstance(sr, int | np.integer) and sr > 0):
        raise InputError(f"sample rate must be a positive integer in Hz, got {sr!r}")
    path, sr = Path(path), int(sr)
    size = check_input_file(path, "audio file")
    if size == 0:
        raise InputError(f"{path}: cannot decode audio, the file is empty (0 bytes)")
    with open(path, "rb") as f:
        head = f.read(4096)
    try:
        handle = sf.SoundFile(str(path))
    except (sf.LibsndfileError, RuntimeError) as err:
        if _looks_like_text(head):
            raise InputError(f"{path}: not audio, the file holds text (it begins "
                             f"{short_repr(head[:40].decode('utf-8', 'replace'))}); "
                             f"{EXPECTED}") from None
        return _read_ffmpeg(path, sr, libsndfile_error=err), sr
    with handle:
        check_container_length(path, head, size)
        if handle.frames in (0, UNKNOWN_LENGTH) or _mp3_without_length(path, handle, head):
            return _read_ffmpeg(path, sr), sr
        return _read_soundfile(path, handle, sr), sr


def _read_soundfile(path, handle, sr):
    """Decode an open :class:`soundfile.SoundFile` block by block, mixed down and resampled."""
    resampler = None
    if handle.samplerate != sr:
        import soxr  # resampling only when the rates differ

        resampler = soxr.ResampleStream(handle.samplerate, sr, 1, dtype="float32",
                                        quality="HQ")
    chunks, read = [], 0
    try:
        # read() rather than blocks(): blocks() pads a short read of a truncated MP3
        # to the frame count of its header.
        while len(block := handle.read(BLOCK_FRAMES, dtype="float32", always_2d=True)):
            mono = block.mean(axis=1) if block.shape[1] > 1 else block[:, 0]
            _check_finite(path, mono, read, handle.samplerate)
            read += len(block)
            chunks.append(resampler.resample_chunk(mono) if resampler else mono)
    except (sf.LibsndfileError, RuntimeError) as err:
        raise InputError(f"{path}: cannot decode audio after {read / handle.samplerate:.2f} s "
                         f"({err}); truncated or corrupt file?") from None
    if read == 0:
        raise InputError(f"{path}: no audio samples (empty or truncated file)")
    if read < handle.frames:
        raise InputError(f"{path}: its header states {handle.frames} frames, only {read} "
                         "decode (truncated copy or interrupted download?)")
    if resampler is not None:
        chunks.append(resampler.resample_chunk(np.zeros(0, np.float32), last=True))
    return np.concatenate(chunks)


def _read_ffmpeg(path, sr, libsndfile_error=None):
    """Decode the first audio stream of any file ffmpeg reads, as float32 mono at ``sr``."""
    import imageio_ffmpeg  # only for files libsndfile does not read

    try:
        ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as err:
        raise InputError(f"{path}: libsndfile cannot read it ({libsndfile_error}) and no "
                         f"ffmpeg was found ({err}); reinstall imageio-ffmpeg") from None
    command = [ffmpeg, "-nostdin", "-v", "error", "-i", str(path),
               "-map", "0:a:0", "-vn", "-sn", "-dn", "-af", "aresample=resampler=soxr",
               "-ac", "1", "-ar", str(sr), "-f", "f32le", "-c:a", "pcm_f32le", "pipe:1"]
    chunks, read = [], 0
    # stderr goes to a file: a pipe left unread while stdout is drained could fill and
    # block ffmpeg on a file that logs an error per frame.
    with tempfile.TemporaryFile() as log:
        with subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                              stderr=log) as proc:
            while data := proc.stdout.read(4 * BLOCK_FRAMES):
                block = np.frombuffer(data[:len(data) // 4 * 4], dtype="<f4")
                _check_finite(path, block, read, sr, proc)
                read += len(block)
                chunks.append(block.astype(np.float32))
        log.seek(0)
        message = log.read().decode("utf-8", "replace").strip()
    lines = message.splitlines()
    if proc.returncode != 0:
        lines = lines or [f"exit status {proc.returncode}"]
        why = next((line for line in lines if "matches no streams" in line), lines[-1])
        if "matches no streams" in why:
            raise InputError(f"{path}: no audio stream (ffmpeg: {why}); {EXPECTED}")
        before = f"libsndfile: {libsndfile_error}; " if libsndfile_error is not None else ""
        raise InputError(f"{path}: cannot decode audio ({before}ffmpeg: {why}); {EXPECTED}")
    if lines:  # ffmpeg decodes around damage and exits 0, but says so at level "error"
        raise InputError(f"{path}: cannot decode audio after {read / sr:.2f} s, ffmpeg "
                         f"reports {len(lines)} error(s), the first: {lines[0]} (truncated "
                         "or corrupt file?)")
    if read == 0:
        raise InputError(f"{path}: no audio samples (empty or truncated file)")
    return np.concatenate(chunks)


def _check_finite(path, block, start, rate, proc=None):
    """Refuse a block holding NaN or infinite samples, saying where the first one is."""
    bad = ~np.isfinite(block)
    if bad.any():
        if proc is not None:
            proc.kill()
        first = (start + int(np.argmax(bad))) / rate
        raise InputError(f"{path}: {int(bad.sum())} NaN or infinite samples in a block "
                         f"from {start / rate:.2f} s (the first at {first:.3f} s); "
                         "expected finite audio (a corrupt float file?)")


def check_container_length(path, head, size):
    """A RIFF (WAV) or FORM (AIFF) header states the file's length; fewer bytes is truncation.

    A placeholder length (0 or ``0xFFFFFFFF``, what a writer to a pipe leaves there)
    states nothing and is accepted.

    Parameters
    ----------
    path : pathlib.Path
        The file, for the message.
    head : bytes
        Its first bytes (at least 8 for a check; other containers pass).
    size : int
        Its size in bytes.

    Raises
    ------
    InputError
        If the header states more bytes than the file holds.
    """
    kinds = {b"RIFF": ("WAV", "little"), b"FORM": ("AIFF", "big")}
    if head[:4] not in kinds or len(head) < 8:
        return
    kind, order = kinds[head[:4]]
    stated = int.from_bytes(head[4:8], order)
    if stated not in PLACEHOLDERS and size < stated + 8:
        raise InputError(f"{path}: {kind} header states {stated + 8} bytes, the file has "
                         f"{size} (truncated copy or interrupted download?)")


def _mp3_without_length(path, handle, head):
    """An MP3 whose first frame carries no Xing, Info or VBRI header of its frame count."""
    if handle.format != "MP3":
        return False
    if head[:3] == b"ID3" and len(head) >= 10:  # an ID3v2 tag (syncsafe size) comes first
        start = 10 + sum((b & 0x7F) << (7 * (3 - i)) for i, b in enumerate(head[6:10]))
        with open(path, "rb") as f:
            f.seek(start)
            head = f.read(2048)
    return not any(tag in head[:2048] for tag in (b"Xing", b"Info", b"VBRI"))


def _looks_like_text(head):
    """Whether the first bytes of a file decode as printable UTF-8 text."""
    try:  # an incremental decoder leaves a character cut at byte 512 pending
        text = codecs.getincrementaldecoder("utf-8")().decode(head[:512])
    except UnicodeDecodeError:
        return False
    return bool(text) and all(c.isprintable() or c in "\t\r\n" for c in text)
