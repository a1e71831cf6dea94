"""Deciding the genre of every window of a track: scores, change voting and the statistics.

:func:`score` cuts a standardised feature track into windows of ``window_s`` every
``hop_s`` and scores each window under every genre model: the mean per-frame
log-likelihood of the whole window (a forward pass over all windows at once; it equals
hmmlearn's ``score``), optionally averaged over ``smoothing`` neighbouring windows, and
of each quarter of it. :func:`decide` takes the genre of the highest score and the
statistics the rejection rule tests (:mod:`dancebench.audio.genre_rejection`).

Change voting
-------------
A window straddling a change of genre is scored against the change, not as a whole: when
the best genre of its first half (given the pass so far) differs from that of its second
half, the window takes the genre most frames near its centre vote for (each frame's
winner under the per-frame state mixture of every model,
:func:`~dancebench.audio.genre_hmm._frame_loglik`, averaged over ``VOTE_SMOOTH_S``; the
vote over ``VOTE_S`` either side of the centre; :func:`~dancebench.audio.genre_hmm.
centre_votes`). Frames, not nats: a window's mean log-likelihood is ruled by the genre
that fits the *other* genre's frames least badly, so a window whose centre is just inside
one genre's part could be called the other. Its margin is then the larger of its two
halves' margins, and its occupancy z-score the smaller of its halves'.

References
----------
L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
recognition", Proceedings of the IEEE 77(2), 1989 (the scaled forward recursion).

R. Auckenthaler, M. Carey and H. Lloyd-Thomas, "Score normalization for
text-independent speaker verification systems", Digital Signal Processing 10, 2000
(cohort and Z-norm score normalisation).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from dancebench.audio.genre_features import FRAME_RATE, features
from dancebench.audio.genre_hmm import _window_loglik, _windows, centre_votes
from dancebench.audio.genre_rejection import (
    _background_loglik,
    _rival,
    _window_occupancy,
    occupancy_z,
)


def score(classifier, samples, sr, feats=None):
    """Spans, window scores, quarter scores, votes and occupancy z-scores.

    Parameters
    ----------
    classifier : GenreClassifier
        A fitted classifier.
    samples : np.ndarray [shape=(N,)] or None
        Mono audio at ``sr`` Hz (``None`` when ``feats`` are given).
    sr : int
        Sample rate in Hz.
    feats : np.ndarray [shape=(T, 39)], optional
        Standardised features instead of ``samples``.

    Returns
    -------
    spans, scores, quarters, votes, occupancy_z : np.ndarray
        Shapes (W, 2), (W, G + 1), (W, 4, G + 1), (W,) and (W, 3, G, 2). The background
        is the last column of the scores. The quarters are the mean per-frame
        log-likelihood of each quarter of the window given the frames before it in the
        window (one forward pass). The z-scores are those of the whole window and of its
        two halves under every genre's model, against both profiles
        (:func:`window_occupancy_z`).
    """
    classifier._check_fitted()
    if feats is None:
        feats = (features(samples, sr) - classifier.mean_) / classifier.scale_
    window = min(int(round(classifier.window_s * FRAME_RATE)), len(feats))
    starts = _windows(len(feats), window, max(1, int(round(classifier.hop_s * FRAME_RATE))))
    bounds = np.unique(np.clip(np.round(window * np.arange(1, 5) / 4).astype(int), 1,
                               window))
    models = [classifier.models_[g] for g in classifier.genres_]
    passes = [_window_loglik(m, feats, starts, window, checkpoints=tuple(bounds))
              for m in models]
    background = np.concatenate([[0.0], np.cumsum(_background_loglik(feats))])
    passes.append((
        (background[starts + window] - background[starts]) / window,
        background[starts[:, None] + bounds[None, :]] - background[starts][:, None]))
    scores = np.stack([p[0] for p in passes], axis=1)
    sums = np.stack([np.diff(p[1], axis=1, prepend=0.0) for p in passes], axis=2)
    sizes = np.diff(bounds, prepend=0)
    quarters = sums / sizes[None, :, None]
    quarters = quarters[:, np.minimum(np.arange(4) * len(bounds) // 4, len(bounds) - 1)]
    votes = centre_votes(feats, models, starts + window // 2)
    z = window_occupancy_z(classifier, feats, starts, window)
    scores = _smoothed(scores, int(classifier.smoothing))
    duration = len(samples) / sr if samples is not None else len(feats) / FRAME_RATE
    spans = np.column_stack([starts / FRAME_RATE,
                             np.minimum((starts + window) / FRAME_RATE, duration)])
    return spans, scores, quarters, votes, z


def _smoothed(scores, width):
    """Scores averaged over ``width`` neighbouring windows (edges repeated); 1 = as given."""
    if width <= 1 or len(scores) <= 1:
        return scores
    kernel = np.ones(width) / width
    padded = np.pad(scores, ((len(kernel) // 2, (len(kernel) - 1) // 2), (0, 0)),
                    mode="edge")
    return np.stack([np.convolve(padded[:, j], kernel, mode="valid")
                     for j in range(scores.shape[1])], axis=1)


def window_occupancy_z(classifier, feats, starts, window):
    """RMS z-score of the state occupancy against each genre's training windows.

    Parts: the whole window and its halves; shape (W, 3, G, 2), the last axis against
    the windows of the clips and against those of the clips and their transposed
    copies. The z-score of a state is the deviation of its occupancy from the mean
    over the windows divided by their spread (plus ``OCCUPANCY_FLOOR``); the RMS runs
    over states (:func:`~dancebench.audio.genre_rejection.occupancy_z`).
    """
    half = max(1, window // 2)
    parts = [(0, window), (0, half), (window - half, window)]
    out = []
    for g in classifier.genres_:
        model, mean, scale = classifier.occupancy_[g]
        occupancy = _window_occupancy(model, feats, starts, parts)
        out.append(np.stack([occupancy_z(occupancy, mean, scale),
                             occupancy_z(occupancy, *classifier.occupancy_copies_[g])],
                            axis=2))
    return np.stack(out, axis=2)


def decide(classifier, samples, sr, feats=None):
    """Spans, scores, best genre, smoothed margin, margin share and both occupancy z.

    The best genre is that of the highest window score, or the centre vote on a window
    straddling a change (the module's *Change voting*). The margin share is the margin
    divided by the typical margin of the best genre's own training clips
    (``margin_scale_``; 1 before it is known). Arguments as for :func:`score`.
    """
    spans, scores, quarters, votes, occupancy = score(classifier, samples, sr, feats)
    halves = np.stack([quarters[:, :2].mean(axis=1), quarters[:, 2:].mean(axis=1)], axis=1)
    windows = np.arange(len(spans))
    best = np.argmax(scores[:, :-1], axis=1)
    straddle = np.argmax(halves[:, 0, :-1], axis=1) != np.argmax(halves[:, 1, :-1], axis=1)
    best = np.where(straddle, votes, best)
    margin = np.where(straddle,
                      np.max(halves[windows, :, best] - _rival(halves, best), axis=1),
                      scores[windows, best] - _rival(scores, best))
    z = occupancy[windows, :, best]
    z = np.where(straddle[:, None], z[:, 1:].min(axis=1), z[:, 0])
    width = int(classifier.reject_smoothing)
    margin = uniform_filter1d(margin, width, mode="nearest")
    z = uniform_filter1d(z, width, axis=0, mode="nearest")
    scale = getattr(classifier, "margin_scale_", None)
    share = margin / (np.array([scale[g] for g in classifier.genres_])[best]
                      if scale else 1.0)
    return spans, scores, best, margin, share, z[:, 0], z[:, 1]
