"""Onset strength by spectral energy flux (Alonso, David & Richard, ISMIR 2004).

Method
------
Alonso et al. detect note onsets as rises of energy in each frequency band:

1. short-time Fourier transform magnitude ``|X(f, k)|`` (Hann window, centred frames,
   zero padding; NumPy's FFT);
2. the bins above 30 Hz pooled into ``n_bands`` (40) bands of equal width on the mel
   scale (root of the summed power; a band never narrower than one bin), so that a
   kick drum's few low bins weigh as much as a hi-hat's many high ones;
3. dynamic compression ``log(1 + mu * |X| / max|X|) / log(1 + mu)``; a mild one
   (``mu`` 1, near linear for quiet bands): a strong one (``mu`` 100) lifts every quiet
   band to the level of the loud ones, so that the many bands of an off-beat hi-hat or
   a bass line's partials outweigh the beat's loud kick drum, and the beat is tracked
   on its off-beats;
4. a low-pass filter along time in each band (a Hann kernel of ``smooth_s`` seconds);
5. a differentiator along time (the central difference);
6. half-wave rectification (only rises count) and the sum over bands;
7. optionally (``n_groups`` > 0, off by default), band balance: the bands are summed in
   ``n_groups`` groups of consecutive bands (2: a low and a high one), each group's
   envelope divided by its own largest value before the groups are added, so the beat
   is where onsets coincide across the spectrum rather than where the loudest
   instrument plays (multi-band flux in the spirit of Klapuri 1999). A loud off-beat
   synth bass (low group only) then no longer outweighs a kick drum whose click reaches
   the high group; but an off-beat open hi-hat (high group) weighs as much as the kick.
   Which of the two a piece does is not known in advance, so the plain sum stays the
   default; the decision record on recorded music measures both.

Steps 4 and 5 are one convolution with the derivative of the Hann kernel. The kernel is
centred, so a step onset at time ``t0`` peaks at ``t0`` (no filter delay). Finally the
envelope is divided by its largest value, so it lies in [0, 1]. ``n_bands=0`` keeps
the bins themselves, as in the paper.

Project choices (the paper leaves them open): 16 kHz input, ``n_fft`` 512 (32 ms),
hop 128 samples (8 ms, a 125 Hz envelope), ``mu`` 1, ``smooth_s`` 0.04 s, 40 bands
from 30 Hz (below that is DC drift, not onsets), no band balance. The envelope
peaks about 12 ms before a click (energy enters the window before its centre); beat
tolerances are 70 ms, so this latency is documented rather than compensated. No
librosa here: its first call in a process costs seconds of just-in-time compilation,
more than the whole analysis.

Conventions
-----------
Envelope frame ``k`` is centred at ``k * hop_length / sr`` seconds (the STFT is
centred), so ``frame_rate = sr / hop_length`` Hz.

Offers :func:`spectral_flux` and :func:`validate_samples`.

References
----------
A. Klapuri, "Sound onset detection by applying psychoacoustic knowledge", ICASSP 1999.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import convolve1d

from dancebench.errors import InputError

MIN_FREQ_HZ = 30.0
BLOCK_FRAMES = 4096


def _mel(hz):
    """The mel scale (O'Shaughnessy): ``2595 log10(1 + f / 700)``."""
    return 2595.0 * np.log10(1.0 + hz / 700.0)


def validate_samples(samples):
    """Check that audio is a finite mono array.

    Parameters
    ----------
    samples : array_like [shape=(N,)]
        Audio samples.

    Returns
    -------
    samples : np.ndarray [shape=(N,), dtype=float32]
        The same samples as a float32 array.

    Raises
    ------
    InputError
        If the array is not 1-D or holds NaN or infinite values.
    """
    samples = np.asarray(samples, dtype=np.float32)
    if samples.ndim != 1:
        raise InputError(f"audio analysis expects mono samples of shape (N,), got shape "
                         f"{samples.shape} (mix stereo down first)")
    bad = int(np.sum(~np.isfinite(samples)))
    if bad:
        raise InputError(f"audio has {bad} NaN or infinite samples of {samples.size} "
                         "(a corrupt file or a failed resampling?)")
    return samples


def _band_magnitudes(frames, first, edges):
    """Hann-windowed magnitude spectra of frames (rows), from bin ``first``, pooled into bands."""
    n_fft = frames.shape[1]
    mag = np.abs(np.fft.rfft(frames * np.hanning(n_fft + 1)[:-1], axis=1)).T[first:]
    return mag if edges is None else np.sqrt(np.add.reduceat(mag ** 2, edges, axis=0))


def spectral_flux(samples, sr, *, n_fft=512, hop_length=128, mu=1.0, smooth_s=0.04,
                  n_bands=40, n_groups=0):
    """Spectral energy flux onset envelope of a mono signal.

    Parameters
    ----------
    samples : np.ndarray [shape=(N,)]
        Mono audio samples, finite floats.
    sr : int
        Sample rate in Hz.
    n_fft : int
        STFT window length in samples.
    hop_length : int
        Samples between envelope frames.
    mu : float
        Compression constant of the log law.
    smooth_s : float
        Length of the Hann low-pass kernel along time, in seconds.
    n_bands : int
        Mel-spaced bands the bins are pooled into (0: the bins themselves).
    n_groups : int
        0: the rectified flux is summed over all bands. Otherwise the bands are split
        into this many groups of consecutive bands, each group's sum divided by its own
        largest value before the groups are added (a band-balanced envelope).

    Returns
    -------
    envelope : np.ndarray [shape=(K,)]
        Onset strength in [0, 1] per frame (all zeros for a silent signal).
    frame_rate : float
        Frames per second of ``envelope`` (``sr / hop_length``).

    Raises
    ------
    InputError
        If ``samples`` is not a finite 1-D array or is shorter than one STFT window.
    """
    samples = validate_samples(samples)
    if samples.size < n_fft:
        raise InputError(f"audio of {samples.size} samples is shorter than one STFT window "
                         f"of {n_fft} samples ({n_fft / sr:.3f} s)")
    padded = np.pad(samples, n_fft // 2)
    frames = np.lib.stride_tricks.sliding_window_view(padded, n_fft)[::hop_length]
    first = int(np.ceil(MIN_FREQ_HZ * n_fft / sr))
    edges = None
    if n_bands:
        mel = np.linspace(_mel(MIN_FREQ_HZ), _mel(sr / 2), n_bands + 1)
        edges = 700.0 * (10 ** (mel / 2595.0) - 1) * n_fft / sr - first
        edges = np.unique(np.round(edges).astype(int))[:-1]
    # Frames are transformed a block at a time (the same numbers): memory holds the
    # bands of every frame and the spectra of one block, not the spectra of a long file.
    mag = np.concatenate([_band_magnitudes(frames[i:i + BLOCK_FRAMES], first, edges)
                          for i in range(0, len(frames), BLOCK_FRAMES)], axis=1)
    frame_rate = sr / hop_length
    peak = float(mag.max())
    if peak <= 0.0:
        return np.zeros(mag.shape[1]), frame_rate
    compressed = np.log1p(mu * mag / peak) / np.log1p(mu)
    width = max(3, int(round(smooth_s * frame_rate)) | 1)
    kernel = np.convolve(np.hanning(width + 2)[1:-1], [0.5, 0.0, -0.5])
    kernel /= np.hanning(width + 2)[1:-1].sum()
    flux = convolve1d(compressed, kernel, axis=1, mode="nearest")
    rises = np.maximum(flux, 0.0)
    if n_groups:
        parts = [part.sum(axis=0) for part in np.array_split(rises, n_groups)]
        envelope = sum(part / part.max() if part.max() > 0 else part for part in parts)
    else:
        envelope = rises.sum(axis=0)
    top = envelope.max()
    return (envelope / top if top > 0 else envelope), frame_rate
