"""Dance-figure models: three left-to-right Gaussian HMMs per figure (Ofli et al., ICASSP 2008).

A dance figure is learnt from the *captured* angles of its labelled repetitions
(``segments.csv`` rows ``figure, genre, start_frame, end_frame``, end exclusive). The
22 DoF are split into the body groups of ``body.json`` and each group gets its own
left-to-right HMM with one full-covariance Gaussian per state (hmmlearn
``GaussianHMM``):

- ``torso`` (6): the root, in a representation that does not depend on where the
  dancer stands or which way they face when the repetition starts. With ``p0`` the
  root position and ``psi0`` the heading (yaw of the body's forward x axis) at the
  repetition's first frame, the features are ``Rz(-psi0) @ (p - p0)`` for x and y,
  the absolute pelvis height z, and the exponential map of ``Rz(-psi0) @ R_root``.
  :func:`torso_features` and :func:`torso_absolute` convert both ways;
- ``upper`` (8) and ``lower`` (8): the joint angles as they are (exp maps and hinges).

Where the HMM's clock starts. A segment starts on the figure's first beat, where a
dancer is usually *holding* a pose: a left-to-right HMM over such repetitions puts each
state from one held pose to the next, so its mean is a pose between two key poses and
the state's middle falls in a move (measured: belly lower-body state centres at 0.21,
0.67, 1.22, ... beats against key poses at 0, 0.5, 1.0, ...). Each group's repetitions
are therefore rotated (cyclically; a repetition ends in the pose the next one starts
in) to start at :func:`move_phase`, the speed maximum of their mean repetition
(:func:`mean_repetition`) nearest the figure's start, in the middle of a move: then each
state holds one pose. The group's clock offset (``GroupHMM.offset_``, a share of the
figure) is stored with it and synthesis plays state ``i`` over figure phases
``offset_ + phases_[i .. i+1]``. A frame stands for the ``1 / T`` of the figure centred
on its time, so the clock starts half a frame before the first frame of the rotated
repetitions: dating states by their frames' indices alone put every state half a frame
late (measured on truth + N(0, 0.02) angles of default-preset takes: salsa state
middles 0.03-0.07 beats after their key poses, belly 0.03-0.04; now within +-0.03 for
the legs and arms, the torso's within +-0.1 either way).

Every repetition starts in state 0 and may only stay or move to the next state
(``startprob_`` and ``transmat_`` set by hand and ``init_params=""``, a structure
hmmlearn 0.3 keeps through EM). Means and covariances start from a uniform split of
every repetition into ``n`` segments, which is deterministic. After fitting, each
state's share of the figure is measured on the Viterbi paths of the training repetitions
(:attr:`GroupHMM.phases_`, boundaries in ``[0, 1]``): synthesis scales these shares to
the beat period. How long the dancer rests at each pose, the share of an interval
synthesis holds a state's mean (:attr:`GroupHMM.hold_share_`), is measured on the same
repetitions (:func:`hold_share`).

Models are stored as plain arrays + JSON (``figures.npz`` loaded with
``allow_pickle=False``, ``figures.json`` with the body layout and the npz's sha256);
loading checks integrity and, when a body is given, that the layout matches.

This module offers :class:`GroupHMM`, :class:`FigureModel`, :func:`repetitions`
(validated segments to per-figure repetitions), :func:`group_features`,
:func:`mean_repetition`, :func:`denoised_repetition`, :func:`phase_speed`,
:func:`cyclic_peaks`, :func:`move_phase`, :func:`hold_share`, :func:`fit_figures`,
:func:`save_figures`, :func:`load_figures`, :func:`torso_features`,
:func:`torso_absolute`, :func:`heading` and :func:`yaw_matrix`.
"""

from __future__ import annotations

import json
import logging
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hmmlearn.hmm import GaussianHMM
from scipy.signal import find_peaks
from scipy.stats import f as f_dist
from threadpoolctl import threadpool_limits

from dancebench.body import GROUPS, expmap_to_matrix, matrix_to_expmap
from dancebench.errors import InputError, ModelError, NotFittedError
from dancebench.files import atomic_write, check_input_file, read_json, sha256_file, short_repr

