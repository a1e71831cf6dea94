"""MFCC features of the genre classifier, and tape-like transpositions of its training clips.

:func:`features`: 13 MFCCs (c0 included) from a 25 ms Hamming window every 10 ms at
16 kHz, plus deltas and delta-deltas (librosa): 39 values per 10 ms frame, the features
of Bagci & Erzin (2007). :func:`_transposed` plays a clip some semitones higher and as
much faster (resampling, so attacks stay sharp).

Features
--------
:func:`features`: 13 MFCCs (c0 included) from a 25 ms Hamming window every 10 ms at
16 kHz (``n_fft = win_length = 400``, ``hop_length = 160``, 40 mel bands), plus their
deltas and delta-deltas (librosa, 9-frame regression): 39 values per 10 ms frame.
Audio at another rate is resampled to 16 kHz first. The classifier standardises every
feature with the mean and deviation of its training frames.

Transposed copies
-----------------
Beyond the paper. The genre models learn from every training clip and from its copies
played ``transpose_semitones`` semitones away, like a tape run slower or faster
(:func:`_transposed`: resampled, so every pitch and the tempo scale by 2^(k/12) and the
attacks stay sharp). MFCCs of pitched sound follow the pitch: the high coefficients say
which mel bands the harmonics of a melody or a drone fall in, and a few recordings of a
genre play in few keys, so held-out music of the genre can play where no training clip
did. Resampling keeps the attacks that a phase-vocoder pitch shift would smear. The
occupancy test (:mod:`dancebench.audio.genre_rejection`) keeps models of the clips
alone: a transposed copy's sounds land in other states and blur the occupancy profile;
the copies only widen the profile that its second z-score is measured against.

References
----------
C. Bagci and E. Erzin, "Automatic classification of musical genres using inter-genre
similarity", IEEE Signal Processing Letters 14(8), 2007.
"""

from __future__ import annotations

import librosa
import numpy as np

from dancebench.audio.onsets import validate_samples
from dancebench.errors import InputError

SAMPLE_RATE = 16000
N_MFCC = 13
N_FEATURES = 3 * N_MFCC
FRAME_RATE = 100.0


def features(samples, sr=SAMPLE_RATE):
    """MFCC, delta and delta-delta features of a mono clip.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono audio, finite.
    sr : int
        Sample rate in Hz; resampled to 16 kHz when different.

    Returns
    -------
    feats : np.ndarray [shape=(T, 39)]
        One row per 10 ms frame: 13 MFCCs, 13 deltas, 13 delta-deltas.

    Raises
    ------
    InputError
        If the clip is not finite mono audio or is shorter than one 25 ms window.

    Examples
    --------
    One second of noise gives 101 frames of 39 features:

    >>> import numpy as np
    >>> clip = 0.1 * np.random.default_rng(0).standard_normal(16000)
    >>> features(clip).shape
    (101, 39)
    """
    samples = validate_samples(samples)
    if sr != SAMPLE_RATE:
        samples = librosa.resample(samples, orig_sr=int(sr), target_sr=SAMPLE_RATE,
                                   res_type="soxr_hq")
    if samples.size < 400:
        raise InputError(f"audio of {samples.size} samples at 16 kHz is shorter than one "
                         "25 ms MFCC window (400 samples)")
    mfcc = librosa.feature.mfcc(y=samples, sr=SAMPLE_RATE, n_mfcc=N_MFCC, n_fft=400,
                                win_length=400, hop_length=160, window="hamming", n_mels=40)
    width = min(9, mfcc.shape[1] - (1 - mfcc.shape[1] % 2))
    if width < 3:
        deltas = np.zeros((2 * N_MFCC, mfcc.shape[1]))
    else:
        deltas = np.vstack([librosa.feature.delta(mfcc, width=width, order=1, mode="nearest"),
                            librosa.feature.delta(mfcc, width=width, order=2, mode="nearest")])
    return np.vstack([mfcc, deltas]).T.astype(np.float64)


def _transposed(samples, sr, semitones):
    """The clip played ``semitones`` higher and as much faster, like a tape (N', ).

    Resampled to ``sr * 2 ** (-semitones / 12)`` Hz and read at ``sr``: every pitch and
    the tempo scale by ``2 ** (semitones / 12)``, the sounds keep their attacks.
    """
    return librosa.resample(validate_samples(samples), orig_sr=int(sr),
                            target_sr=sr * 2.0 ** (-semitones / 12.0), res_type="soxr_hq")
