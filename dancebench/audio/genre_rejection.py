"""Statistics of the genre classifier's open-set rejection ("unknown").

The one-Gaussian background (:func:`_background_loglik`), the best rival model of a
window (:func:`_rival`, cohort normalisation), the state occupancy of a window
(:func:`_window_occupancy`), its mean and spread over a genre's training windows
(:func:`occupancy_profile`) and a window's RMS z-score against them
(:func:`occupancy_z`); :mod:`dancebench.audio.genre` explains the rule.

The rule
--------
Beyond the paper, for its third demonstration (music of neither genre); the rule is
this project's. A window is reported ``"unknown"`` (:data:`UNKNOWN`) when any of three
statistics of its genre, each averaged over ``reject_smoothing`` neighbouring windows,
is out of bounds:

- *margin* below ``reject_llr`` (nats per frame): the window's genre score minus that
  of the best other genre (:func:`_rival`; cohort normalisation, as in speaker
  verification). A genre's own music fits its model far better than the other
  genre's; music of neither fits both about equally badly. With a single genre the
  rival is the one-Gaussian *background*, the diagonal Gaussian of all training frames
  (the standard normal of the standardised features, :func:`_background_loglik`).
- *margin share* below ``reject_share``: the margin divided by the genre's typical
  margin, the median smoothed margin of the windows of its own training clips
  (``margin_scale_``, at least ``MIN_MARGIN``). How far apart two genres' models lie
  depends on the two genres' sounds, which differ from one collection of recordings
  to the next; a share is a threshold that moves with them (score normalisation by
  the training set's own statistics, as in speaker verification's Z-norm).
- *occupancy z-score* above ``reject_occupancy`` **and** above
  ``reject_occupancy_copies`` against the copies: each frame's posterior over the
  states of the genre's *occupancy model* (fitted as the genre model is, on the
  training clips alone) from its emissions alone, averaged over the window (the share
  of time spent in each state, :func:`_window_occupancy`), against the mean and
  deviation (plus ``OCCUPANCY_FLOOR``) of the same over the genre's sliding training
  windows (:func:`occupancy_profile`); the RMS over states of the z-scores
  (:func:`occupancy_z`). Music built from a subset of a genre's sounds fits those
  states well but never visits the others. The second z-score takes the mean and
  deviation over the windows of the clips *and* of their transposed copies (under the
  same model): a held-out recording of the genre in a key (and tempo) that no clip
  played visits the states in other proportions too -- its drone and melody sit in
  other mel bands -- but in proportions the copies show the genre takes in other keys.
  A window is off only when it is off both profiles: off the clips, and not explained
  by the genre played a little higher or lower. (Data augmentation used as a
  description of the class's variability, as in speech recognition's vocal-tract-length
  perturbation, Jaitly & Hinton 2013.)

For a window straddling a change (above) the statistics are those of its better half
(the larger margin, the smaller z-score): it fits neither genre model as a whole while
one clean half is enough. :meth:`GenreClassifier.rejection_statistics` returns the
statistics, so that thresholds can be studied without classifying again. How the
thresholds were chosen, and what they achieve, is in
``docs/decisions/0006-genre-on-the-family.md``.

References
----------
R. Auckenthaler, M. Carey and H. Lloyd-Thomas, "Score normalization for
text-independent speaker verification systems", Digital Signal Processing 10, 2000.
"""

from __future__ import annotations

import numpy as np

from dancebench.audio.genre_hmm import _log_emissions, _windows

UNKNOWN = "unknown"
OCCUPANCY_FLOOR = 0.01
#: Least typical margin of a genre (nats per frame), so that a share of it is defined.
MIN_MARGIN = 1.0


def _background_loglik(feats):
    """Log density of every standardised frame under the one-Gaussian background (T,).

    The standard normal: the features are standardised by their training frames, so it
    is the single diagonal Gaussian fitted to all training frames of every genre.
    """
    return -0.5 * (np.sum(feats ** 2, axis=1) + feats.shape[1] * np.log(2 * np.pi))


def _window_occupancy(model, feats, starts, parts):
    """Mean state responsibility of each frame alone over parts of each window.

    Each frame's state posterior from its emissions only (uniform prior, no forward
    pass), averaged over frames ``s + a`` to ``s + b`` for every ``(a, b)`` in ``parts``
    and window start ``s`` in ``starts``: shape (W, len(parts), S), rows summing to 1.
    """
    log_b = _log_emissions(model, feats)
    post = np.exp(log_b - log_b.max(axis=1, keepdims=True))
    post /= post.sum(axis=1, keepdims=True)
    cum = np.vstack([np.zeros(post.shape[1]), np.cumsum(post, axis=0)])
    return np.stack([(cum[starts + b] - cum[starts + a]) / (b - a) for a, b in parts], axis=1)


def _rival(scores, best):
    """Score of the best model other than genre ``best`` per window (..., G + 1) -> (...).

    The other genres' best, or the background (last column) when there is one genre.
    ``best`` indexes the first axis; the genres are the last axis but its last entry.
    """
    if scores.shape[-1] == 2:
        return scores[..., -1]
    others = scores[..., :-1].copy()
    index = np.arange(len(best))
    others[index, ..., best] = -np.inf
    return others.max(axis=-1)


def _clip_occupancy(model, feats, window, hop):
    """Whole-window occupancy of every sliding window of one clip (W, S)."""
    length = min(window, len(feats))
    return _window_occupancy(model, feats, _windows(len(feats), length, hop),
                             [(0, length)])[:, 0]


def occupancy_profile(model, clips, window, hop):
    """Mean and spread (plus ``OCCUPANCY_FLOOR``) of the occupancy of the clips' windows.

    Parameters
    ----------
    model : hmmlearn.hmm.GaussianHMM
        The genre's occupancy model.
    clips : list of np.ndarray [shape=(T_i, D)]
        Standardised feature frames of the genre's clips.
    window, hop : int
        Window and hop in frames.

    Returns
    -------
    mean, scale : np.ndarray [shape=(S,)]
    """
    occupancy = np.concatenate([_clip_occupancy(model, f, window, hop) for f in clips])
    return occupancy.mean(axis=0), occupancy.std(axis=0) + OCCUPANCY_FLOOR


def occupancy_z(occupancy, mean, scale):
    """RMS over states of the occupancy z-scores (..., S) -> (...)."""
    return np.sqrt(np.mean(((occupancy - mean) / scale) ** 2, axis=-1))
