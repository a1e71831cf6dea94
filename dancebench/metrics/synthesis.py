"""Scores of a synthesised dance against the music track's truth.

Conventions: times in seconds (offsets reported in milliseconds), angles in radians
(errors reported in degrees), a timeline is a sequence of rows with ``start_s``,
``end_s``, ``figure``, ``genre`` and ``bpm`` (``timeline.csv``; figure ``"idle"`` means
the avatar holds still). The functions are pure and validate their input.

- :func:`figure_accuracy` -- share of windows (centres every ``hop_s``) whose danced
  figure belongs to the true genre; where the true genre has no trained figure the
  right answer is to idle. Windows outside the timeline are not scored.
- :func:`boundary_offsets_ms` -- distance of every figure start to the nearest true beat.
- beat alignment: :mod:`dancebench.metrics.beat_alignment` (scored by :func:`evaluate`).
- :func:`tempo_following` -- per figure, the synthesised beat period (``60 / bpm``) over
  the true beat period at the figure's middle (interpolated from the true beats), and
  the share of the true beats' span covered by figures whose ratio is within
  ``tolerance`` of 1.
- :func:`dtw_rms_deg` and :func:`figure_reproduction` -- the paper's Figure 5 as a
  number: RMS angle error (degrees) along the DTW path (``librosa.sequence.dtw``,
  Euclidean cost) between a figure's state-mean trajectory and realisations, beside
  the same error between pairs of realisations (their natural spread).
  :func:`figure_fidelity` applies it to a trained figure and the labelled repetitions of
  a held-out take, comparing the rotations only: the torso's start-relative rotation
  (:func:`~dancebench.motion.features.torso_features`) and the arm and leg angles.
- :func:`evaluate` -- all timeline and beat scores as an ordered mapping.
- :func:`reproduction_table` -- the paper's numbers (:data:`PAPER`), the generator's
  truth and the trained model side by side.
"""

from __future__ import annotations

from collections import OrderedDict
from itertools import combinations

import numpy as np

from dancebench.errors import InputError
from dancebench.metrics.beat_alignment import beat_align, beat_align_aist, check_times
from dancebench.motion.features import group_features
from dancebench.motion.kinematics import motion_beats
from dancebench.motion.schedule import IDLE, UNKNOWN
from dancebench.motion.synthesis import figure_trajectory

#: Ofli et al. 2008: states per group (Figure 4), beats per figure and mean tempo (BPM).
PAPER = {"salsa": {"lower": 13, "upper": 12, "torso": 14, "beats": 8, "bpm": 185.0},
         "belly": {"lower": 6, "upper": 8, "torso": 5, "beats": 3, "bpm": 134.0}}


def _check_timeline(timeline):
    if not timeline:
        raise InputError("the timeline is empty; did synthesis run on a silent track?")
    for e in timeline:
        if not e.end_s > e.start_s:
            raise InputError(f"timeline row {e} ends before it starts")
    return sorted(timeline, key=lambda e: e.start_s)


def figure_accuracy(reference_genres, timeline, *, known_genres, hop_s=0.5):
    """Share of windows that dance a figure of the true genre (or idle when unknown).

    Parameters
    ----------
    reference_genres : list of tuple
        True ``(start_s, end_s, genre)`` intervals.
    timeline : sequence of Entry
    known_genres : collection of str
        Genres with trained figures.
    hop_s : float
        Spacing of the window centres.

    Returns
    -------
    accuracy : float
        In ``[0, 1]``; NaN if no window centre lies in both the truth and the timeline.

    Examples
    --------
    Salsa danced to salsa, then an idle hold to music of no trained genre:

    >>> from dancebench.motion.schedule import IDLE, Entry
    >>> timeline = [Entry(0.0, 2.0, "salsa_basic", "salsa", 120.0),
    ...             Entry(2.0, 4.0, IDLE, "unknown", 120.0)]
    >>> figure_accuracy([(0.0, 2.0, "salsa"), (2.0, 4.0, "rock")], timeline,
    ...                 known_genres={"salsa"})
    1.0
    """
    timeline = _check_timeline(timeline)
    if not hop_s > 0:
        raise InputError(f"hop_s={hop_s} must be positive")
    starts = np.array([e.start_s for e in timeline])
    right = total = 0
    for start, end, genre in reference_genres:
        expected = genre if genre in known_genres else UNKNOWN
        for t in np.arange(start + hop_s / 2, end, hop_s):
            i = int(np.searchsorted(starts, t, side="right")) - 1
            if i < 0 or t >= timeline[i].end_s:
                continue
            e = timeline[i]
            danced = UNKNOWN if e.figure == IDLE else e.genre
            right += danced == expected
            total += 1
    return right / total if total else float("nan")


