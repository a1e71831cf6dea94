"""The room and the master chain of recorded-sounding music, with pedalboard.

After the instruments (:mod:`synth_data.instruments`) the signal passes, in order:

1. a *room*: pedalboard's ``Reverb`` (Freeverb, a Schroeder-Moorer reverberator of
   parallel comb and serial all-pass filters) with a room size, damping and wet level
   drawn per seed from the realism level's ranges (:data:`LEVELS`);
2. *EQ*: a high-pass at 25-60 Hz, and low and high shelves of a few dB either way
   (a mixing engineer's tone choices);
3. *compression*: a compressor (threshold and ratio drawn) and a limiter;
4. *noise*: a pink room-noise floor; at ``field`` also a crowd (speech-band noise with a
   slow random loudness), at a drawn level below the music;
5. *lossy coding* at ``field``: pedalboard's LAME ``MP3Compressor`` at a drawn VBR
   quality (0 best .. 9 worst).

Then the signal is resampled to the take's rate (polyphase, :func:`scipy.signal.resample_poly`)
and peak-normalised. Every draw comes from the ``rng`` given, and pedalboard's
processors are deterministic, so the same seed gives the same samples.

Offers :data:`LEVELS` and :func:`master`.
"""

from __future__ import annotations

from math import gcd

import numpy as np
from scipy.signal import butter, resample_poly, sosfilt

#: Ranges drawn per seed at each recorded-sounding realism level.
LEVELS = {
    "lab": {"room_size": (0.1, 0.45), "wet": (0.03, 0.15), "damping": (0.3, 0.7),
            "noise_db": (-60.0, -45.0), "crowd_db": None, "mp3_quality": None},
    "field": {"room_size": (0.4, 0.8), "wet": (0.1, 0.3), "damping": (0.2, 0.6),
              "noise_db": (-45.0, -35.0), "crowd_db": (-30.0, -18.0), "mp3_quality": (4, 9)},
}
#: High-pass corner (Hz), shelf gains (dB) and their corners (Hz) of the EQ.
HIGHPASS_HZ = (25.0, 60.0)
SHELF_DB = (-4.0, 4.0)
LOW_SHELF_HZ, HIGH_SHELF_HZ = 200.0, 4000.0
#: Compressor threshold (dB) and ratio ranges; the limiter's ceiling (dB).
THRESHOLD_DB = (-24.0, -12.0)
RATIO = (2.0, 4.0)
LIMIT_DB = -1.0
#: Crowd noise: its band (Hz) and the time scale of its loudness changes (s).
CROWD_BAND_HZ = (250.0, 3500.0)
CROWD_SWELL_S = 0.7


def _pink(n, rng):
    """Pink (1/f power) noise of unit standard deviation, by shaping white noise's spectrum."""
    spectrum = np.fft.rfft(rng.standard_normal(n))
    f = np.arange(len(spectrum), dtype=float)
    spectrum /= np.sqrt(np.maximum(f, 1.0))
    out = np.fft.irfft(spectrum, n)
    return out / (out.std() or 1.0)


def _crowd(n, rate, rng):
    """Speech-band noise whose loudness wanders slowly (a talking crowd), unit sd."""
    sos = butter(2, [CROWD_BAND_HZ[0], CROWD_BAND_HZ[1]], btype="band", fs=rate, output="sos")
    noise = sosfilt(sos, rng.standard_normal(n))
    knots = rng.lognormal(0.0, 0.5, int(n / (CROWD_SWELL_S * rate)) + 2)
    swell = np.interp(np.arange(n), np.linspace(0, n, len(knots)), knots)
    out = noise * swell
    return out / (out.std() or 1.0)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) or 1.0


def master(audio, rate, level, rng, *, sample_rate, peak):
    """Room, EQ, compression, noise and (``field``) MP3 coding, then resampling.

    Parameters
    ----------
    audio : np.ndarray [shape=(N,)]
        Dry instruments at ``rate`` Hz.
    rate : int
    level : str
        ``"lab"`` or ``"field"`` (:data:`LEVELS`).
    rng : np.random.Generator
    sample_rate : int
        Output rate (Hz).
    peak : float
        Peak level of the output.

    Returns
    -------
    audio : np.ndarray [shape=(round(N * sample_rate / rate),)]
        In [-peak, peak].
    """
    import pedalboard as pb

    spec = LEVELS[level]
    draw = {k: float(rng.uniform(*v)) for k, v in spec.items()
            if v is not None and k != "mp3_quality"}
    x = audio / (np.max(np.abs(audio)) or 1.0) * 0.5
    chain = pb.Pedalboard([
        pb.Reverb(room_size=draw["room_size"], damping=draw["damping"],
                  wet_level=draw["wet"], dry_level=1.0 - draw["wet"], width=0.0),
        pb.HighpassFilter(cutoff_frequency_hz=float(rng.uniform(*HIGHPASS_HZ))),
        pb.LowShelfFilter(cutoff_frequency_hz=LOW_SHELF_HZ, gain_db=float(rng.uniform(*SHELF_DB))),
        pb.HighShelfFilter(cutoff_frequency_hz=HIGH_SHELF_HZ,
                           gain_db=float(rng.uniform(*SHELF_DB))),
        pb.Compressor(threshold_db=float(rng.uniform(*THRESHOLD_DB)),
                      ratio=float(rng.uniform(*RATIO)), attack_ms=10.0, release_ms=120.0),
        pb.Limiter(threshold_db=LIMIT_DB)])
    x = chain(x.astype(np.float32), rate).astype(np.float64)
    level_rms = _rms(x)
    x = x + level_rms * 10 ** (draw["noise_db"] / 20) * _pink(len(x), rng)
    if spec["crowd_db"] is not None:
        x = x + level_rms * 10 ** (draw["crowd_db"] / 20) * _crowd(len(x), rate, rng)
    if spec["mp3_quality"] is not None:
        quality = float(rng.integers(spec["mp3_quality"][0], spec["mp3_quality"][1] + 1))
        x = x / (np.max(np.abs(x)) or 1.0) * 0.9
        x = pb.MP3Compressor(vbr_quality=quality)(x.astype(np.float32), rate)
        x = np.asarray(x, dtype=np.float64).ravel()
    g = gcd(int(sample_rate), int(rate))
    y = resample_poly(x, int(sample_rate) // g, int(rate) // g)
    n = int(round(len(audio) * sample_rate / rate))
    y = np.pad(y[:n], (0, max(n - len(y), 0)))
    return np.clip(peak * y / (np.max(np.abs(y)) or 1.0), -peak, peak)
