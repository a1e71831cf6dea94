"""A left-to-right Gaussian HMM for one body group of one figure (hmmlearn ``GaussianHMM``).

One full-covariance Gaussian per state. Every repetition starts in state 0 and may only
stay or move to the next state (``startprob_`` and ``transmat_`` set by hand and
``init_params=""``, a structure hmmlearn 0.3 keeps through EM). Means and covariances
start from a uniform split of every repetition into ``n`` segments, which is
deterministic. After fitting, each state's share of the figure is measured on the
Viterbi paths of the training repetitions (:attr:`GroupHMM.phases_`, boundaries in
``[0, 1]``): synthesis scales these shares to the beat period. How long the dancer rests
at each pose, the share of an interval synthesis holds a state's mean
(:attr:`GroupHMM.hold_share_`), is measured on the same repetitions
(:func:`~dancebench.motion.repetitions.hold_share`).

References
----------
Rabiner, "A tutorial on hidden Markov models and selected applications in speech
recognition", Proc. IEEE 77(2), 1989 (left-to-right models, Baum-Welch, Viterbi).

Offers :class:`GroupHMM`.
"""

from __future__ import annotations

import logging
import warnings

import numpy as np
from hmmlearn.hmm import GaussianHMM
from threadpoolctl import threadpool_limits

from dancebench.errors import InputError, NotFittedError
from dancebench.motion.repetitions import hold_share

#: Variance floor added to every state covariance (m^2 or rad^2): 3 mm or 0.2 degrees.
MIN_COVAR = 1e-5


class GroupHMM:
    """Left-to-right HMM, one full-covariance Gaussian per state, for one body group.

    Parameters
    ----------
    n_states : int
        Number of states (at least 2).
    n_iter : int
        Maximum Baum-Welch iterations.
    tol : float
        Convergence threshold on the log-likelihood gain.
    min_covar : float
        Variance floor of the initial covariances and strength of the covariance
        prior (m^2 or rad^2).
    """

    def __init__(self, n_states, *, n_iter=25, tol=1e-3, min_covar=MIN_COVAR):
        self.n_states = n_states
        self.n_iter = n_iter
        self.tol = tol
        self.min_covar = min_covar

    def _hmm(self, covars_prior=0.0):
        return GaussianHMM(self.n_states, covariance_type="full", min_covar=self.min_covar,
                           covars_prior=covars_prior, n_iter=self.n_iter, tol=self.tol,
                           params="tmc", init_params="", implementation="scaling")

    def fit(self, sequences):
        """Fit to repetitions of one figure.

        Parameters
        ----------
        sequences : list of np.ndarray [shape=(T_i, D)]
            One observation sequence per repetition, each at least ``n_states`` frames.

        Returns
        -------
        self : GroupHMM
        """
        n = int(self.n_states)
        if n < 2:
            raise InputError(f"n_states={self.n_states}: a left-to-right HMM needs at least 2")
        sequences = [np.asarray(s, dtype=float) for s in sequences]
        short = [len(s) for s in sequences if len(s) < n]
        if short:
            raise InputError(f"repetitions of {short} frames are shorter than {n} states; "
                             "use fewer states or longer repetitions")
        # Uniform segmentation: frame k of a T-frame repetition belongs to state k*n//T.
        labels = np.concatenate([np.arange(len(s)) * n // len(s) for s in sequences])
        X = np.concatenate(sequences)
        d = X.shape[1]
        means = np.stack([X[labels == i].mean(axis=0) for i in range(n)])
        covars = np.stack([np.cov(X[labels == i], rowvar=False).reshape(d, d)
                           + self.min_covar * np.eye(d) for i in range(n)])
        stay = 1.0 - n / np.mean([len(s) for s in sequences])
        stay = float(np.clip(stay, 0.5, 0.99))
        transmat = np.diag(np.full(n, stay)) + np.diag(np.full(n - 1, 1.0 - stay), 1)
        transmat[-1, -1] = 1.0
        # Covariance prior: ``min_covar * I`` worth one average state's frames, so a state
        # that EM starves of frames keeps a well-conditioned covariance.
        hmm = self._hmm(covars_prior=self.min_covar * np.eye(d) * len(X) / n)
        hmm.startprob_ = np.eye(n)[0]
        hmm.transmat_ = transmat
        hmm.means_ = means
        hmm.covars_ = covars
        # One BLAS thread: hmmlearn's many small triangular solves are ten times slower
        # when threads contend (measured on 2 cores).
        log = logging.getLogger("hmmlearn.base")
        level = log.level
        log.setLevel(logging.ERROR)  # EM stalling at the tolerance is logged, not an error
        try:
            with warnings.catch_warnings(), threadpool_limits(1):
                warnings.simplefilter("ignore")
                hmm.fit(X, [len(s) for s in sequences])
                self._set_fitted(hmm.startprob_, hmm.transmat_, hmm.means_, hmm.covars_)
                self.phases_ = self._phases(sequences)
                self.offset_ = 0.0
                self.hold_share_ = hold_share(sequences)
        finally:
            log.setLevel(level)
        return self

    def _set_fitted(self, startprob, transmat, means, covars):
        self.startprob_ = np.asarray(startprob, dtype=float)
        self.transmat_ = np.asarray(transmat, dtype=float)
        self.means_ = np.asarray(means, dtype=float)
        self.covars_ = np.asarray(covars, dtype=float)
        self.n_states = len(self.startprob_)
        self._model = self._hmm()
        self._model.startprob_ = self.startprob_
        self._model.transmat_ = self.transmat_
        self._model.means_ = self.means_
        self._model.covars_ = self.covars_

    def _check_fitted(self):
        if not hasattr(self, "means_"):
            raise NotFittedError("GroupHMM is not fitted; call fit() first")

    def _phases(self, sequences):
        share = np.zeros(self.n_states)
        for s in sequences:
            share += np.bincount(self.decode(s), minlength=self.n_states) / len(s)
        share = np.maximum(share / len(sequences), 1e-3)
        return np.concatenate([[0.0], np.cumsum(share) / share.sum()])

    def decode(self, sequence):
        """Viterbi state path, shape ``(T,)``."""
        self._check_fitted()
        with threadpool_limits(1):
            return self._model.predict(np.asarray(sequence, dtype=float))

    def score_per_frame(self, sequences):
        """Average log-likelihood per frame of the sequences (the paper's Figure 4 ordinate)."""
        self._check_fitted()
        X = np.concatenate(sequences)
        with threadpool_limits(1):
            return float(self._model.score(X, [len(s) for s in sequences]) / len(X))

    def to_arrays(self, prefix):
        """Fitted parameters as named arrays (keys ``prefix + name``)."""
        self._check_fitted()
        return {prefix + k: np.asarray(getattr(self, k + "_"))
                for k in ("startprob", "transmat", "means", "covars", "phases", "offset",
                          "hold_share")}

    @classmethod
    def from_arrays(cls, arrays, prefix):
        """Rebuild a fitted model from :meth:`to_arrays` output."""
        hmm = cls(len(arrays[prefix + "startprob"]))
        hmm._set_fitted(*(arrays[prefix + k] for k in ("startprob", "transmat", "means",
                                                       "covars")))
        hmm.phases_ = np.asarray(arrays[prefix + "phases"], dtype=float)
        hmm.offset_ = float(arrays[prefix + "offset"])
        hmm.hold_share_ = float(arrays[prefix + "hold_share"])
        return hmm
