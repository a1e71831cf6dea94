"""Audio files as the system reads them: WAV or FLAC, mono float32, resampled on request."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import soundfile as sf

from dancebench.errors import InputError
from dancebench.files import check_input_file
from dancebench.io.parts import check_riff_length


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
    check_riff_length(path)
    mono = data.mean(axis=1)
    if int(rate) != int(sr):
        import librosa  # heavy import, only when resampling

        mono = librosa.resample(mono, orig_sr=int(rate), target_sr=int(sr), res_type="soxr_hq")
    return np.ascontiguousarray(mono, dtype=np.float32), int(sr)