def boundary_offsets_ms(boundaries_s, reference_beats):
    """Absolute offset (ms) of every boundary to its nearest true beat, shape ``(K,)``.

    Examples
    --------
    >>> boundary_offsets_ms([1.02, 2.0], [0.5, 1.0, 1.5, 2.0]).round(6)
    array([20.,  0.])
    """
    beats = check_times(reference_beats, "reference beats")
    if len(beats) == 0:
        raise InputError("no reference beats to align figure boundaries with")
    b = check_times(boundaries_s, "figure boundaries")
    return 1000.0 * np.min(np.abs(b[:, None] - beats[None, :]), axis=1)


def tempo_following(reference_beats, timeline, *, tolerance=0.05):
    """How well figure periods follow the true beat period.

    Parameters
    ----------
    reference_beats : np.ndarray [shape=(B,)]
        True beat times (s).
    timeline : sequence of Entry
    tolerance : float
        Accepted relative deviation of the period ratio from 1.

    Returns
    -------
    ratios : np.ndarray [shape=(K,)]
        Synthesised over true beat period for each danced (non-idle) figure.
    covered : float
        Share of ``[first, last]`` true beat covered by figures within tolerance.

    Examples
    --------
    A figure at 120 BPM on beats 0.5 s apart follows the tempo for the 2 s it dances of
    the 4 s of beats:

    >>> import numpy as np
    >>> from dancebench.motion.schedule import Entry
    >>> timeline = [Entry(0.0, 2.0, "salsa_basic", "salsa", 120.0)]
    >>> ratios, covered = tempo_following(np.arange(0.0, 4.01, 0.5), timeline)
    >>> ratios, float(covered)
    (array([1.]), 0.5)
    """
    beats = check_times(reference_beats, "reference beats")
    if len(beats) < 2:
        raise InputError("need at least 2 reference beats to measure tempo following")
    mids, periods = (beats[1:] + beats[:-1]) / 2, np.diff(beats)
    ratios, good = [], 0.0
    for e in _check_timeline(timeline):
        if e.figure == IDLE or not e.bpm > 0:
            continue
        r = (60.0 / e.bpm) / np.interp((e.start_s + e.end_s) / 2, mids, periods)
        ratios.append(r)
        if abs(r - 1) <= tolerance:
            good += max(0.0, min(e.end_s, beats[-1]) - max(e.start_s, beats[0]))
    return np.array(ratios), good / (beats[-1] - beats[0])


