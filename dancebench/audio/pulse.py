"""Pulse evidence: whether an onset envelope holds a beat at all (a surrogate test).

A comb score by itself says little: how high the autocorrelation of an envelope without
any pulse climbs depends on its length, its smoothness and how many tempi were tried.
:func:`pulse_evidence` therefore compares the envelope with *surrogates* of itself that
keep everything but the beat: the envelope cut into blocks of ``block_s`` (0.1 s,
shorter than the shortest beat period, longer than an onset's peak) put in a random
order, a block bootstrap (Kuensch 1989) that keeps the onsets, their strengths and
shapes and destroys every periodicity at beat lags. The statistic is the comb score of
the best tempo in each stretch of ``window_s`` of the envelope, averaged over the
stretches (a tempo that drifts or changes between stretches still counts); the evidence
is its distance from the mean of ``n_surrogates`` (32) surrogates in their standard
deviations, a z-score, the larger of those for stretches of 3 s (a fast tempo ramp
smears a longer stretch's autocorrelation) and of 6 s (a slow, sparse pulse needs a
longer one). Noise, a steady tone, silence after a click or onsets without a steady
pulse give z-scores of a few units at most; a pulse sounded for a few bars gives tens.
The surrogates are drawn from a fixed seed, so the result is deterministic.

Offers :func:`pulse_evidence`.

References
----------
H. R. Kuensch, "The jackknife and the bootstrap for general stationary observations",
The Annals of Statistics 17(3), 1989.
"""

from __future__ import annotations

import numpy as np

from dancebench.audio.tempo import TEMPO_RANGE_BPM, periodicity, tempo_grid
from dancebench.errors import InputError

STRETCH_BATCH = 256


def _stretch_score(envelopes, frame_rate, bpm, width):
    """Mean over stretches of ``width`` frames of each stretch's best comb score (rows)."""
    n = max(1, envelopes.shape[-1] // width)
    stretches = envelopes[:, :n * width].reshape(len(envelopes) * n, width) if n > 1 \
        else envelopes
    # Rows a batch at a time (the same numbers): the comb of every stretch of a long
    # file at once would hold (rows, harmonics, tempi) values.
    best = np.concatenate([periodicity(stretches[i:i + STRETCH_BATCH], frame_rate,
                                       bpm).max(axis=-1)
                           for i in range(0, len(stretches), STRETCH_BATCH)])
    return best.reshape(len(envelopes), -1).mean(axis=1)


def pulse_evidence(envelope, frame_rate, *, bpm_min=TEMPO_RANGE_BPM[0], bpm_max=TEMPO_RANGE_BPM[1],
                   window_s=(3.0, 6.0), block_s=0.1, n_surrogates=32, rng=0):
    """How far the periodicity of an envelope stands above that of its shuffled blocks.

    Parameters
    ----------
    envelope : np.ndarray [shape=(K,)]
        Onset envelope at ``frame_rate`` Hz.
    frame_rate : float
        Envelope frames per second.
    bpm_min, bpm_max : float
        Tempo range in BPM.
    window_s : sequence of float
        Lengths of the stretches whose best comb scores are averaged (the whole envelope
        when shorter); the largest z-score over them is returned (short stretches hear a
        fast tempo ramp, long ones a slow sparse pulse).
    block_s : float
        Length of the blocks the surrogates are shuffled in, in seconds; shorter than a
        beat period at ``bpm_max``.
    n_surrogates : int
        Number of block-shuffled surrogates, at least 2.
    rng : None, int or np.random.Generator
        Source of the shuffles (a fixed seed by default: same envelope, same evidence).

    Returns
    -------
    z : float
        ``(T - mean(T_s)) / std(T_s)`` of the statistic ``T`` of the module docstring
        on the envelope and on the surrogates, the largest over ``window_s``; 0 for an
        envelope without variation.
    """
    envelope = np.asarray(envelope, dtype=float)
    if not 0 < block_s < 60.0 / bpm_max:
        raise InputError(f"block_s must be in (0, {60.0 / bpm_max:.3f}) s (shorter than a "
                         f"beat at {bpm_max:g} BPM), got {block_s}")
    if n_surrogates < 2:
        raise InputError(f"pulse_evidence needs at least 2 surrogates, got {n_surrogates}")
    if np.ptp(envelope) <= 0:
        return 0.0
    rng = np.random.default_rng(rng)
    block = max(1, int(round(block_s * frame_rate)))
    n_blocks = len(envelope) // block
    blocks = envelope[:n_blocks * block].reshape(n_blocks, block)
    surrogates = np.stack([blocks[rng.permutation(n_blocks)].reshape(-1)
                           for _ in range(n_surrogates)])
    bpm = tempo_grid(bpm_min, bpm_max, step=0.01)
    evidence = 0.0
    for length_s in window_s:
        width = min(int(round(length_s * frame_rate)), n_blocks * block)
        observed = _stretch_score(envelope[None, :n_blocks * block], frame_rate, bpm, width)
        null = _stretch_score(surrogates, frame_rate, bpm, width)
        spread = float(null.std(ddof=1))
        if spread > 0:
            evidence = max(evidence, float((observed[0] - null.mean()) / spread))
    return evidence
