"""Music genre by MFCC features and one HMM per genre (Bagci & Erzin 2007, as in Ofli 2008).

Features
--------
:func:`features`: 13 MFCCs (c0 included) from a 25 ms Hamming window every 10 ms at
16 kHz (``n_fft = win_length = 400``, ``hop_length = 160``, 40 mel bands), plus their
deltas and delta-deltas (librosa, 9-frame regression): 39 values per 10 ms frame.
Audio at another rate is resampled to 16 kHz first. The classifier standardises every
feature with the mean and deviation of its training frames.

Classifier
----------
:class:`GenreClassifier` fits one ergodic HMM per genre (hmmlearn ``GaussianHMM``,
``n_states`` states with diagonal covariances; means initialised by k-means++ from
``seed`` via scipy, covariances from the global spread, uniform start and transition
probabilities, then ``n_iter`` Baum-Welch iterations) on the training tracks of that
genre and their transposed copies (below), cut into windows of ``window_s``. A test
track is cut into windows of ``window_s`` every ``hop_s``; each window scores the mean
per-frame log-likelihood under every genre model (a forward pass over all windows at
once; it equals hmmlearn's ``score``), optionally averaged over ``smoothing``
neighbouring windows, and takes the genre of the highest score.

Change voting
-------------
A window straddling a change of genre is scored against the change, not as a whole: when
the best genre of its first half (given the pass so far) differs from that of its second
half, the window takes the genre most frames near its centre vote for (each frame's
winner under the per-frame state mixture of every model, :func:`_frame_loglik`, averaged
over ``VOTE_SMOOTH_S``; the vote over ``VOTE_S`` either side of the centre). Frames, not
nats: a window's mean log-likelihood is ruled by the genre that fits the *other* genre's
frames least badly, so a window whose centre is just inside one genre's part could be
called the other.

Transposed training copies
--------------------------
Beyond the paper. The genre models learn from every training clip and from its copies
played ``transpose_semitones`` semitones away, like a tape run slower or faster
(:func:`_transposed`: resampled, so every pitch and the tempo scale by 2^(k/12) and the
attacks stay sharp). MFCCs of pitched sound follow the pitch: the high coefficients say
which mel bands the harmonics of a melody or a drone fall in, and a few recordings of a
genre play in few keys, so held-out music of the genre can play where no training clip
did. Resampling keeps the attacks that a phase-vocoder pitch shift would smear. The
occupancy test (below) keeps models of the clips alone: a transposed copy's sounds land
in other states and blur the occupancy profile.

Rejection ("unknown")
---------------------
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
- *occupancy z-score* above ``reject_occupancy``: each frame's posterior over the
  states of the genre's *occupancy model* (fitted as the genre model is, on the
  training clips alone) from its emissions alone, averaged over the window (the share
  of time spent in each state, :func:`_window_occupancy`), against the mean and
  deviation (plus ``OCCUPANCY_FLOOR``) of the same over the genre's sliding training
  windows; the RMS over states of the z-scores. Music built from a subset of a genre's
  sounds fits those states well but never visits the others.

For a window straddling a change (above) the statistics are those of its better half
(the larger margin, the smaller z-score): it fits neither genre model as a whole while
one clean half is enough. :meth:`GenreClassifier.rejection_statistics` returns the
statistics, so that thresholds can be studied without classifying again. How the
thresholds were chosen, and what they achieve, is in
``docs/decisions/0006-genre-on-the-family.md``.

Storage
-------
:meth:`GenreClassifier.save` writes ``DIR/genre.json`` (settings, genres, format
version) and ``DIR/genre.npz`` (feature ``mean`` and ``scale`` (39,); per model
``{g}.startprob`` (S,), ``{g}.transmat`` (S, S), ``{g}.means`` and ``{g}.covars``
(S, 39), the occupancy model's the same under ``{g}.occupancy.*``,
``{g}.occupancy_mean`` and ``{g}.occupancy_scale`` (S,), and ``{g}.margin_scale`` ()),
never a pickle; format version 4 (3 had no margin scale; 2 no occupancy model; 1 a
pooled background HMM). :meth:`GenreClassifier.load` checks both files before reading
them and every value after, and turns any damaged model into
:class:`~dancebench.errors.ModelError` naming the file.

References
----------
C. Bagci and E. Erzin, "Automatic classification of musical genres using inter-genre
similarity", IEEE Signal Processing Letters 14(8), 2007.

F. Ofli et al., "Audio-driven human body
motion analysis and synthesis", ICASSP 2008.

L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
recognition", Proceedings of the IEEE 77(2), 1989 (the scaled forward recursion).

R. Auckenthaler, M. Carey and H. Lloyd-Thomas, "Score normalization for
text-independent speaker verification systems", Digital Signal Processing 10, 2000
(cohort and Z-norm score normalisation).

Offers :func:`features`, :class:`GenreClassifier` and :data:`UNKNOWN`.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path

import librosa
import numpy as np
from hmmlearn.hmm import GaussianHMM
from scipy.cluster.vq import kmeans2
from scipy.ndimage import uniform_filter1d
from threadpoolctl import threadpool_limits

from dancebench.audio.onsets import validate_samples
from dancebench.errors import InputError, ModelError, NotFittedError
from dancebench.files import check_input_file, read_json, short_repr

SAMPLE_RATE = 16000
N_MFCC = 13
N_FEATURES = 3 * N_MFCC
FRAME_RATE = 100.0
UNKNOWN = "unknown"
FORMAT_VERSION = 4
VOTE_S = 0.5
VOTE_SMOOTH_S = 0.1
OCCUPANCY_FLOOR = 0.01
#: Least typical margin of a genre (nats per frame), so that a share of it is defined.
MIN_MARGIN = 1.0
#: Largest ``genre.npz`` :meth:`GenreClassifier.load` reads (bytes): a few genres of a few
#: states are kilobytes.
MAX_MODEL_BYTES = 64 * 2**20
#: Largest whole-number setting a stored model may carry (states, iterations, windows).
MAX_STORED_INT = 10_000
_SETTINGS = ("n_states", "n_iter", "window_s", "hop_s", "smoothing", "reject_llr",
             "reject_share", "reject_occupancy", "reject_smoothing", "transpose_semitones", "seed")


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


class GenreClassifier:
    """One HMM per genre over 39-D MFCC features, classifying sliding windows.

    Parameters
    ----------
    n_states : int
        HMM states per genre (one diagonal Gaussian each).
    n_iter : int
        Baum-Welch iterations.
    window_s, hop_s : float
        Classification window and hop in seconds (training cuts windows of
        ``window_s`` too).
    smoothing : int
        Number of neighbouring windows whose scores are averaged before the decision
        (1 = none).
    reject_llr : float
        Least margin (nats per frame) of the window's genre over the best other genre
        (over the one-Gaussian background when there is one genre), averaged over
        ``reject_smoothing`` neighbouring windows; a window below it is ``"unknown"``
        (``-inf`` disables this test).
    reject_share : float
        Least margin as a share of the genre's typical margin on its own training clips
        (the median of their windows' smoothed margins, ``margin_scale_``); a window
        below it is ``"unknown"`` (0 disables this test).
    reject_occupancy : float
        Largest RMS z-score of the window's state occupancy against its genre's training
        windows, averaged likewise; a window above it is ``"unknown"`` (``inf``
        disables this test).
    reject_smoothing : int
        Number of neighbouring windows whose rejection statistics are averaged (odd,
        1 = none).
    transpose_semitones : sequence of float
        Transpositions (semitones, not 0) of every training clip that the genre models
        learn from too (:func:`_transposed`); empty: the clips alone. The occupancy test
        keeps models of the clips alone.
    seed : int
        Seed of the k-means initialisation.
    """

    def __init__(self, *, n_states=6, n_iter=15, window_s=3.0, hop_s=0.5, smoothing=1,
                 reject_llr=7.0, reject_share=0.4, reject_occupancy=2.5,
                 reject_smoothing=13, transpose_semitones=(-2.0, 2.0), seed=0):
        self.n_states = n_states
        self.n_iter = n_iter
        self.window_s = window_s
        self.hop_s = hop_s
        self.smoothing = smoothing
        self.reject_llr = reject_llr
        self.reject_share = reject_share
        self.reject_occupancy = reject_occupancy
        self.reject_smoothing = reject_smoothing
        self.transpose_semitones = transpose_semitones
        self.seed = seed

    # ------------------------------------------------------------------ fitting
    def _check_settings(self):
        if not (int(self.n_states) >= 1 and int(self.n_iter) >= 1):
            raise InputError(f"n_states and n_iter must be >= 1, got {self.n_states}, "
                             f"{self.n_iter}")
        if not (self.window_s > 0 and self.hop_s > 0 and int(self.smoothing) >= 1
                and int(self.reject_smoothing) >= 1):
            raise InputError(f"window_s and hop_s must be > 0 s, smoothing and "
                             f"reject_smoothing >= 1, got {self.window_s}, {self.hop_s}, "
                             f"{self.smoothing}, {self.reject_smoothing}")
        shifts = np.asarray(self.transpose_semitones, dtype=float)
        if shifts.ndim != 1 or not np.all(np.isfinite(shifts) & (shifts != 0)):
            raise InputError(f"transpose_semitones must be a sequence of finite, non-zero "
                             f"semitones, got {self.transpose_semitones!r}")

    def _new_model(self, seed_offset):
        return GaussianHMM(n_components=int(self.n_states), covariance_type="diag",
                           n_iter=int(self.n_iter), min_covar=1e-3, init_params="st",
                           random_state=int(self.seed) + seed_offset)

    def _fit_model(self, name, chunks, seed_offset):
        chunks = [c for c in chunks if len(c) >= 2]
        frames = np.concatenate(chunks) if chunks else np.zeros((0, N_FEATURES))
        if len(frames) < 10 * int(self.n_states):
            raise InputError(f"genre {name!r}: {len(frames)} feature frames "
                             f"({len(frames) / FRAME_RATE:.2f} s) are too few for "
                             f"{self.n_states} HMM states; give it more training audio")
        model = self._new_model(seed_offset)
        rng = np.random.default_rng(int(self.seed) + seed_offset)
        means, _ = kmeans2(frames, int(self.n_states), minit="++", seed=rng)
        model.means_ = means
        model.covars_ = np.tile(np.maximum(frames.var(axis=0), 1e-3), (int(self.n_states), 1))
        with threadpool_limits(1):
            model.fit(frames, [len(c) for c in chunks])
        return model

    def fit(self, tracks, labels, sr=SAMPLE_RATE):
        """Fit one HMM per genre, and its occupancy model and statistics.

        The genre models learn from the clips and their transposed copies
        (``transpose_semitones``); the occupancy models and statistics from the clips
        alone. All features are standardised by the statistics of the clips.

        Parameters
        ----------
        tracks : list of np.ndarray [shape=(N_i,)]
            Mono training clips at ``sr`` Hz.
        labels : list of str
            Genre of each clip (``"unknown"`` is reserved).
        sr : int
            Sample rate of the clips in Hz.

        Returns
        -------
        self : GenreClassifier
        """
        self._check_settings()
        tracks, labels = list(tracks), [str(g) for g in labels]
        if len(tracks) != len(labels) or not tracks:
            raise InputError(f"fit needs one genre label per track, got {len(tracks)} tracks "
                             f"and {len(labels)} labels")
        if UNKNOWN in labels:
            raise InputError(f"{UNKNOWN!r} is a reserved name and cannot be trained as a "
                             "genre")
        feats = [features(t, sr) for t in tracks]
        stacked = np.concatenate(feats)
        self.mean_ = stacked.mean(axis=0)
        self.scale_ = np.maximum(stacked.std(axis=0), 1e-6)
        window = int(round(self.window_s * FRAME_RATE))
        feats = [(f - self.mean_) / self.scale_ for f in feats]
        self.genres_ = sorted(set(labels))
        references = {g: self._fit_model(g, _chunks(feats, labels, g, window), i)
                      for i, g in enumerate(self.genres_)}
        self.models_ = references
        if len(self.transpose_semitones):
            copies = [(features(_transposed(t, sr, k), sr) - self.mean_) / self.scale_
                      for t in tracks for k in self.transpose_semitones]
            copy_labels = [g for g in labels for _ in self.transpose_semitones]
            self.models_ = {g: self._fit_model(g, _chunks(feats + copies,
                                                          labels + copy_labels, g, window), i)
                            for i, g in enumerate(self.genres_)}
        self.occupancy_ = {}
        hop = max(1, int(round(self.hop_s * FRAME_RATE)))
        for g, model in references.items():
            occupancy = []
            for f in (f for f, label in zip(feats, labels, strict=True) if label == g):
                length = min(window, len(f))
                occupancy.append(_window_occupancy(model, f, _windows(len(f), length, hop),
                                                   [(0, length)])[:, 0])
            occupancy = np.concatenate(occupancy)
            self.occupancy_[g] = (model, occupancy.mean(axis=0),
                                  occupancy.std(axis=0) + OCCUPANCY_FLOOR)
        self.margin_scale_ = None
        margins = {g: [] for g in self.genres_}
        for f, label in zip(feats, labels, strict=True):
            if len(f) >= window:
                _, _, best, margin, _, _ = self._decide(None, sr, f)
                margins[label].append(margin[np.asarray(best) == self.genres_.index(label)])
        self.margin_scale_ = {g: float(max(np.median(np.concatenate(m)) if m and
                                           np.concatenate(m).size else 1.0, MIN_MARGIN))
                              for g, m in margins.items()}
        return self

    # --------------------------------------------------------------- prediction
    def _check_fitted(self):
        if not hasattr(self, "models_"):
            raise NotFittedError("GenreClassifier is not fitted: call fit() or load() first")

    def _score(self, samples, sr, feats=None):
        """Spans, window scores, quarter scores, votes and occupancy z-scores.

        Shapes (W, 2), (W, G + 1), (W, 4, G + 1), (W,) and (W, 3, G). The background is
        the last column of the scores. The quarters are the mean per-frame
        log-likelihood of each quarter of the window given the frames before it in the
        window (one forward pass). The z-scores are those of the whole window and of its
        two halves under every genre's model (:meth:`_occupancy_z`).
        """
        self._check_fitted()
        if feats is None:
            feats = (features(samples, sr) - self.mean_) / self.scale_
        window = min(int(round(self.window_s * FRAME_RATE)), len(feats))
        starts = _windows(len(feats), window, max(1, int(round(self.hop_s * FRAME_RATE))))
        bounds = np.unique(np.clip(np.round(window * np.arange(1, 5) / 4).astype(int), 1,
                                   window))
        models = [self.models_[g] for g in self.genres_]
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
        votes = self._centre_votes(feats, models, starts + window // 2)
        occupancy_z = self._occupancy_z(feats, starts, window)
        if self.smoothing > 1 and len(starts) > 1:
            kernel = np.ones(int(self.smoothing)) / int(self.smoothing)
            padded = np.pad(scores, ((len(kernel) // 2, (len(kernel) - 1) // 2), (0, 0)),
                            mode="edge")
            scores = np.stack([np.convolve(padded[:, j], kernel, mode="valid")
                               for j in range(scores.shape[1])], axis=1)
        duration = len(samples) / sr if samples is not None else len(feats) / FRAME_RATE
        spans = np.column_stack([starts / FRAME_RATE,
                                 np.minimum((starts + window) / FRAME_RATE, duration)])
        return spans, scores, quarters, votes, occupancy_z

    def _occupancy_z(self, feats, starts, window):
        """RMS z-score of the state occupancy against each genre's training windows.

        Parts: the whole window and its halves; shape (W, 3, G). The z-score of a state is
        the deviation of its occupancy from the mean over the genre's training windows
        divided by their spread (plus ``OCCUPANCY_FLOOR``); the RMS runs over states.
        """
        half = max(1, window // 2)
        parts = [(0, window), (0, half), (window - half, window)]
        out = []
        for g in self.genres_:
            model, mean, scale = self.occupancy_[g]
            occupancy = _window_occupancy(model, feats, starts, parts)
            out.append(np.sqrt(np.mean(((occupancy - mean) / scale) ** 2, axis=2)))
        return np.stack(out, axis=2)

    @staticmethod
    def _centre_votes(feats, models, centres):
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

    def score_windows(self, samples, sr=SAMPLE_RATE):
        """Mean per-frame log-likelihood of every genre model on every window.

        Parameters
        ----------
        samples : np.ndarray [shape=(N,)]
            Mono audio at ``sr`` Hz.
        sr : int
            Sample rate in Hz.

        Returns
        -------
        spans : np.ndarray [shape=(W, 2)]
            ``(start_s, end_s)`` of each window.
        scores : np.ndarray [shape=(W, G + 1)]
            Log-likelihood per frame (nats), genres in the order of ``genres_`` and the
            one-Gaussian background last, averaged over ``smoothing`` neighbouring
            windows.
        """
        spans, scores = self._score(samples, sr)[:2]
        return spans, scores

    def predict_windows(self, samples, sr=SAMPLE_RATE):
        """Genre of every sliding window.

        Parameters
        ----------
        samples : np.ndarray [shape=(N,)]
            Mono audio at ``sr`` Hz.
        sr : int
            Sample rate in Hz.

        Returns
        -------
        windows : list of tuple
            ``(start_s, end_s, genre, {genre: loglik})`` per window in time order;
            ``genre`` is :data:`UNKNOWN` when the rejection rule fires; log-likelihoods
            are per frame, in nats (the background is not listed).
        """
        spans, scores, best, margin, share, z = self._decide(samples, sr)
        reject = ((margin < self.reject_llr) | (share < self.reject_share)
                  | (z > self.reject_occupancy))
        return [(float(start), float(end),
                 UNKNOWN if low else self.genres_[g],
                 {name: float(v) for name, v in zip(self.genres_, row[:-1], strict=True)})
                for (start, end), g, low, row in zip(spans, best, reject, scores, strict=True)]

    def _decide(self, samples, sr, feats=None):
        """Spans, scores, best genre index, smoothed margin, margin share, occupancy z.

        The margin share is the margin divided by the typical margin of the best
        genre's own training clips (``margin_scale_``; 1 before it is known).
        """
        spans, scores, quarters, votes, occupancy_z = self._score(samples, sr, feats)
        halves = np.stack([quarters[:, :2].mean(axis=1), quarters[:, 2:].mean(axis=1)], axis=1)
        windows = np.arange(len(spans))
        best = np.argmax(scores[:, :-1], axis=1)
        straddle = np.argmax(halves[:, 0, :-1], axis=1) != np.argmax(halves[:, 1, :-1], axis=1)
        best = np.where(straddle, votes, best)
        margin = np.where(straddle,
                          np.max(halves[windows, :, best] - _rival(halves, best), axis=1),
                          scores[windows, best] - _rival(scores, best))
        z = occupancy_z[windows, :, best]
        z = np.where(straddle, z[:, 1:].min(axis=1), z[:, 0])
        width = int(self.reject_smoothing)
        margin = uniform_filter1d(margin, width, mode="nearest")
        z = uniform_filter1d(z, width, mode="nearest")
        scale = getattr(self, "margin_scale_", None)
        share = margin / (np.array([scale[g] for g in self.genres_])[best] if scale else 1.0)
        return spans, scores, best, margin, share, z

    def rejection_statistics(self, samples, sr=SAMPLE_RATE):
        """The two statistics the rejection rule compares with its thresholds.

        Parameters
        ----------
        samples : np.ndarray [shape=(N,)]
            Mono audio at ``sr`` Hz.
        sr : int
            Sample rate in Hz.

        Returns
        -------
        statistics : dict
            ``genre``, the best genre of every window before rejection (list of str),
            and the ``margin`` (nats per frame) and ``occupancy_z`` of that genre, each
            averaged over ``reject_smoothing`` windows, as float arrays (W,); a window
            is ``"unknown"`` when ``margin < reject_llr`` or
            ``occupancy_z > reject_occupancy``.
        """
        _, _, best, margin, share, z = self._decide(samples, sr)
        return {"genre": [self.genres_[g] for g in best], "margin": margin,
                "margin_share": share, "occupancy_z": z}

    # ------------------------------------------------------------------ storage
    def save(self, directory):
        """Write the fitted classifier to ``directory`` (created or replaced atomically).

        Parameters
        ----------
        directory : str or Path
            Target folder; receives ``genre.json`` and ``genre.npz``.
        """
        self._check_fitted()
        directory = Path(directory)
        directory.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"mean": self.mean_, "scale": self.scale_}
        for g, m in self.models_.items():
            reference, mean, scale = self.occupancy_[g]
            for prefix, model in ((g, m), (f"{g}.occupancy", reference)):
                arrays.update({f"{prefix}.startprob": model.startprob_,
                               f"{prefix}.transmat": model.transmat_,
                               f"{prefix}.means": model.means_,
                               f"{prefix}.covars": model.covars_.diagonal(axis1=1, axis2=2)})
            arrays.update({f"{g}.occupancy_mean": mean, f"{g}.occupancy_scale": scale,
                           f"{g}.margin_scale": np.array(self.margin_scale_[g])})
        meta = {"format_version": FORMAT_VERSION, "kind": "dancebench.audio.genre",
                "genres": self.genres_, "settings": {k: getattr(self, k) for k in _SETTINGS}}
        tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
        try:
            np.savez(tmp / "genre.npz", **arrays)
            (tmp / "genre.json").write_text(json.dumps(meta, indent=2))
            if directory.exists():
                old = directory.with_name(f".{directory.name}.old")
                shutil.rmtree(old, ignore_errors=True)
                os.replace(directory, old)
                os.replace(tmp, directory)
                shutil.rmtree(old)
            else:
                os.replace(tmp, directory)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _stored_model(self, arrays, prefix, index):
        """The HMM saved under ``prefix`` in ``arrays``, checked by hmmlearn."""
        m = self._new_model(index)
        m.n_features = N_FEATURES
        n = int(self.n_states)
        shapes = {"startprob": (n,), "transmat": (n, n), "means": (n, N_FEATURES),
                  "covars": (n, N_FEATURES)}
        for name, shape in shapes.items():
            a = arrays[f"{prefix}.{name}"]
            if a.shape != shape or a.dtype.kind != "f" or not np.all(np.isfinite(a)):
                raise ValueError(f"{prefix}.{name}: {a.dtype} array of shape {a.shape}, "
                                 f"expected finite floats of shape {shape}")
        if not np.all(arrays[f"{prefix}.covars"] > 0):
            raise ValueError(f"{prefix}.covars: variances must be positive")
        m.startprob_ = arrays[f"{prefix}.startprob"]
        m.transmat_ = arrays[f"{prefix}.transmat"]
        m.means_ = arrays[f"{prefix}.means"]
        m.covars_ = arrays[f"{prefix}.covars"]
        m._check()
        return m

    @classmethod
    def load(cls, directory):
        """Read a classifier written by :meth:`save`.

        Both files are checked (:func:`dancebench.files.check_input_file`: regular
        files of sensible size) before they are read; the settings are checked as
        :meth:`fit` checks them, every array for its shape and finite values, every
        HMM by hmmlearn.

        Parameters
        ----------
        directory : str or Path
            Folder holding ``genre.json`` and ``genre.npz``.

        Returns
        -------
        GenreClassifier
            Fitted, ready for :meth:`predict_windows`.

        Raises
        ------
        ModelError
            If a file is missing, damaged, from another format version, or inconsistent;
            the message names the file.
        """
        directory = Path(directory)
        meta_path, npz_path = directory / "genre.json", directory / "genre.npz"
        try:
            meta = read_json(meta_path, "genre model (genre.json)")
            check_input_file(npz_path, "genre model arrays (genre.npz)",
                             max_bytes=MAX_MODEL_BYTES)
        except InputError as err:
            raise ModelError(f"{directory}: cannot read a genre model ({err}); expected "
                             "genre.json and genre.npz written by GenreClassifier.save"
                             ) from None
        if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
            version = meta.get("format_version") if isinstance(meta, dict) else None
            raise ModelError(f"{meta_path}: format version {short_repr(version)}, expected "
                             f"{FORMAT_VERSION}")
        try:
            with np.load(npz_path, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k]) for k in data.files}
        except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error
                ) as err:
            raise ModelError(f"{npz_path}: cannot read the genre model arrays "
                             f"({short_repr(err, 120)}); expected an npz written by "
                             "GenreClassifier.save") from None
        try:
            self = cls._from_stored(meta, arrays)
        except (InputError, KeyError, TypeError, ValueError, OverflowError,
                AttributeError) as err:
            raise ModelError(f"{directory}: genre model (genre.json, genre.npz) is incomplete "
                             f"or inconsistent ({short_repr(err, 160)}); was it written by "
                             "GenreClassifier.save?") from None
        return self

    @classmethod
    def _from_stored(cls, meta, arrays):
        """The classifier of a parsed ``genre.json`` and its arrays, every part checked."""
        settings, genres = meta["settings"], meta["genres"]
        if not isinstance(settings, dict) or set(settings) != set(_SETTINGS):
            raise ValueError(f"settings must name exactly {', '.join(_SETTINGS)}")
        if (not isinstance(genres, list) or not genres or len(set(genres)) != len(genres)
                or not all(isinstance(g, str) and g and g != UNKNOWN for g in genres)):
            raise ValueError(f"genres must be distinct names other than {UNKNOWN!r}, got "
                             f"{short_repr(genres)}")
        self = cls(**settings)
        self._check_stored_settings()
        self.genres_ = list(genres)
        self.mean_, self.scale_ = arrays["mean"], arrays["scale"]
        if self.mean_.shape != (N_FEATURES,) or self.scale_.shape != (N_FEATURES,):
            raise ValueError(f"feature statistics of shape {self.mean_.shape}, expected "
                             f"({N_FEATURES},)")
        if not (np.all(np.isfinite(self.mean_)) and np.all(self.scale_ > 0)
                and np.all(np.isfinite(self.scale_))):
            raise ValueError("feature statistics must be finite with positive scales")
        models, self.occupancy_, self.margin_scale_ = {}, {}, {}
        for index, g in enumerate(self.genres_):
            m, reference = (self._stored_model(arrays, prefix, index)
                            for prefix in (g, f"{g}.occupancy"))
            models[g] = m
            occupancy = (arrays[f"{g}.occupancy_mean"], arrays[f"{g}.occupancy_scale"])
            if not all(a.shape == (reference.n_components,) and a.dtype.kind == "f"
                       and np.all(np.isfinite(a)) for a in occupancy) \
                    or not np.all(occupancy[1] > 0):
                raise ValueError(f"{g}: occupancy arrays do not match its "
                                 f"{reference.n_components} states")
            self.occupancy_[g] = (reference, *occupancy)
            scale = arrays[f"{g}.margin_scale"]
            if scale.shape != () or scale.dtype.kind != "f" or not scale >= MIN_MARGIN \
                    or not np.isfinite(scale):
                raise ValueError(f"{g}.margin_scale must be a finite float >= {MIN_MARGIN}")
            self.margin_scale_[g] = float(scale)
        self.models_ = models
        return self

    def _check_stored_settings(self):
        """:meth:`_check_settings` plus the types a stored file may have got wrong."""
        for name in ("n_states", "n_iter", "smoothing", "reject_smoothing", "seed"):
            value, top = getattr(self, name), 2**32 - 1 if name == "seed" else MAX_STORED_INT
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= top:
                raise ValueError(f"setting {name} must be a whole number in 0-{top}, got "
                                 f"{short_repr(value)}")
        for name in ("window_s", "hop_s", "reject_llr", "reject_share", "reject_occupancy"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or np.isnan(value):
                raise ValueError(f"setting {name} must be a number, got {short_repr(value)}")
        if not (np.isfinite(self.window_s) and np.isfinite(self.hop_s)):
            raise ValueError("settings window_s and hop_s must be finite")
        shifts = self.transpose_semitones
        if not isinstance(shifts, list) or not all(
                isinstance(k, int | float) and not isinstance(k, bool) for k in shifts):
            raise ValueError(f"setting transpose_semitones must be a list of numbers, got "
                             f"{short_repr(shifts)}")
        self._check_settings()