def dtw_rms_deg(reference, estimate):
    """RMS angle difference (degrees) along the DTW alignment of two trajectories.

    Parameters
    ----------
    reference : np.ndarray [shape=(T1, D)]
    estimate : np.ndarray [shape=(T2, D)]
        Angles in radians.

    Returns
    -------
    rms : float
    """
    import librosa  # heavy import (start-up time), loaded only when DTW is scored

    a, b = np.asarray(reference, dtype=float), np.asarray(estimate, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or not len(a) or not len(b):
        raise InputError(f"trajectories of shapes {a.shape} and {b.shape} are not (T, D) "
                         "with the same D")
    _, path = librosa.sequence.dtw(X=a.T, Y=b.T, metric="euclidean")
    diff = a[path[:, 0]] - b[path[:, 1]]
    return float(np.degrees(np.sqrt(np.mean(diff ** 2))))


def figure_reproduction(model_trajectory, realisations):
    """The model's DTW RMS error to each realisation beside the realisations' spread.

    Parameters
    ----------
    model_trajectory : np.ndarray [shape=(T, D)]
        State-mean trajectory of one figure (radians).
    realisations : list of np.ndarray [shape=(T_i, D)]
        Held-out repetitions (radians), at least two.

    Returns
    -------
    scores : OrderedDict
        ``model_rms_deg`` (mean over realisations) and ``spread_rms_deg`` (mean over pairs).
    """
    if len(realisations) < 2:
        raise InputError(f"{len(realisations)} realisation(s): the spread needs at least 2")
    model = np.mean([dtw_rms_deg(model_trajectory, r) for r in realisations])
    spread = np.mean([dtw_rms_deg(a, b) for a, b in combinations(realisations, 2)])
    return OrderedDict(model_rms_deg=float(model), spread_rms_deg=float(spread))


def _rotations(angles, body):
    return np.hstack([group_features(angles, body, "torso")[:, 3:],
                      angles[:, body.group_indices("upper")],
                      angles[:, body.group_indices("lower")]])


def figure_fidelity(fig, body, angles, segments, *, fps=30.0, max_realisations=8):
    """:func:`figure_reproduction` of a trained figure against a held-out take.

    Parameters
    ----------
    fig : FigureModel
    body : dancebench.body.Body
    angles : np.ndarray [shape=(T, n_dof)]
        Angles of the held-out take (truth or captured).
    segments : list of tuple
        ``(figure, genre, start_frame, end_frame)``; rows of ``fig.name`` are used.
    fps : float
    max_realisations : int
        Use at most this many repetitions (the spread costs one DTW per pair).

    Returns
    -------
    scores : OrderedDict
        ``model_rms_deg`` and ``spread_rms_deg``.
    """
    reps = [angles[a:b] for name, _, a, b in segments if name == fig.name][:max_realisations]
    if not reps:
        raise InputError(f"no repetition of figure {fig.name!r} among the segments")
    bpm = 60.0 * fps * fig.beats / np.mean([len(r) for r in reps])
    model = figure_trajectory(fig, body, fps=fps, bpm=bpm)
    return figure_reproduction(_rotations(model, body), [_rotations(r, body) for r in reps])


def evaluate(truth, timeline, *, known_genres, positions=None, fps=30.0, hop_s=0.5,
             tolerance=0.05):
    """All timeline and beat scores of one synthesised track.

    Parameters
    ----------
    truth : dict
        From :func:`dancebench.metrics.truth.load_truth`: ``beats`` (B, 2), ``genres``.
    timeline : sequence of Entry
    known_genres : collection of str
    positions : np.ndarray [shape=(T, J, 3)], optional
        Joint positions of the synthesised motion, for the Beat Align Scores
        (``beat_align_*`` of :func:`beat_align` and ``beat_align_aist``).
    fps : float
    hop_s, tolerance : float
        See :func:`figure_accuracy` and :func:`tempo_following`.

    Returns
    -------
    scores : OrderedDict
    """
    beats = np.asarray(truth["beats"], dtype=float)[:, 0]
    timeline = _check_timeline(timeline)
    starts = [e.start_s for e in timeline if e.figure != IDLE]
    out = OrderedDict()
    out["figure_accuracy"] = figure_accuracy(truth["genres"], timeline,
                                             known_genres=known_genres, hop_s=hop_s)
    if starts:
        off = boundary_offsets_ms(starts, beats)
        out["boundary_offset_median_ms"] = float(np.median(off))
        out["boundary_offset_p95_ms"] = float(np.percentile(off, 95))
        ratios, covered = tempo_following(beats, timeline, tolerance=tolerance)
        out["tempo_ratio_median"] = float(np.median(ratios))
        out["tempo_following_share"] = float(covered)
    if positions is not None:
        for k, v in beat_align(beats, motion_beats(positions, fps)).items():
            out[f"beat_align_{k}"] = v
        out["beat_align_aist"] = beat_align_aist(beats, positions, fps=fps)
    return out


def reproduction_table(model_summary, keyposes, true_bpm=None):
    """Rows comparing the paper, the generator's truth and the trained model.

    Parameters
    ----------
    model_summary : dict
        ``model.json`` of a trained model (``figures`` with ``genre``, ``beats``, ``bpm``,
        ``states``).
    keyposes : dict
        ``figure -> {"beats", "torso", "upper", "lower"}`` from ``truth/keyposes.json``
        of the training takes.
    true_bpm : dict, optional
        ``figure -> bpm`` the generator used.

    Returns
    -------
    rows : list of OrderedDict
        One per figure and quantity: ``figure``, ``quantity``, ``paper``, ``truth``,
        ``model`` and ``ok`` (states within 2 of the truth, beats exact, tempo within 2 %).
    """
    rows = []
    for name, fig in model_summary["figures"].items():
        paper = PAPER.get(fig["genre"], {})
        truth = keyposes.get(name, {})
        for q in ("lower", "upper", "torso", "beats", "bpm"):
            model = fig["states"][q] if q in fig["states"] else fig[q]
            ref = truth.get(q) if q != "bpm" else (true_bpm or {}).get(name)
            if ref is None:
                ok = None
            elif q == "bpm":
                ok = abs(model / ref - 1) <= 0.02
            elif q == "beats":
                ok = model == ref
            else:
                ok = abs(model - ref) <= 2
            rows.append(OrderedDict(figure=name, quantity=q if q in ("beats", "bpm")
                                    else f"{q} states", paper=paper.get(q), truth=ref,
                                    model=model, ok=ok))
    return rows
