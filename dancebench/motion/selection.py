"""Number of HMM states per figure and group (Ofli et al., ICASSP 2008, Figure 4).

For each figure and body group, a :class:`~dancebench.motion.hmm.GroupHMM` is trained
with every state count in ``2 .. 19`` on the labelled repetitions, and its average
log-likelihood per frame on those repetitions is recorded (:func:`sweep`): the paper's
Figure 4, plotted by :func:`plot_sweeps` with the selected counts circled. One of
:data:`RULES` turns the repetitions (or the sweep) into a count (:func:`select_states`,
``rule=``); a state stands for one pose of the figure, so every rule counts poses:

- ``poses`` (default): a group whose motion rests less than :data:`STILL_SHARE` of each
  interval between poses (:func:`~dancebench.motion.repetitions.hold_share`) is counted by
  the variation of its repetitions (:func:`count_poses`), any other by its holds as
  ``holds`` does. Motion that flows through its poses has no stops to count, but each
  repetition misses each pose a little and the motion between poses follows: the power
  spectrum of the repetitions' deviations from their mean is that of a spline through
  ``K`` independent pose deviations (flat up to about ``K / 2`` cycles per repetition,
  steeply falling beyond) over the floor of the capture noise (white, or low-pass as a
  tracker's persisting errors are), and the ``K`` whose model spectrum fits best is
  taken. The model is synthesis's own model of a figure
  (:mod:`dancebench.motion.synthesis`: a cubic spline path through the poses, timed by
  holds and smoothstep moves); for motion that holds its poses long, the sharp stops
  widen the spectrum and the holds count better.
- ``holds``: one state per *held pose*. A dancer who hits and holds each key pose of a
  figure and moves between them has one speed minimum per key pose. The repetitions of
  one figure and group are resampled over figure phase to the shortest one's number of
  frames and averaged, and the average is filtered of what the repetitions disagree on
  (:func:`~dancebench.motion.repetitions.denoised_repetition`, a Wiener filter whose noise
  is estimated from the repetitions: few long repetitions leave capture noise whose
  speed ripples would outnumber the holds). The speed of this mean repetition is taken
  by central differences, wrapping from the last frame to the first (a repetition ends
  in the pose the next one starts in), as the Euclidean norm over the group's features
  (radians, and metres for the torso's translations: a metre counts as a radian at one
  metre). :func:`count_holds` counts its minima whose prominence
  (:func:`scipy.signal.find_peaks`) is at least :data:`HOLD_PROMINENCE` times the median
  speed. This is segmentation at zero velocity (Fod, Mataric & Jenkins, "Automated
  derivation of primitives for movement classification", Autonomous Robots 12, 2002),
  applied to the average repetition.
- ``saturation``: with ``L(n)`` the curve and ``G = max L - L(n_min)`` the sweep's gain,
  the smallest ``n`` with ``L(n) >= L(n_min) + SATURATION_FRACTION * G``
  (:func:`saturation_point`; a flat curve, ``G`` below ``1e-9``, selects ``n_min``).

Rules that read the likelihood curve land where its range puts them rather than at the
poses: beyond the pose count more states keep paying off by splitting the moves between
poses. The measurements behind the default (hits per rule on the world family at
development seeds) are in ``docs/decisions/0004-figure-models-on-the-figure-family.md``.

This module offers :func:`sweep` (one curve), :func:`saturation_point`,
:func:`count_holds`, :func:`variation_spectrum`, :func:`noise_floors` and
:func:`count_poses` (the rules),
:func:`select_states` (all figures and groups) and :func:`plot_sweeps` (the six curves).
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.interpolate import CubicSpline

from dancebench.body import GROUPS
from dancebench.errors import InputError
from dancebench.files import atomic_write
from dancebench.motion.features import group_features
from dancebench.motion.hmm import GroupHMM
from dancebench.motion.repetitions import cyclic_peaks, hold_share, mean_repetition, phase_speed

#: State counts swept, as in the paper's Figure 4.
STATE_RANGE = tuple(range(2, 20))
#: Share of the sweep's total likelihood gain the selected count must reach.
SATURATION_FRACTION = 0.8
#: A speed minimum of the mean repetition is a held pose when it lies at least this share
#: of the median speed below the lower of its two neighbouring maxima (its prominence).
HOLD_PROMINENCE = 0.5
#: Rule ``poses``: a figure whose motion rests less than this share of each interval
#: (:func:`~dancebench.motion.repetitions.hold_share`) is counted by its variation spectrum
#: (:func:`count_poses`), one that rests longer by its holds (:func:`count_holds`). A
#: setting measured across the world family at development seeds (decision record 0004).
STILL_SHARE = 0.2
#: Timings the variation spectrum's model is tried with (:func:`count_poses`): None for
#: motion flowing through its poses, else the share of each interval held before an
#: eased move (0: the motion stops at each pose without holding it).
HOLD_GRID = (None, 0.0, 0.2, 0.4, 0.6, 0.8)
#: Steps between the corners of :func:`noise_floors` (a grid resolution, not tuned).
FLOOR_STEP_OCTAVES = 0.5
#: :func:`count_poses` counts at most one pose per this many frames of the shortest
#: repetition, so that the model's steep fall beyond ``K / 2`` cycles and its notch at
#: ``K`` stay inside the spectrum, where they tell it from a low-pass noise floor. A
#: setting measured across the world family at development seeds (decision record 0027).
FRAMES_PER_POSE = 4
#: The state rules :func:`select_states` offers (see the module docstring); the first is
#: the default.
RULES = ("poses", "holds", "saturation")


def sweep(sequences, *, states=STATE_RANGE, **hmm_options):
    """Average log-likelihood per frame of HMMs with each number of states.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group.
    states : sequence of int
        State counts to try; counts above the shortest repetition are skipped (NaN).
    **hmm_options
        Passed to :class:`~dancebench.motion.hmm.GroupHMM`.

    Returns
    -------
    loglik : np.ndarray [shape=(len(states),)]
        Nats per frame; NaN where the count was skipped.
    """
    shortest = min(len(s) for s in sequences)
    return np.array([GroupHMM(n, **hmm_options).fit(sequences).score_per_frame(sequences)
                     if n <= shortest else np.nan for n in states])


def saturation_point(states, loglik, *, fraction=SATURATION_FRACTION):
    """The saturation rule of this module's docstring.

    Parameters
    ----------
    states : sequence of int [shape=(S,)]
    loglik : np.ndarray [shape=(S,)]
        Curve from :func:`sweep`; NaN entries are ignored.
    fraction : float
        In ``(0, 1]``.

    Returns
    -------
    n : int
        The selected number of states.
    """
    states = np.asarray(states)
    loglik = np.asarray(loglik, dtype=float)
    if not 0 < fraction <= 1:
        raise InputError(f"saturation fraction {fraction} is not in (0, 1]")
    ok = np.isfinite(loglik)
    if not ok.any():
        raise InputError("the state sweep has no finite log-likelihood; are the "
                         "repetitions shorter than 2 frames?")
    states, loglik = states[ok], loglik[ok]
    gain = loglik.max() - loglik[0]
    if gain < 1e-9:
        return int(states[0])
    return int(states[np.argmax(loglik >= loglik[0] + fraction * gain)])


def count_holds(sequences, *, prominence=HOLD_PROMINENCE):
    """Number of held poses per repetition: prominent speed minima of the mean repetition.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group (at least 2
        frames each).
    prominence : float
        Minimum prominence of a speed minimum, as a share of the median speed (> 0).

    Returns
    -------
    holds : int
        Speed minima of the mean repetition (the shortest repetition's number of frames;
        speed by central differences, wrapping round) whose prominence is at least
        ``prominence`` times the median speed. 0 for a group that does not move.
    """
    if not prominence > 0:
        raise InputError(f"hold prominence {prominence} must be > 0")
    speed = phase_speed(sequences)
    if not np.median(speed) > 0:
        return 0
    return len(cyclic_peaks(-speed, prominence * np.median(speed)))


@functools.lru_cache(maxsize=1024)
def _pose_response(n_poses, n_frames, hold):
    """Power spectrum of a periodic cubic spline through one unit pose among ``n_poses``.

    Evaluated at ``n_frames`` phases through synthesis's timing: each interval rests a
    share ``hold``, half at either end, and moves by a smoothstep in between; ``hold``
    None passes through the poses at the pace of time.
    """
    knots = np.zeros(n_poses + 1)
    knots[0] = knots[-1] = 1.0
    spline = CubicSpline(np.arange(n_poses + 1), knots, bc_type="periodic")
    x = np.arange(n_frames) / n_frames * n_poses
    j = np.floor(x)
    u = x - j
    if hold is not None:
        u = np.clip((u - hold / 2) / (1.0 - hold), 0.0, 1.0)
        u = u * u * (3.0 - 2.0 * u)
    power = np.abs(np.fft.rfft(spline(j + u))) ** 2
    power.flags.writeable = False  # cached: shared by every caller
    return power


def variation_spectrum(sequences):
    """Power spectrum of the repetitions' deviations from their mean, over figure phase.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        At least two repetitions of one figure and group.

    Returns
    -------
    power : np.ndarray [shape=(N // 2 + 1,)]
        Mean over repetitions and features (each in units of its spread) of the squared
        Fourier magnitudes at ``0 .. N // 2`` cycles per repetition; ``N`` is the shortest
        repetition's number of frames, every repetition resampled to it
        (:func:`~dancebench.motion.repetitions.mean_repetition`).
    """
    if len(sequences) < 2:
        raise InputError(f"{len(sequences)} repetition has no variation; the variation "
                         "spectrum needs at least 2")
    n_frames = min(len(s) for s in sequences)
    X = np.stack([mean_repetition([s], n_frames) for s in sequences])
    dev = X - X.mean(axis=0)
    dev = dev / np.maximum(dev.std(axis=(0, 1)), 1e-12)
    return np.mean(np.abs(np.fft.rfft(dev, axis=1)) ** 2, axis=(0, 2))


def noise_floors(n_freqs):
    """Shapes of the capture noise's power over ``1 .. n_freqs`` cycles per repetition.

    A white floor, and first-order low-pass floors ``1 / (1 + (k / k_c)^2)`` (the power
    spectrum of a first-order autoregressive process, Box & Jenkins, *Time Series
    Analysis*, 1970, ch. 3) with corners ``k_c`` at :data:`FLOOR_STEP_OCTAVES` steps from
    1 to ``n_freqs``. A tracker that predicts each frame from the last (as the APF
    does) leaves errors that persist over frames, whose power falls with frequency.

    Parameters
    ----------
    n_freqs : int
        Frequencies of the spectrum (>= 1).

    Returns
    -------
    floors : np.ndarray [shape=(F, n_freqs)]
        The white floor first.
    """
    k = np.arange(1, n_freqs + 1, dtype=float)
    corners = 2.0 ** np.arange(0.0, np.log2(max(n_freqs, 1)) + 1e-9, FLOOR_STEP_OCTAVES)
    return np.vstack([np.ones_like(k)] + [1.0 / (1.0 + (k / c) ** 2) for c in corners])


def count_poses(sequences, *, states=STATE_RANGE, holds=HOLD_GRID):
    """Number of poses per repetition from how the repetitions vary (rule ``poses``).

    A dancer repeating a figure does not reach its poses exactly alike: each repetition
    misses each pose a little, and the motion between poses follows. If a repetition is a
    smooth path through ``K`` poses (synthesis's own model of a figure: one cubic spline
    through the poses, timed by holds and smoothstep moves), its deviation from the mean
    repetition is such a path through ``K`` independent pose deviations, whose power
    spectrum is that of the spline through one pose (:func:`_pose_response`; flat up to
    about ``K / 2`` cycles per repetition, falling steeply beyond), over the floor of the
    capture noise. The spectrum of the repetitions' deviations
    (:func:`variation_spectrum`) is fitted as ``A * response + F * floor`` with ``A, F >=
    0`` by least squares on the relative error, for every candidate count, hold share and
    noise floor (:func:`noise_floors`: white, or low-pass as a tracker's errors are), and
    the count of the best fit is returned. Unlike the speed minima of
    :func:`count_holds` this needs no stops: it counts the poses of motion that flows
    through them.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        At least two repetitions of one figure and group.
    states : sequence of int
        Candidate counts; those above the shortest repetition's frames over
        :data:`FRAMES_PER_POSE` are left out, the smallest candidate always stays.
    holds : sequence of float or None
        Timings the model is tried with: hold shares in ``[0, 1)``, None for flowing
        motion (see :data:`HOLD_GRID`).

    Returns
    -------
    n : int
        The candidate count whose model fits best.
    """
    power = variation_spectrum(sequences)
    n_frames = min(len(s) for s in sequences)
    observed = power[1:]
    if not observed.min() > 0:
        return int(min(states))
    candidates = [n for n in states if n <= n_frames // FRAMES_PER_POSE] or [int(min(states))]
    floors = noise_floors(len(observed)) / observed
    best, best_err = candidates[0], np.inf
    for n in candidates:
        for hold in holds:
            model = _pose_response(int(n), int(n_frames), hold)[1:] / observed
            for floor in floors:
                A = np.column_stack([model, floor])
                coef = np.maximum(np.linalg.lstsq(A, np.ones(len(observed)), rcond=None)[0], 0)
                err = float(np.sum((A @ coef - 1.0) ** 2))
                if err < best_err:
                    best, best_err = int(n), err
    return best


def select_states(reps, body, *, states=STATE_RANGE, rule=RULES[0],
                  fraction=SATURATION_FRACTION, prominence=HOLD_PROMINENCE, progress=None,
                  curves=True, **hmm_options):
    """Sweep and select the state count of every figure and group.

    Parameters
    ----------
    reps : dict
        ``figure -> (genre, [angles (T_i, n_dof), ...])``.
    body : dancebench.body.Body
    states : sequence of int
    rule : {"poses", "holds", "saturation"}
        ``poses``: :func:`count_poses` for a group resting less than
        :data:`STILL_SHARE` of each interval, else as ``holds``; ``holds``: the swept
        count nearest to :func:`count_holds` (of those that fit the repetitions);
        ``saturation``: :func:`saturation_point` of the curve.
    fraction : float
        See :func:`saturation_point`.
    prominence : float
        See :func:`count_holds`.
    progress : callable, optional
        Called with ``(figure, group)`` before each sweep.
    curves : bool
        Sweep the likelihood curves. ``False`` (rules ``poses`` and ``holds`` only)
        skips the sweep and returns no curves; the counts that fit are then those up to
        the shortest repetition's number of frames.
    **hmm_options
        Passed to :class:`~dancebench.motion.hmm.GroupHMM`.

    Returns
    -------
    chosen : dict
        ``(figure, group) -> int``.
    curves : dict
        ``(figure, group) -> np.ndarray [shape=(len(states),)]``; empty without the
        sweep.
    """
    if rule not in RULES:
        raise InputError(f"state rule {rule!r} is unknown; known: {', '.join(RULES)}")
    if not curves and rule == "saturation":
        raise InputError(f"state rule {rule!r} reads the likelihood curves; sweep them")
    chosen, swept = {}, {}
    for figure, (_, seqs) in reps.items():
        for group in GROUPS:
            if progress is not None:
                progress(figure, group)
            feats = [group_features(s, body, group) for s in seqs]
            if curves:
                curve = swept[figure, group] = sweep(feats, states=states, **hmm_options)
            else:
                shortest = min(len(f) for f in feats)
                curve = np.where(np.asarray(states) <= shortest, 0.0, np.nan)
            if rule == "saturation":
                chosen[figure, group] = saturation_point(states, curve, fraction=fraction)
            else:
                fitted = np.asarray(states)[np.isfinite(curve)]
                if not len(fitted):
                    raise InputError(f"figure {figure!r}, group {group!r}: repetitions of "
                                     f"{min(len(s) for s in seqs)} frames are shorter than "
                                     f"every swept state count {list(states)}")
                if rule == "poses" and hold_share(feats, prominence=prominence) < STILL_SHARE:
                    n = count_poses(feats, states=fitted)
                else:
                    n = count_holds(feats, prominence=prominence)
                chosen[figure, group] = int(fitted[np.argmin(np.abs(fitted - n))])
    return chosen, swept


def plot_sweeps(states, curves, chosen, path):
    """Plot every curve (the paper's Figure 4) with its selected count; writes ``path``.

    Parameters
    ----------
    states : sequence of int
    curves, chosen : dict
        From :func:`select_states`.
    path : path
        Image file (PNG or PDF).
    """
    import matplotlib  # heavy import (start-up time), loaded only when the sweep is plotted

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy import, as above

    figures = sorted({f for f, _ in curves})
    fig, axes = plt.subplots(1, len(figures), figsize=(5 * len(figures), 3.6), squeeze=False)
    for ax, name in zip(axes[0], figures, strict=True):
        for group in GROUPS:
            line, = ax.plot(states, curves[name, group], marker=".", label=group)
            n = chosen[name, group]
            ax.plot([n], [curves[name, group][list(states).index(n)]], "o", ms=9,
                    mfc="none", color=line.get_color())
        ax.set_title(f"{name} (circles: selected)")
        ax.set_xticks(list(states)[::2])
        ax.set_xlabel("number of states")
        ax.set_ylabel("average log-likelihood per frame")
        ax.legend()
        ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_write(path, fig.savefig)
    plt.close(fig)