MODEL_SCHEMA = 3
#: Variance floor added to every state covariance (m^2 or rad^2): 3 mm or 0.2 degrees.
MIN_COVAR = 1e-5
#: Family-wise false-alarm rate of the test that keeps a frequency of the mean repetition
#: (:func:`denoised_repetition`): a conventional significance level, not a tuned one.
SIGNIFICANCE = 0.01


# ---------------------------------------------------------------------- torso frame
def heading(rotvec):
    """Yaw (rad) of the body's forward x axis about world z.

    Parameters
    ----------
    rotvec : np.ndarray [shape=(..., 3)]
        Root rotations as exponential maps.

    Returns
    -------
    psi : np.ndarray [shape=(...)]
    """
    R = expmap_to_matrix(rotvec)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def yaw_matrix(psi):
    """Rotation by ``psi`` (rad) about world z, shape ``(3, 3)``."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def torso_features(torso):
    """Torso DoF relative to the first frame's ground position and heading.

    Parameters
    ----------
    torso : np.ndarray [shape=(T, 6)]
        Root translation (m, world) and root exp map (rad), one row per frame.

    Returns
    -------
    features : np.ndarray [shape=(T, 6)]
        ``(dx, dy, z, rx, ry, rz)``: ground displacement in the start heading frame,
        absolute height, and the root rotation with the start heading removed.
    """
    torso = np.asarray(torso, dtype=float)
    back = yaw_matrix(-heading(torso[0, 3:]))
    out = np.empty_like(torso)
    out[:, :2] = ((torso[:, :3] - torso[0, :3]) @ back.T)[:, :2]
    out[:, 2] = torso[:, 2]
    out[:, 3:] = matrix_to_expmap(back @ expmap_to_matrix(torso[:, 3:]))
    return out


def torso_absolute(features, origin):
    """Invert :func:`torso_features` for a repetition starting at ``origin``.

    Parameters
    ----------
    features : np.ndarray [shape=(T, 6)]
    origin : tuple of float
        ``(x0, y0, psi0)``: ground position (m) and heading (rad) at the start.

    Returns
    -------
    torso : np.ndarray [shape=(T, 6)]
        Root translation (m) and exp map (rad) in the world frame.
    """
    features = np.asarray(features, dtype=float)
    x0, y0, psi0 = origin
    turn = yaw_matrix(psi0)
    out = np.empty_like(features)
    out[:, :2] = features[:, :2] @ turn[:2, :2].T + (x0, y0)
    out[:, 2] = features[:, 2]
    out[:, 3:] = matrix_to_expmap(turn @ expmap_to_matrix(features[:, 3:]))
    return out


def _check_torso_layout(body):
    torso = body.group_indices("torso")
    roles = [body.dofs[i].role for i in torso]
    if len(torso) != 6 or roles != ["translation"] * 3 + ["expmap"] * 3:
        raise InputError(f"{body.source}: the torso group must be the root translation (3) "
                         f"and exp map (3), got roles {roles}")
    return torso


def group_features(angles, body, group):
    """The HMM observation sequence of one group for one repetition.

    Parameters
    ----------
    angles : np.ndarray [shape=(T, n_dof)]
        Captured DoF values of one repetition.
    body : dancebench.body.Body
    group : str
        ``torso``, ``upper`` or ``lower``.

    Returns
    -------
    features : np.ndarray [shape=(T, n_group_dof)]
        :func:`torso_features` for the torso, the raw angles otherwise.
    """
    angles = np.asarray(angles, dtype=float)
    if group == "torso":
        return torso_features(angles[:, _check_torso_layout(body)])
    return angles[:, body.group_indices(group)]


def mean_repetition(sequences, n_frames):
    """Average of the repetitions over figure phase.

    Each repetition is resampled to ``n_frames`` points at phases ``k / n_frames`` by
    linear interpolation that wraps from its last frame to its first (a repetition
    ends where the next one starts), then the repetitions are averaged.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
    n_frames : int
        Points of the mean repetition, at least 2.

    Returns
    -------
    mean : np.ndarray [shape=(n_frames, D)]
    """
    phase = np.arange(n_frames) / n_frames
    return np.mean([np.stack([np.interp(phase * len(s), np.arange(len(s)), col, period=len(s))
                              for col in np.asarray(s, dtype=float).T], axis=1)
                    for s in sequences], axis=0)


def denoised_repetition(sequences, n_frames):
    """Mean repetition with the noise the repetitions disagree on filtered out.

    The repetitions are resampled over phase as in :func:`mean_repetition`. Their mean is
    expanded in a Fourier series over the figure (a repetition is one period); at each
    frequency ``k`` the power of the mean, ``P_k`` (summed over the features), is compared
    with the power its noise has, estimated from the repetitions themselves: the spread of
    the repetitions' own coefficients about the mean's, ``N_k = sum_i |X_ik - M_k|^2 /
    ((R - 1) R)`` for ``R`` repetitions. Each frequency is kept with the Wiener gain
    ``max(0, 1 - N_k / P_k)`` (Wiener, *Extrapolation, Interpolation, and Smoothing of
    Stationary Time Series*, 1949), so capture noise, which differs from repetition to
    repetition, is removed where it outweighs the figure. A frequency where the mean
    holds no more than noise has ``P_k / N_k`` distributed as ``F(2D, 2D(R - 1))``; only
    frequencies whose ratio is significant at :data:`SIGNIFICANCE` over all the tested
    frequencies (Bonferroni) are kept, the others would pass noise at gains up to a half.
    One repetition gives no noise estimate and is returned unfiltered.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
    n_frames : int
        Points of the mean repetition, at least 2.

    Returns
    -------
    mean : np.ndarray [shape=(n_frames, D)]
    """
    X = np.stack([mean_repetition([s], n_frames) for s in sequences])
    mean = X.mean(axis=0)
    n_reps, dims = len(X), X.shape[2]
    if n_reps < 2:
        return mean
    spectrum = np.fft.rfft(mean, axis=0)
    # each feature in units of its own spread, so that every one weighs alike in the test
    scale = np.maximum(np.std(X - mean, axis=(0, 1)), 1e-12)
    spread = np.fft.rfft((X - mean) / scale, axis=1)
    power = np.sum(np.abs(spectrum / scale) ** 2, axis=1)
    noise = np.sum(np.abs(spread) ** 2, axis=(0, 2)) / ((n_reps - 1) * n_reps)
    ratio = power / np.maximum(noise, 1e-300)
    significant = f_dist.sf(ratio, 2 * dims, 2 * dims * (n_reps - 1)) < (
        SIGNIFICANCE / len(power))
    gain = np.where(significant, np.clip(1.0 - 1.0 / np.maximum(ratio, 1e-300), 0.0, 1.0), 0.0)
    gain[0] = 1.0
    return np.fft.irfft(spectrum * gain[:, None], n=n_frames, axis=0)


def phase_speed(sequences):
    """Speed of the denoised mean repetition over phase, by central differences wrapping round.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]

    Returns
    -------
    speed : np.ndarray [shape=(N,)]
        Per frame, ``N`` is the shortest repetition's number of frames; the mean is
        :func:`denoised_repetition`.
    """
    n_frames = min(len(s) for s in sequences)
    if n_frames < 2:
        raise InputError(f"a repetition of {n_frames} frame has no speed; are the segments "
                         "empty?")
    mean = denoised_repetition(sequences, n_frames)
    # Central differences: half the noise of forward ones at the same time resolution.
    return np.linalg.norm(np.roll(mean, -1, axis=0) - np.roll(mean, 1, axis=0), axis=1) / 2


def move_phase(sequences):
    """Figure phase of the move nearest the start: where the HMM clock starts.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group.

    Returns
    -------
    offset : float
        Phase in ``(-0.5, 0.5]`` of the speed maximum of the mean repetition nearest
        phase 0 (cyclically); 0 for a group that does not move.
    """
    speed = phase_speed(sequences)
    if not np.median(speed) > 0:
        return 0.0
    peaks = cyclic_peaks(speed, 0.5 * np.median(speed))
    if len(peaks) == 0:
        return 0.0
    phases = peaks / len(speed)
    phases = np.where(phases > 0.5, phases - 1.0, phases)
    return float(phases[np.argmin(np.abs(phases))])


def hold_share(sequences, *, prominence=0.5):
    """Share of each move-to-move interval the motion rests at its pose.

    The repetitions' speed over phase (:func:`phase_speed`) is cut at its prominent
    minima (prominence at least ``prominence`` times the median speed), one interval per
    pose the dancer comes to. Synthesis plays each interval as a hold of a share ``h``
    followed by a move eased in and out by a smoothstep, whose peak speed is 1.5 times
    its mean; over the whole interval the mean speed is then ``(1 - h) / 1.5`` of the
    peak, so ``h = 1 - 1.5 * mean / peak`` per interval (clipped to ``[0, 1)``): a
    moment estimate of synthesis's own timing model from the captured motion. The
    median over the intervals is returned; 0 when the speed has fewer than two such
    minima (motion that never comes to rest) or the group does not move.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group.
    prominence : float
        Of a speed minimum, as a share of the median speed.

    Returns
    -------
    share : float
        In ``[0, 1)``.
    """
    speed = phase_speed(sequences)
    if not np.median(speed) > 0:
        return 0.0
    stops = np.sort(cyclic_peaks(-speed, prominence * np.median(speed)))
    if len(stops) < 2:
        return 0.0
    shares = []
    for a, b in zip(stops, np.r_[stops[1:], stops[0] + len(speed)], strict=True):
        part = speed[np.arange(a, b + 1) % len(speed)]
        if part.max() > 0:
            shares.append(1.0 - 1.5 * part.mean() / part.max())
    return float(np.clip(np.median(shares), 0.0, 1.0 - 1e-9)) if shares else 0.0


def cyclic_peaks(signal, prominence):
    """Indices of the peaks of a periodic signal whose prominence reaches ``prominence``.

    Three periods side by side, so peaks near the seam get their full prominence.
    """
    n = len(signal)
    peaks, _ = find_peaks(np.tile(signal, 3), prominence=prominence)
    return peaks[(peaks >= n) & (peaks < 2 * n)] - n


# ---------------------------------------------------------------------- one HMM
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


# ---------------------------------------------------------------------- a figure
@dataclass
class FigureModel:
    """A dance figure: one :class:`GroupHMM` per group, its timing and closing offset.

    Attributes
    ----------
    name, genre : str
    groups : dict of str to GroupHMM
        ``torso``, ``upper`` and ``lower``.
    beats : int
        Length of the figure in beats.
    bpm : float
        Average tempo of the training repetitions.
    closing : np.ndarray [shape=(6,)]
        Mean torso features at the end of a repetition (where the next one starts).
    n_repetitions : int
    """

    name: str
    genre: str
    groups: dict
    beats: int
    bpm: float
    closing: np.ndarray
    n_repetitions: int
    n_states: dict = field(init=False)

    def __post_init__(self):
        self.n_states = {g: int(h.n_states) for g, h in self.groups.items()}


def read_segments(path):
    """Read ``segments.csv`` (``figure, genre, start_frame, end_frame``) into tuples."""
    path = Path(path)
    try:
        lines = path.read_text().strip().splitlines()
    except FileNotFoundError:
        raise InputError(f"{path}: segments file not found") from None
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    if header != ["figure", "genre", "start_frame", "end_frame"]:
        raise InputError(f"{path}: header {header} is not figure,genre,start_frame,end_frame")
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        parts = [p.strip() for p in line.split(",")]
        try:
            rows.append((parts[0], parts[1], int(parts[2]), int(parts[3])))
        except (IndexError, ValueError):
            raise InputError(f"{path}, line {k}: {line!r} is not figure,genre,start,end "
                             "with integer frames") from None
    return rows


def repetitions(angles, segments, *, source="segments.csv"):
    """Validated labelled repetitions, grouped by figure.

    Parameters
    ----------
    angles : np.ndarray [shape=(T, n_dof)]
        Captured angles of the take.
    segments : list of tuple
        ``(figure, genre, start_frame, end_frame)``, end exclusive.
    source : str
        Name of the segments file, for error messages.

    Returns
    -------
    reps : dict of str to tuple
        ``figure -> (genre, [angles[start:end], ...])`` in order of appearance.
    """
    n_frames = len(angles)
    reps, last_end = {}, None
    for figure, genre, start, end in sorted(segments, key=lambda s: s[2]):
        if not 0 <= start < end <= n_frames:
            raise InputError(f"{source}: segment {figure!r} [{start}, {end}) is outside the "
                             f"{n_frames} captured frames or empty (frames are 0-based, end "
                             "exclusive)")
        if last_end is not None and start < last_end:
            raise InputError(f"{source}: segment {figure!r} starting at frame {start} overlaps "
                             f"the previous one ending at {last_end}")
        last_end = end
        known = reps.setdefault(figure, (genre, []))
        if known[0] != genre:
            raise InputError(f"{source}: figure {figure!r} is labelled both {known[0]!r} and "
                             f"{genre!r}")
        known[1].append(np.asarray(angles[start:end], dtype=float))
    return reps


def merge_repetitions(per_take):
    """Merge :func:`repetitions` of several takes; each figure needs two or more repetitions."""
    merged = {}
    for reps, source in per_take:
        for figure, (genre, seqs) in reps.items():
            known = merged.setdefault(figure, (genre, [], []))
            if known[0] != genre:
                raise InputError(f"{source}: figure {figure!r} is labelled {genre!r} here but "
                                 f"{known[0]!r} in another take")
            known[1].extend(seqs)
            known[2].append(str(source))
    for figure, (_, seqs, sources) in merged.items():
        if len(seqs) < 2:
            raise InputError(f"{', '.join(sources)}: figure {figure!r} has {len(seqs)} "
                             "repetition; an HMM needs at least 2 (label more repetitions)")
    return {f: (g, s) for f, (g, s, _) in merged.items()}


def fit_figures(reps, body, n_states, timing, **hmm_options):
    """Fit the three group HMMs of every figure.

    Parameters
    ----------
    reps : dict
        ``figure -> (genre, [angles (T_i, n_dof), ...])`` from :func:`merge_repetitions`.
    body : dancebench.body.Body
    n_states : dict
        ``(figure, group) -> int`` states (e.g. chosen by :mod:`dancebench.motion.selection`).
    timing : dict
        ``figure -> FigureTiming`` (:mod:`dancebench.motion.timing`).
    **hmm_options
        Passed to :class:`GroupHMM`.

    Returns
    -------
    figures : list of FigureModel
    """
    figures = []
    for name, (genre, seqs) in reps.items():
        groups = {}
        for group in GROUPS:
            feats = [group_features(s, body, group) for s in seqs]
            offset = move_phase(feats)
            shifts = [int(round(offset * len(f))) for f in feats]
            hmm = GroupHMM(n_states[name, group], **hmm_options)
            groups[group] = hmm.fit([np.roll(f, -k, axis=0)
                                     for f, k in zip(feats, shifts, strict=True)])
            # the clock starts where the first frame's share of the figure starts
            hmm.offset_ = float(np.mean([(k - 0.5) / len(f)
                                         for f, k in zip(feats, shifts, strict=True)]))
        closing = np.mean([group_features(s, body, "torso")[-1] for s in seqs], axis=0)
        figures.append(FigureModel(name, genre, groups, int(timing[name].beats),
                                   float(timing[name].bpm), closing, len(seqs)))
    return figures


# ---------------------------------------------------------------------- storage
def _layout(body):
    return [[d.name, d.group] for d in body.dofs]


def save_figures(figures, body, directory):
    """Write ``figures.npz`` and ``figures.json`` into ``directory`` (atomically).

    Parameters
    ----------
    figures : list of FigureModel
    body : dancebench.body.Body
    directory : path
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays, meta = {}, []
    for k, fig in enumerate(figures):
        for group, hmm in fig.groups.items():
            arrays.update(hmm.to_arrays(f"f{k}/{group}/"))
        arrays[f"f{k}/closing"] = fig.closing
        meta.append({"name": fig.name, "genre": fig.genre, "beats": fig.beats, "bpm": fig.bpm,
                     "n_repetitions": fig.n_repetitions, "n_states": fig.n_states})
    npz = directory / "figures.npz"

    def write_npz(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(npz, write_npz)
    doc = {"schema": MODEL_SCHEMA, "body_layout": _layout(body), "figures": meta,
           "arrays": {"file": npz.name, "sha256": sha256_file(npz)}}
    atomic_write(directory / "figures.json",
                 lambda tmp: Path(tmp).write_text(json.dumps(doc, indent=1)))


def load_figures(directory, *, body=None):
    """Read figures written by :func:`save_figures`.

    Parameters
    ----------
    directory : path
    body : dancebench.body.Body, optional
        When given, its DoF names and groups must match the stored layout.

    Returns
    -------
    figures : list of FigureModel
    layout : list of [name, group]
        The stored body layout.
    """
    directory = Path(directory)
    meta_path = directory / "figures.json"
    if not meta_path.exists():
        raise ModelError(f"{meta_path}: not found; is {directory} a model from "
                         "`dancebench train`?")
    try:
        return _read_figures(directory, meta_path, body)
    except ModelError:
        raise
    except InputError as err:  # the file readers' own refusals: not JSON, not a file, too big
        raise ModelError(str(err)) from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, TypeError,
            IndexError, AttributeError) as err:
        raise ModelError(f"{directory}: the figure model is damaged ({type(err).__name__}: "
                         f"{short_repr(str(err))}); retrain it with `dancebench train`") from None


