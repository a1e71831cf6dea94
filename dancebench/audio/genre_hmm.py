"""Scoring diagonal-Gaussian HMMs on sliding windows and single frames of a feature track.

:func:`_window_loglik` is the scaled forward recursion (Rabiner 1989) run on every
window at once; :func:`_frame_loglik` the per-frame likelihood under the states mixed by
their long-run occupancy; :func:`_log_emissions` the state densities they share;
:func:`centre_votes` the genre most frames near a window's centre vote for (the change
voting of :mod:`dancebench.audio.genre`).

References
----------
L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
recognition", Proceedings of the IEEE 77(2), 1989.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from dancebench.audio.genre_features import FRAME_RATE

#: Change voting: frames within this many seconds of a window's centre vote, each frame's
#: likelihood averaged over ``VOTE_SMOOTH_S`` first.
VOTE_S = 0.5
VOTE_SMOOTH_S = 0.1


def _windows(n_frames, window, hop):
    """Start frames of the windows over ``n_frames`` frames (one if the clip is short)."""
    if n_frames <= window:
        return np.array([0])
    return np.arange(0, n_frames - window + 1, hop)


def _log_emissions(model, feats):
    """Log density of every frame under every state's diagonal Gaussian (T, S)."""
    var = model.covars_.diagonal(axis1=1, axis2=2) if model.covars_.ndim == 3 else model.covars_
    precision = 1.0 / var
    return -0.5 * (np.sum(np.log(2 * np.pi * var) + model.means_ ** 2 * precision, axis=1)
                   + feats ** 2 @ precision.T - 2.0 * feats @ (model.means_ * precision).T)


def _frame_loglik(model, feats):
    """Log-likelihood of each frame alone under the model's states (T,).

    The states mixed by their long-run occupancy (the rows of a high power of the
    transition matrix): no forward pass, so it localises a change to a frame.
    """
    occupancy = np.linalg.matrix_power(model.transmat_, 64).mean(axis=0)
    log_b = _log_emissions(model, feats) + np.log(np.maximum(occupancy, 1e-300))
    peak = log_b.max(axis=1)
    return peak + np.log(np.exp(log_b - peak[:, None]).sum(axis=1))


def _window_loglik(model, feats, starts, length, *, checkpoints=()):
    """Mean per-frame log-likelihood of ``model`` on each window, by one forward pass.

    Windows ``feats[s:s + length]`` for ``s`` in ``starts``; returns shape (W,), or with
    ``checkpoints`` (frame counts, increasing, each in 1..length) also the summed
    log-likelihood of each window's first ``c`` frames for every checkpoint ``c``,
    shape (W, C). The scaled forward recursion runs on all windows at once (emissions
    shifted by their per-frame maximum, so nothing underflows).
    """
    log_b = _log_emissions(model, feats)
    peak = log_b.max(axis=1)
    emission = np.exp(log_b - peak[:, None])
    alpha = model.startprob_ * emission[starts]
    total = np.zeros(len(starts))
    marks = {c: i for i, c in enumerate(checkpoints)}
    partial = np.zeros((len(starts), len(checkpoints)))
    for t in range(length):
        if t:
            alpha = (alpha @ model.transmat_) * emission[starts + t]
        norm = alpha.sum(axis=1)
        alpha /= norm[:, None]
        total += np.log(norm) + peak[starts + t]
        if t + 1 in marks:
            partial[:, marks[t + 1]] = total
    return total / length if not checkpoints else (total / length, partial)


def _chunks(feats, labels, genre, window):
    """The clips of ``genre`` cut into consecutive pieces of ``window`` frames."""
    return [f[s:s + window] for f, g in zip(feats, labels, strict=True) if g == genre
            for s in range(0, len(f), window)]


def centre_votes(feats, models, centres):
    """Genre index per window centre: the majority of frame winners near it (W,).

    Each frame's winner is the genre of highest :func:`_frame_loglik` averaged over
    ``VOTE_SMOOTH_S``; the vote runs over the frames within ``VOTE_S`` of the centre.
    A vote counts frames, not nats, so a genre that fits the other genre's frames
    very badly cannot outvote the frames it fits.
    """
    frame = np.stack([_frame_loglik(m, feats) for m in models], axis=1)
    width = max(1, int(round(VOTE_SMOOTH_S * FRAME_RATE)))
    frame = uniform_filter1d(frame, width, axis=0, mode="nearest")
    winners = np.eye(len(models))[np.argmax(frame, axis=1)]
    counts = np.cumsum(np.vstack([np.zeros(len(models)), winners]), axis=0)
    reach = int(round(VOTE_S * FRAME_RATE))
    low = np.clip(centres - reach, 0, len(feats))
    high = np.clip(centres + reach + 1, 1, len(feats))
    return np.argmax(counts[high] - counts[low], axis=1)
