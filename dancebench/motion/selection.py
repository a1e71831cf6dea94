"""Number of HMM states by likelihood saturation (Ofli et al., ICASSP 2008, Figure 4).

For each figure and body group, a :class:`~dancebench.motion.figures.GroupHMM` is trained
with every state count in ``2 .. 19`` on the labelled repetitions, and its average
log-likelihood per frame on those repetitions is recorded. The curve rises and flattens;
the paper reads the number of states off the point where it saturates.

Saturation rule (this project's choice, documented so it can be compared): with ``L(n)``
the curve and ``G = max L - L(n_min)`` the total gain of the sweep, the selected count
is the smallest ``n`` with ``L(n) >= L(n_min) + SATURATION_FRACTION * G``, i.e. the
first state count that achieves ``SATURATION_FRACTION`` of the attainable gain. A flat
curve (``G`` below ``1e-9``) selects ``n_min``.

Why this rule (measured on captured-like angles: truth + N(0, 0.03) of salsa and belly
training takes, dancers holding their key poses for half of every key interval; hits =
selected count within 2 of the figure's key-pose count, out of 12 HMMs: 2 seeds x 6,
for 30 s and for 300 s takes):

=============================================== ===== ======
rule                                            30 s  300 s
=============================================== ===== ======
saturation, fraction 0.8 (this module)          6     2
saturation, fraction 0.6 / 0.7                  4 / 2 6 / 2
two-line knee fit ("L-method", Salvador & Chan) 6     6
BIC (full covariance + self-transition / state) 5     0
within 0.4 .. 1.0 nats/frame of the best        6-7   5-6
=============================================== ===== ======

No rule reaches the key-pose counts everywhere. The 0.8 saturation finds salsa on 30 s
takes (12/11/13 for lower/upper/torso, truth 13/12/14) but not on 300 s ones (10/9/12)
and over-counts belly (13-14/13/10, truth 6/8/5). The knee fit finds belly at both
lengths (7-8/8/6) but puts salsa at about 7: many of salsa's neighbouring key poses
differ by less than the noise. BIC's penalty grows slower than the data, so on long
takes it picks the largest count. The saturation rule is kept: it is the paper's
reading of its Figure 4 and the best at the bench's default length.

This module offers :func:`sweep` (one curve), :func:`saturation_point` (the rule),
:func:`select_states` (all figures and groups) and :func:`plot_sweeps` (the six curves).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from dancebench.body import GROUPS
from dancebench.errors import InputError
from dancebench.files import atomic_write
from dancebench.motion.figures import GroupHMM, group_features

#: State counts swept, as in the paper's Figure 4.
STATE_RANGE = tuple(range(2, 20))
#: Share of the sweep's total likelihood gain the selected count must reach.
SATURATION_FRACTION = 0.8
#: A speed minimum of the mean repetition is a held pose when it lies at least this share
#: of the median speed below the lower of its two neighbouring maxima (its prominence).
HOLD_PROMINENCE = 0.5
#: The state rules :func:`select_states` offers (see the module docstring); the first is
#: the default.
RULES = ("holds", "saturation")


def sweep(sequences, *, states=STATE_RANGE, **hmm_options):
    """Average log-likelihood per frame of HMMs with each number of states.

    Parameters
    ----------
    sequences : list of np.ndarray [shape=(T_i, D)]
        Observation sequences of the repetitions of one figure and group.
    states : sequence of int
        State counts to try; counts above the shortest repetition are skipped (NaN).
    **hmm_options
        Passed to :class:`~dancebench.motion.figures.GroupHMM`.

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
    n_frames = min(len(s) for s in sequences)
    if n_frames < 2:
        raise InputError(f"a repetition of {n_frames} frame cannot show a held pose; "
                         "are the segments empty?")
    mean = mean_repetition(sequences, n_frames)
    # Central differences: half the noise of forward ones at the same time resolution.
    speed = np.linalg.norm(np.roll(mean, -1, axis=0) - np.roll(mean, 1, axis=0), axis=1) / 2
    if not np.median(speed) > 0:
        return 0
    # Three periods side by side so minima near the seam get their full prominence.
    minima, _ = find_peaks(-np.tile(speed, 3), prominence=prominence * np.median(speed))
    return int(np.count_nonzero((minima >= n_frames) & (minima < 2 * n_frames)))


def select_states(reps, body, *, states=STATE_RANGE, rule=RULES[0],
                  fraction=SATURATION_FRACTION, prominence=HOLD_PROMINENCE, progress=None,
                  **hmm_options):
    """Sweep and select the state count of every figure and group.

    Parameters
    ----------
    reps : dict
        ``figure -> (genre, [angles (T_i, n_dof), ...])``.
    body : dancebench.body.Body
    states : sequence of int
    rule : {"holds", "saturation"}
        ``holds``: the swept count nearest to :func:`count_holds` (of those that fit
        the repetitions); ``saturation``: :func:`saturation_point` of the curve.
    fraction : float
        See :func:`saturation_point`.
    prominence : float
        See :func:`count_holds`.
    progress : callable, optional
        Called with ``(figure, group)`` before each sweep.
    **hmm_options
        Passed to :class:`~dancebench.motion.figures.GroupHMM`.

    Returns
    -------
    chosen : dict
        ``(figure, group) -> int``.
    curves : dict
        ``(figure, group) -> np.ndarray [shape=(len(states),)]``.
    """
    if rule not in RULES:
        raise InputError(f"state rule {rule!r} is unknown; known: {', '.join(RULES)}")
    chosen, curves = {}, {}
    for figure, (_, seqs) in reps.items():
        for group in GROUPS:
            if progress is not None:
                progress(figure, group)
            feats = [group_features(s, body, group) for s in seqs]
            curve = curves[figure, group] = sweep(feats, states=states, **hmm_options)
            if rule == "saturation":
                chosen[figure, group] = saturation_point(states, curve, fraction=fraction)
            else:
                fitted = np.asarray(states)[np.isfinite(curve)]
                if not len(fitted):
                    raise InputError(f"figure {figure!r}, group {group!r}: repetitions of "
                                     f"{min(len(s) for s in seqs)} frames are shorter than "
                                     f"every swept state count {list(states)}")
                n = count_holds(feats, prominence=prominence)
                chosen[figure, group] = int(fitted[np.argmin(np.abs(fitted - n))])
    return chosen, curves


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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
