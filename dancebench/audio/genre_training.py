"""Fitting the genre classifier: one ergodic HMM per genre, its occupancy model and margins.

:func:`fit` standardises the 39 MFCC features of the training clips by their own mean
and deviation, cuts every clip into windows of ``window_s``
(:func:`~dancebench.audio.genre_hmm._chunks`) and fits one HMM per genre
(:func:`fit_model`: hmmlearn ``GaussianHMM``, ``n_states`` states with diagonal
covariances; means initialised by k-means++ from ``seed`` via scipy, covariances from the
global spread, uniform start and transition probabilities, then ``n_iter`` Baum-Welch
iterations) on the windows of that genre's clips and of their transposed copies
(:func:`~dancebench.audio.genre_features._transposed`). The models of the clips alone
serve the occupancy test, with the occupancy profiles over the clips and over the clips
and copies (:func:`~dancebench.audio.genre_rejection.occupancy_profile`); the typical
margin of each genre (``margin_scale_``) is the median smoothed margin of the windows
of its own clips (:mod:`dancebench.audio.genre_rejection`).

References
----------
C. Bagci and E. Erzin, "Automatic classification of musical genres using inter-genre
similarity", IEEE Signal Processing Letters 14(8), 2007.

D. Arthur and S. Vassilvitskii, "k-means++: the advantages of careful seeding",
SODA 2007.
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.vq import kmeans2
from threadpoolctl import threadpool_limits

from dancebench.audio import genre_decision
from dancebench.audio.genre_features import FRAME_RATE, N_FEATURES, _transposed, features
from dancebench.audio.genre_hmm import _chunks
from dancebench.audio.genre_rejection import MIN_MARGIN, UNKNOWN, occupancy_profile
from dancebench.errors import InputError


def fit_model(classifier, name, chunks, seed_offset):
    """One genre's HMM fitted on its feature chunks (k-means++ means, then Baum-Welch).

    Raises :class:`~dancebench.errors.InputError` naming the genre when the chunks hold
    fewer than ten frames a state.
    """
    chunks = [c for c in chunks if len(c) >= 2]
    frames = np.concatenate(chunks) if chunks else np.zeros((0, N_FEATURES))
    n_states = int(classifier.n_states)
    if len(frames) < 10 * n_states:
        raise InputError(f"genre {name!r}: {len(frames)} feature frames "
                         f"({len(frames) / FRAME_RATE:.2f} s) are too few for "
                         f"{classifier.n_states} HMM states; give it more training audio")
    model = classifier._new_model(seed_offset)
    rng = np.random.default_rng(int(classifier.seed) + seed_offset)
    means, _ = kmeans2(frames, n_states, minit="++", seed=rng)
    model.means_ = means
    model.covars_ = np.tile(np.maximum(frames.var(axis=0), 1e-3), (n_states, 1))
    with threadpool_limits(1):
        model.fit(frames, [len(c) for c in chunks])
    return model


def fit(classifier, tracks, labels, sr):
    """Fit every genre model, occupancy profile and typical margin of ``classifier``.

    Arguments as for :meth:`dancebench.audio.genre.GenreClassifier.fit`; sets
    ``mean_``, ``scale_``, ``genres_``, ``models_``, ``occupancy_``,
    ``occupancy_copies_`` and ``margin_scale_`` and returns ``classifier``.
    """
    classifier._check_settings()
    tracks, labels = list(tracks), [str(g) for g in labels]
    if len(tracks) != len(labels) or not tracks:
        raise InputError(f"fit needs one genre label per track, got {len(tracks)} tracks "
                         f"and {len(labels)} labels")
    if UNKNOWN in labels:
        raise InputError(f"{UNKNOWN!r} is a reserved name and cannot be trained as a genre")
    feats = [features(t, sr) for t in tracks]
    stacked = np.concatenate(feats)
    classifier.mean_ = stacked.mean(axis=0)
    classifier.scale_ = np.maximum(stacked.std(axis=0), 1e-6)
    window = int(round(classifier.window_s * FRAME_RATE))
    feats = [(f - classifier.mean_) / classifier.scale_ for f in feats]
    classifier.genres_ = sorted(set(labels))
    references = {g: fit_model(classifier, g, _chunks(feats, labels, g, window), i)
                  for i, g in enumerate(classifier.genres_)}
    classifier.models_ = references
    shifts = classifier.transpose_semitones
    copies, copy_labels = [], []
    if len(shifts):
        copies = [(features(_transposed(t, sr, k), sr) - classifier.mean_) / classifier.scale_
                  for t in tracks for k in shifts]
        copy_labels = [g for g in labels for _ in shifts]
        classifier.models_ = {
            g: fit_model(classifier, g, _chunks(feats + copies, labels + copy_labels, g,
                                                window), i)
            for i, g in enumerate(classifier.genres_)}
    _fit_occupancy(classifier, references, (feats, labels), (copies, copy_labels), window)
    classifier.margin_scale_ = _margin_scales(classifier, feats, labels, window, sr)
    return classifier


def _fit_occupancy(classifier, references, clips, copies, window):
    """Occupancy model and profiles of every genre: over its clips, and clips and copies."""
    hop = max(1, int(round(classifier.hop_s * FRAME_RATE)))
    classifier.occupancy_, classifier.occupancy_copies_ = {}, {}
    for g, model in references.items():
        own = [f for f, label in zip(*clips, strict=True) if label == g]
        classifier.occupancy_[g] = (model, *occupancy_profile(model, own, window, hop))
        own += [f for f, label in zip(*copies, strict=True) if label == g]
        classifier.occupancy_copies_[g] = occupancy_profile(model, own, window, hop)


def _margin_scales(classifier, feats, labels, window, sr):
    """Median smoothed margin of the windows of every genre's own clips (>= MIN_MARGIN)."""
    classifier.margin_scale_ = None
    margins = {g: [] for g in classifier.genres_}
    for f, label in zip(feats, labels, strict=True):
        if len(f) >= window:
            _, _, best, margin, *_ = genre_decision.decide(classifier, None, sr, f)
            margins[label].append(margin[np.asarray(best) == classifier.genres_.index(label)])
    return {g: float(max(np.median(np.concatenate(m)) if m and np.concatenate(m).size
                         else 1.0, MIN_MARGIN))
            for g, m in margins.items()}