def _read_figures(directory, meta_path, body):
    """:func:`load_figures` without its translation of damage into :class:`ModelError`."""
    doc = read_json(meta_path, "figure model (figures.json)")
    if not isinstance(doc, dict) or doc.get("schema") != MODEL_SCHEMA:
        schema = doc.get("schema") if isinstance(doc, dict) else doc
        raise ModelError(f"{meta_path}: schema {short_repr(schema)}, expected {MODEL_SCHEMA}")
    if body is not None and doc["body_layout"] != _layout(body):
        raise ModelError(f"{meta_path}: trained for the body layout {doc['body_layout']} "
                         f"which differs from {body.source}; retrain for this body")
    name = doc["arrays"]["file"]
    if not isinstance(name, str) or Path(name).name != name or name in ("", ".", ".."):
        raise ModelError(f"{meta_path}: arrays file {short_repr(name)} must be a file name "
                         "inside the model folder")
    npz = directory / name
    if not npz.exists():
        raise ModelError(f"{npz}: missing or its sha256 differs from {meta_path}; the model "
                         "was modified or copied incompletely")
    check_input_file(npz, "figure model arrays")
    if sha256_file(npz) != doc["arrays"]["sha256"]:
        raise ModelError(f"{npz}: missing or its sha256 differs from {meta_path}; the model "
                         "was modified or copied incompletely")
    sizes = {g: sum(1 for _, grp in doc["body_layout"] if grp == g) for g in GROUPS}
    with np.load(npz, allow_pickle=False) as arrays:
        figures = []
        for k, m in enumerate(doc["figures"]):
            groups = {g: GroupHMM.from_arrays(arrays, f"f{k}/{g}/") for g in GROUPS}
            for g, hmm in groups.items():
                if hmm.means_.shape[1] != sizes[g]:
                    raise ModelError(f"{npz}: figure {m['name']!r} {g} HMM has "
                                     f"{hmm.means_.shape[1]} dims, the layout {sizes[g]}")
            figures.append(FigureModel(m["name"], m["genre"], groups, int(m["beats"]),
                                       float(m["bpm"]), arrays[f"f{k}/closing"],
                                       int(m["n_repetitions"])))
    return figures, doc["body_layout"]
