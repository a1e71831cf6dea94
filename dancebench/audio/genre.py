"""Music genre by MFCC features and one HMM per genre (Bagci & Erzin 2007, as in Ofli 2008).

Features
--------
39 MFCC features per 10 ms frame, standardised by the training frames
(:mod:`dancebench.audio.genre_features`, which also explains the transposed training
copies).

Classifier
----------
:class:`GenreClassifier` fits one ergodic HMM per genre (hmmlearn ``GaussianHMM``,
``n_states`` states with diagonal covariances; means initialised by k-means++ from
``seed`` via scipy, covariances from the global spread, uniform start and transition
probabilities, then ``n_iter`` Baum-Welch iterations) on the training tracks of that
genre and their transposed copies (:mod:`~dancebench.audio.genre_features`), cut into
windows of ``window_s``. A test track is cut into windows of ``window_s`` every
``hop_s``; each window scores the mean per-frame log-likelihood under every genre model
(a forward pass over all windows at once; it equals hmmlearn's ``score``), optionally
averaged over ``smoothing`` neighbouring windows, and takes the genre of the highest
score.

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

Rejection ("unknown")
---------------------
Beyond the paper: a window is ``"unknown"`` when its margin, margin share or state
occupancy is out of bounds (:mod:`dancebench.audio.genre_rejection` explains the rule;
:meth:`GenreClassifier.rejection_statistics` returns the statistics, and
``docs/decisions/0006-genre-on-the-family.md`` and ``0011`` how the thresholds were
chosen).

Storage
-------
:meth:`GenreClassifier.save` and :meth:`GenreClassifier.load`
(:mod:`dancebench.audio.genre_storage`, which describes the files).

References
----------
C. Bagci and E. Erzin, "Automatic classification of musical genres using inter-genre
similarity", IEEE Signal Processing Letters 14(8), 2007.

F. Ofli et al., "Audio-driven human body
motion analysis and synthesis", ICASSP 2008.

N. Jaitly and G. E. Hinton, "Vocal tract length perturbation (VTLP) improves speech
recognition", ICML Workshop on Deep Learning for Audio, Speech and Language, 2013.

L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
recognition", Proceedings of the IEEE 77(2), 1989 (the scaled forward recursion).

R. Auckenthaler, M. Carey and H. Lloyd-Thomas, "Score normalization for
text-independent speaker verification systems", Digital Signal Processing 10, 2000
(cohort and Z-norm score normalisation).

Offers :func:`features`, :class:`GenreClassifier` and :data:`UNKNOWN`.
"""

from __future__ import annotations

import numpy as np
from hmmlearn.hmm import GaussianHMM
from scipy.cluster.vq import kmeans2
from scipy.ndimage import uniform_filter1d
from threadpoolctl import threadpool_limits

