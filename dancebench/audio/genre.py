"""Music genre by MFCC features and one HMM per genre (Bagci & Erzin 2007, as in Ofli 2008).

:class:`GenreClassifier` holds the settings and the fitted models and offers the
classifier's interface; each idea lives in its own module:

- Features: 39 MFCC features per 10 ms frame, standardised by the training frames, and
  the transposed training copies (:mod:`dancebench.audio.genre_features`).
- Fitting: one ergodic diagonal-Gaussian HMM per genre, trained by Baum-Welch on windows
  of ``window_s`` of that genre's clips and their copies
  (:mod:`dancebench.audio.genre_training`).
- Scoring: the scaled forward recursion on every window at once and the per-frame
  likelihoods (:mod:`dancebench.audio.genre_hmm`).
- Decision and change voting: a test track is cut into windows of ``window_s`` every
  ``hop_s``; each window takes the genre of the highest mean per-frame log-likelihood,
  or, when it straddles a change of genre, the genre most frames near its centre vote
  for (:mod:`dancebench.audio.genre_decision`).
- Rejection ("unknown"), beyond the paper: a window is ``"unknown"`` when its margin,
  margin share or state occupancy is out of bounds
  (:mod:`dancebench.audio.genre_rejection` explains the rule;
  :meth:`GenreClassifier.rejection_statistics` returns the statistics, and
  ``docs/decisions/0006-genre-on-the-family.md`` and ``0011`` how the thresholds were
  chosen).
- Storage: :meth:`GenreClassifier.save` and :meth:`GenreClassifier.load`
  (:mod:`dancebench.audio.genre_storage`, which describes the files).

References
----------
C. Bagci and E. Erzin, "Automatic classification of musical genres using inter-genre
similarity", IEEE Signal Processing Letters 14(8), 2007.

F. Ofli et al., "Audio-driven human body
motion analysis and synthesis", ICASSP 2008.

Offers :func:`features`, :class:`GenreClassifier` and :data:`UNKNOWN`.
"""

from __future__ import annotations

import numpy as np
from hmmlearn.hmm import GaussianHMM

from dancebench.audio import genre_decision, genre_storage, genre_training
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
        return genre_training.fit(self, tracks, labels, sr)

    # --------------------------------------------------------------- prediction
    def _check_fitted(self):
        if not hasattr(self, "models_"):
            raise NotFittedError("GenreClassifier is not fitted: call fit() or load() first")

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
        spans, scores = genre_decision.score(self, samples, sr)[:2]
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
        spans, scores, best, margin, share, z, z_copies = genre_decision.decide(self, samples, sr)
        reject = ((margin < self.reject_llr) | (share < self.reject_share)
                  | ((z > self.reject_occupancy) & (z_copies > self.reject_occupancy_copies)))
        return [(float(start), float(end),
                 UNKNOWN if low else self.genres_[g],
                 {name: float(v) for name, v in zip(self.genres_, row[:-1], strict=True)})
                for (start, end), g, low, row in zip(spans, best, reject, scores, strict=True)]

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
        _, _, best, margin, share, z, z_copies = genre_decision.decide(self, samples, sr)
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