from dancebench.audio import genre_storage
from dancebench.audio.genre_features import (  # noqa: F401  (public names of this module)
    FRAME_RATE,
    N_FEATURES,
    N_MFCC,
    SAMPLE_RATE,
    _transposed,
    features,
)
from dancebench.audio.genre_hmm import (  # noqa: F401
    _chunks,
    _frame_loglik,
    _log_emissions,
    _window_loglik,
    _windows,
    centre_votes,
)
from dancebench.audio.genre_rejection import (  # noqa: F401
    MIN_MARGIN,
    OCCUPANCY_FLOOR,
    UNKNOWN,
    _background_loglik,
    _rival,
    _window_occupancy,
    occupancy_profile,
    occupancy_z,
)
from dancebench.audio.genre_storage import FORMAT_VERSION  # noqa: F401
from dancebench.errors import InputError, NotFittedError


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
        windows, averaged likewise; a window above it and above
        ``reject_occupancy_copies`` is ``"unknown"`` (``inf`` disables this test).
    reject_occupancy_copies : float
        Largest RMS z-score of the occupancy against the windows of the genre's
        training clips and their transposed copies, averaged likewise (``-inf``: the
        occupancy test of the clips alone).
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
                 reject_occupancy_copies=2.0, reject_smoothing=13,
                 transpose_semitones=(-2.0, 2.0), seed=0):
        self.n_states = n_states
        self.n_iter = n_iter
        self.window_s = window_s
        self.hop_s = hop_s
        self.smoothing = smoothing
        self.reject_llr = reject_llr
        self.reject_share = reject_share
        self.reject_occupancy = reject_occupancy
        self.reject_occupancy_copies = reject_occupancy_copies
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
        copies, copy_labels = [], []
        if len(self.transpose_semitones):
            copies = [(features(_transposed(t, sr, k), sr) - self.mean_) / self.scale_
                      for t in tracks for k in self.transpose_semitones]
            copy_labels = [g for g in labels for _ in self.transpose_semitones]
            self.models_ = {g: self._fit_model(g, _chunks(feats + copies,
                                                          labels + copy_labels, g, window), i)
                            for i, g in enumerate(self.genres_)}
        hop = max(1, int(round(self.hop_s * FRAME_RATE)))
        self.occupancy_, self.occupancy_copies_ = {}, {}
        for g, model in references.items():
            clips = [f for f, label in zip(feats, labels, strict=True) if label == g]
            self.occupancy_[g] = (model, *occupancy_profile(model, clips, window, hop))
            clips += [f for f, label in zip(copies, copy_labels, strict=True) if label == g]
            self.occupancy_copies_[g] = occupancy_profile(model, clips, window, hop)
        self.margin_scale_ = None
        margins = {g: [] for g in self.genres_}
        for f, label in zip(feats, labels, strict=True):
            if len(f) >= window:
                _, _, best, margin, *_ = self._decide(None, sr, f)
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

        Shapes (W, 2), (W, G + 1), (W, 4, G + 1), (W,) and (W, 3, G, 2). The background is
        the last column of the scores. The quarters are the mean per-frame
        log-likelihood of each quarter of the window given the frames before it in the
        window (one forward pass). The z-scores are those of the whole window and of its
        two halves under every genre's model, against both profiles (:meth:`_occupancy_z`).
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
        votes = centre_votes(feats, models, starts + window // 2)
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

        Parts: the whole window and its halves; shape (W, 3, G, 2), the last axis against
        the windows of the clips and against those of the clips and their transposed
        copies. The z-score of a state is the deviation of its occupancy from the mean
        over the windows divided by their spread (plus ``OCCUPANCY_FLOOR``); the RMS runs
        over states.
        """
        half = max(1, window // 2)
        parts = [(0, window), (0, half), (window - half, window)]
        out = []
        for g in self.genres_:
            model, mean, scale = self.occupancy_[g]
            occupancy = _window_occupancy(model, feats, starts, parts)
            out.append(np.stack([occupancy_z(occupancy, mean, scale),
                                 occupancy_z(occupancy, *self.occupancy_copies_[g])], axis=2))
        return np.stack(out, axis=2)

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
        spans, scores, best, margin, share, z, z_copies = self._decide(samples, sr)
        reject = ((margin < self.reject_llr) | (share < self.reject_share)
                  | ((z > self.reject_occupancy) & (z_copies > self.reject_occupancy_copies)))
        return [(float(start), float(end),
                 UNKNOWN if low else self.genres_[g],
                 {name: float(v) for name, v in zip(self.genres_, row[:-1], strict=True)})
                for (start, end), g, low, row in zip(spans, best, reject, scores, strict=True)]

    def _decide(self, samples, sr, feats=None):
        """Spans, scores, best genre, smoothed margin, margin share and both occupancy z.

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
        z = np.where(straddle[:, None], z[:, 1:].min(axis=1), z[:, 0])
        width = int(self.reject_smoothing)
        margin = uniform_filter1d(margin, width, mode="nearest")
        z = uniform_filter1d(z, width, axis=0, mode="nearest")
        scale = getattr(self, "margin_scale_", None)
        share = margin / (np.array([scale[g] for g in self.genres_])[best] if scale else 1.0)
        return spans, scores, best, margin, share, z[:, 0], z[:, 1]

    def rejection_statistics(self, samples, sr=SAMPLE_RATE):
        """The statistics the rejection rule compares with its thresholds.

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
            and the ``margin`` (nats per frame), ``margin_share``, ``occupancy_z`` and
            ``occupancy_copies_z`` of that genre, each averaged over
            ``reject_smoothing`` windows, as float arrays (W,); a window is
            ``"unknown"`` when ``margin < reject_llr``, ``margin_share <
            reject_share``, or ``occupancy_z > reject_occupancy`` and
            ``occupancy_copies_z > reject_occupancy_copies``.
        """
        _, _, best, margin, share, z, z_copies = self._decide(samples, sr)
        return {"genre": [self.genres_[g] for g in best], "margin": margin,
                "margin_share": share, "occupancy_z": z, "occupancy_copies_z": z_copies}

    # ------------------------------------------------------------------ storage
    def save(self, directory, *, force=False):
        """Write the fitted classifier to ``directory`` (:func:`genre_storage.save`).

        Parameters
        ----------
        directory : str or Path
            Target folder, written aside and renamed into place; receives ``genre.json``
            and ``genre.npz``.
        force : bool
            Replace an existing non-empty folder (one dancebench made) whole.
        """
        genre_storage.save(self, directory, force=force)

    @classmethod
    def load(cls, directory):
        """Read a classifier written by :meth:`save` (:func:`genre_storage.load`).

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
        return genre_storage.load(cls, directory)
