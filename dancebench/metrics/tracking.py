"""Tracking accuracy of captured body poses against the world's ground truth.

Metrics after HumanEva (Sigal, Balan & Black, IJCV 2010) and the joint-angle errors of
the motion-capture literature, in the mir_eval manner: pure functions of a reference
and an estimate that validate first, plus :func:`evaluate` returning an ordered mapping.

Reference and estimate come from different code on purpose. The reference marker
positions are the world's own, ``truth/markers3d.npy``: the marker sites of the MuJoCo
humanoid the world built from ``body.json`` and posed with the true angles
(``mj_kinematics``). The estimate's marker positions are the system's forward
kinematics (:meth:`dancebench.body.Body.marker_positions`, from the take's
``body.json`` as the system reads it) of the captured angles. A mistake in the system's
reading of ``body.json`` (an offset, a parent, a DoF axis) therefore shows up in the
marker error even when the tracker is perfect, as it would against real motion capture.
The angle errors compare the captured angles with ``truth/angles.npy`` directly.

Conventions: poses are DoF vectors (T, n_dof) in the DoF order of ``body.json``
(metres and radians); marker positions are (T, M, 3) in metres, markers in the order of
``body.json``; reported angles are in degrees and distances in millimetres.

- **Joint angle error** (:func:`joint_angle_errors`): per rotational joint and frame,
  the geodesic angle between the reference and estimated rotations,
  ``arccos((trace(R_ref^T R_est) - 1) / 2)``, computed in the round-off-stable form
  ``2 arcsin(||R_ref - R_est||_F / (2 sqrt 2))``, for exponential-map (ball and root)
  joints, and ``|theta_ref - theta_est|`` for hinges. A ball joint thus counts as one
  error, not three exp-map components (whose differences are not angles).
- **Group means** (:func:`group_angle_errors`): the mean joint-angle error over the joints
  of each DoF group (torso, upper, lower) and over all joints.
- **Root translation error** (:func:`root_translation_error`): Euclidean distance of
  the root positions per frame, mm.
- **MPJPE** (:func:`mpjpe`): HumanEva's ``D``, the mean over the markers of the Euclidean
  distance between reference and estimated marker positions per frame, mm; in
  :func:`evaluate` (``mpjpe_mm`` and its median, maximum and share over threshold) the
  reference is MuJoCo's ``markers3d`` and the estimate the system's FK of the captured
  angles (:func:`marker_errors`).
- **Share over threshold** (:func:`share_over`): fraction of frames whose MPJPE exceeds
  ``threshold_mm`` (50 mm by default): the frames where the track is *lost*.
- **Spins** (:func:`root_yaw_errors`, :func:`lost_runs`, :func:`turns`,
  :func:`recovery_times`): the root's heading is the direction of its forward (x) axis
  on the floor; the yaw error per frame is the wrapped heading difference (a 2 pi wrap
  is no error); the longest *lost run* is the longest run of consecutive frames over
  the threshold; a *turn* is a run of frames whose true heading rate exceeds
  :data:`TURN_RATE_DEG_S` and that turns the body by at least :data:`TURN_MIN_DEG`; the
  recovery time after a turn is the time from its end until the MPJPE is back at or
  under the threshold (0 when it already is; until the end of the take when never).

Degenerate input: empty sequences, shape mismatches (including a marker count that
differs from ``body.json``'s) and non-finite values raise
:class:`~dancebench.errors.InputError` (a tracker writes finite poses for every frame,
held frames included).

This module offers :func:`validate`, :func:`joint_angle_errors`,
:func:`group_angle_errors`, :func:`root_translation_error`, :func:`mpjpe`,
:func:`marker_errors`, :func:`share_over`, :func:`root_headings`,
:func:`root_yaw_errors`, :func:`lost_runs`, :func:`turns`, :func:`recovery_times` and
:func:`evaluate`.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from dancebench.body import GROUPS
from dancebench.errors import InputError
from dancebench.rotations import expmap_to_matrix

THRESHOLD_MM = 50.0
#: True heading rate (deg/s) above which the root is turning, and the least heading
#: change (deg) of a run of turning frames that makes it a turn (a quarter turn).
TURN_RATE_DEG_S = 90.0
TURN_MIN_DEG = 90.0


def validate(reference, estimated, *, n_dof=None):
    """Check that reference and estimated poses are comparable.

    Parameters
    ----------
    reference, estimated : np.ndarray [shape=(T, n_dof)]
    n_dof : int, optional
        Expected DoF count.

    Returns
    -------
    reference, estimated : np.ndarray
        As float arrays.
    """
    reference = np.asarray(reference, dtype=float)
    estimated = np.asarray(estimated, dtype=float)
    if reference.ndim != 2 or reference.shape[0] == 0:
        raise InputError(f"reference poses of shape {reference.shape}, expected (T, n_dof) "
                         "with T >= 1")
    if estimated.shape != reference.shape:
        raise InputError(f"estimated poses of shape {estimated.shape} do not match the "
                         f"reference {reference.shape} (capture of a different take, or a "
                         "partial capture?)")
    if n_dof is not None and reference.shape[1] != n_dof:
        raise InputError(f"poses have {reference.shape[1]} DoF, the body has {n_dof}")
    for name, a in (("reference", reference), ("estimated", estimated)):
        bad = ~np.isfinite(a)
        if np.any(bad):
            frame = int(np.argwhere(bad)[0, 0])
            raise InputError(f"{name} poses hold non-finite values (first at frame {frame})")
    return reference, estimated


def joint_angle_errors(reference, estimated, body):
    """Angle error of every rotational joint per frame, in degrees.

    Parameters
    ----------
    reference, estimated : np.ndarray [shape=(T, n_dof)]
    body : dancebench.body.Body

    Returns
    -------
    errors : OrderedDict of str to np.ndarray [shape=(T,)]
        Joint name to its error per frame (geodesic angle for exp-map joints, absolute
        difference for hinges).
    """
    reference, estimated = validate(reference, estimated, n_dof=body.n_dof)
    out = OrderedDict()
    for name, sl, role in body.rotation_blocks():
        if role == "expmap":
            Rr, Re = expmap_to_matrix(reference[:, sl]), expmap_to_matrix(estimated[:, sl])
            chord = np.linalg.norm(Rr - Re, axis=(-2, -1)) / (2.0 * np.sqrt(2.0))
            err = 2.0 * np.arcsin(np.clip(chord, 0.0, 1.0))
        else:
            err = np.abs(reference[:, sl.start] - estimated[:, sl.start])
        out[name] = np.degrees(err)
    return out


def group_angle_errors(reference, estimated, body):
    """Mean joint-angle error (degrees) over frames and the joints of each group.

    Returns
    -------
    means : OrderedDict
        ``all`` and one entry per group of :data:`dancebench.body.GROUPS` that has
        rotational joints.
    """
    errors = joint_angle_errors(reference, estimated, body)
    group_of = {}
    for name, sl, _ in body.rotation_blocks():
        group_of[name] = body.dofs[sl.start].group
    out = OrderedDict(all=float(np.mean([e.mean() for e in errors.values()])))
    for g in GROUPS:
        members = [e.mean() for n, e in errors.items() if group_of[n] == g]
        if members:
            out[g] = float(np.mean(members))
    return out


def root_translation_error(reference, estimated, body):
    """Distance between reference and estimated root positions per frame, mm, shape (T,)."""
    reference, estimated = validate(reference, estimated, n_dof=body.n_dof)
    idx = [i for i, d in enumerate(body.dofs) if d.role == "translation"]
    return 1000.0 * np.linalg.norm(reference[:, idx] - estimated[:, idx], axis=-1)


def mpjpe(reference_points, estimated_points):
    """Mean per-joint (marker) position error per frame (HumanEva's D), mm.

    Parameters
    ----------
    reference_points, estimated_points : np.ndarray [shape=(T, M, 3)]
        Metres.

    Returns
    -------
    error : np.ndarray [shape=(T,)]

    Examples
    --------
    >>> import numpy as np
    >>> reference = np.zeros((2, 1, 3))
    >>> estimated = np.array([[[0.003, 0.004, 0.0]], [[0.0, 0.0, 0.01]]])
    >>> mpjpe(reference, estimated)
    array([ 5., 10.])
    """
    ref = np.asarray(reference_points, dtype=float)
    est = np.asarray(estimated_points, dtype=float)
    if ref.ndim != 3 or ref.shape[-1] != 3 or ref.shape != est.shape or ref.shape[0] == 0:
        raise InputError(f"marker positions of shapes {ref.shape} and {est.shape}, expected "
                         "two equal (T, M, 3) arrays with T >= 1")
    return 1000.0 * np.linalg.norm(ref - est, axis=-1).mean(axis=-1)


def marker_errors(reference_markers, estimated, body):
    """MPJPE per frame of estimated poses against the world's marker positions, mm.

    Parameters
    ----------
    reference_markers : np.ndarray [shape=(T, M, 3)]
        The world's marker centres (``truth/markers3d.npy``), metres, markers in the
        order of ``body.json``.
    estimated : np.ndarray [shape=(T, n_dof)]
        Estimated poses; their markers are placed by the system's forward kinematics.
    body : dancebench.body.Body
        The body of the take as the system reads it (``body.json``).

    Returns
    -------
    error : np.ndarray [shape=(T,)]
    """
    ref = np.asarray(reference_markers, dtype=float)
    estimated = np.asarray(estimated, dtype=float)
    n_markers = len(body.markers)
    if ref.ndim != 3 or ref.shape[1:] != (n_markers, 3):
        raise InputError(f"reference markers of shape {ref.shape}, expected (T, {n_markers}, 3) "
                         f"for the {n_markers} markers of body.json (truth of another body?)")
    if estimated.ndim != 2 or len(estimated) != len(ref):
        raise InputError(f"estimated poses of shape {estimated.shape} for {len(ref)} frames of "
                         "reference markers (capture of a different take, or a partial capture?)")
    if not np.all(np.isfinite(ref)):
        frame = int(np.argwhere(~np.isfinite(ref))[0, 0])
        raise InputError(f"reference markers hold non-finite values (first at frame {frame})")
    return mpjpe(ref, body.marker_positions(estimated))


def share_over(errors_mm, *, threshold_mm=THRESHOLD_MM):
    """Fraction of frames whose error exceeds ``threshold_mm``."""
    errors_mm = np.asarray(errors_mm, dtype=float)
    if errors_mm.size == 0:
        raise InputError("no frames to score")
    return float(np.mean(errors_mm > threshold_mm))


def root_headings(angles, body):
    """Heading of the root per frame: its forward (x) axis on the floor, unwrapped, rad.

    Parameters
    ----------
    angles : np.ndarray [shape=(T, n_dof)]
    body : dancebench.body.Body

    Returns
    -------
    heading : np.ndarray [shape=(T,)]
        ``atan2(R[1, 0], R[0, 0])`` of the root rotation, unwrapped over frames.
    """
    R = expmap_to_matrix(np.asarray(angles, dtype=float)[:, body.root_rotation])
    return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))


def root_yaw_errors(reference, estimated, body):
    """Heading error of the root per frame, degrees in ``[0, 180]`` (wrapped)."""
    reference, estimated = validate(reference, estimated, n_dof=body.n_dof)
    d = root_headings(estimated, body) - root_headings(reference, body)
    return np.degrees(np.abs(np.angle(np.exp(1j * d))))


def _runs(mask):
    """``(start, stop)`` of every run of True in a boolean sequence."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask, dtype=int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def lost_runs(errors_mm, *, threshold_mm=THRESHOLD_MM):
    """``(start, stop)`` frames of every run of frames whose error exceeds the threshold."""
    errors_mm = np.asarray(errors_mm, dtype=float)
    if errors_mm.size == 0:
        raise InputError("no frames to score")
    return [(int(a), int(b)) for a, b in _runs(errors_mm > threshold_mm)]


def turns(reference, body, fps, *, rate_deg_s=TURN_RATE_DEG_S, min_deg=TURN_MIN_DEG):
    """The turns of the true motion: ``(start, stop)`` frames (module docstring).

    Parameters
    ----------
    reference : np.ndarray [shape=(T, n_dof)]
    body : dancebench.body.Body
    fps : float
    rate_deg_s, min_deg : float

    Returns
    -------
    turns : list of tuple of int
    """
    if not fps > 0:
        raise InputError(f"frame rate {fps!r}, expected a positive number of frames/s")
    heading = np.degrees(root_headings(reference, body))
    if len(heading) < 2:
        return []
    rate = np.gradient(heading) * fps
    out = []
    for sign in (1.0, -1.0):
        for a, b in _runs(sign * rate > rate_deg_s):
            if abs(heading[b - 1] - heading[a]) >= min_deg:
                out.append((int(a), int(b)))
    return sorted(out)


def recovery_times(errors_mm, spans, fps, *, threshold_mm=THRESHOLD_MM):
    """Seconds from the end of each turn until the error is at or under the threshold.

    Parameters
    ----------
    errors_mm : np.ndarray [shape=(T,)]
    spans : list of tuple of int
        ``(start, stop)`` frames of the turns (:func:`turns`).
    fps : float

    Returns
    -------
    seconds : np.ndarray [shape=(len(spans),)]
        0 when the track is not lost at the turn's end; up to the take's end when it
        never recovers.
    """
    errors_mm = np.asarray(errors_mm, dtype=float)
    out = []
    for _, stop in spans:
        t = min(stop, len(errors_mm) - 1)
        ok = np.flatnonzero(errors_mm[t:] <= threshold_mm)
        out.append((ok[0] if ok.size else len(errors_mm) - t) / fps)
    return np.array(out, dtype=float)


def spin_scores(reference, estimated, body, errors_mm, fps, *, threshold_mm=THRESHOLD_MM):
    """The spin-aware scores of :func:`evaluate` (see there)."""
    yaw = root_yaw_errors(reference, estimated, body)
    lost = lost_runs(errors_mm, threshold_mm=threshold_mm)
    scores = OrderedDict(root_yaw_error_deg=float(yaw.mean()),
                         root_yaw_error_max_deg=float(yaw.max()))
    scores["lost_run_max_s"] = max((b - a for a, b in lost), default=0) / fps
    spans = turns(reference, body, fps)
    scores["n_turns"] = len(spans)
    rec = recovery_times(errors_mm, spans, fps, threshold_mm=threshold_mm)
    scores["turn_recovery_max_s"] = float(rec.max()) if rec.size else float("nan")
    return scores


def evaluate(reference, estimated, body, *, reference_markers, threshold_mm=THRESHOLD_MM,
             fps=None):
    """All tracking metrics of an estimated pose sequence.

    Parameters
    ----------
    reference, estimated : np.ndarray [shape=(T, n_dof)]
        True (``truth/angles.npy``) and estimated poses.
    body : dancebench.body.Body
        The take's body as the system reads it.
    reference_markers : np.ndarray [shape=(T, M, 3)]
        The world's marker centres (``truth/markers3d.npy``), the reference of the
        marker errors.
    threshold_mm : float
    fps : float, optional
        Frame rate; given, the spin scores are added.

    Returns
    -------
    scores : OrderedDict
        ``n_frames``, ``mpjpe_mm`` (mean over frames of :func:`marker_errors`),
        ``mpjpe_median_mm``, ``mpjpe_max_mm``,
        ``frames_over_{threshold}mm`` (share), ``root_translation_mm``, ``angle_error_deg``
        and ``angle_error_deg_{group}``; with ``fps`` then ``root_yaw_error_deg`` and
        ``root_yaw_error_max_deg`` (:func:`root_yaw_errors`), ``lost_run_max_s`` (the
        longest lost run), ``n_turns`` and ``turn_recovery_max_s`` (the longest
        :func:`recovery_times`, NaN without turns); then ``angle_error_deg/{joint}``
        per joint.
    """
    reference, estimated = validate(reference, estimated, n_dof=body.n_dof)
    d = marker_errors(reference_markers, estimated, body)
    scores = OrderedDict()
    scores["n_frames"] = int(len(d))
    scores["mpjpe_mm"] = float(d.mean())
    scores["mpjpe_median_mm"] = float(np.median(d))
    scores["mpjpe_max_mm"] = float(d.max())
    scores[f"frames_over_{threshold_mm:g}mm"] = share_over(d, threshold_mm=threshold_mm)
    scores["root_translation_mm"] = float(root_translation_error(reference, estimated,
                                                                 body).mean())
    for g, v in group_angle_errors(reference, estimated, body).items():
        scores["angle_error_deg" if g == "all" else f"angle_error_deg_{g}"] = v
    if fps is not None:
        scores.update(spin_scores(reference, estimated, body, d, fps,
                                  threshold_mm=threshold_mm))
    for name, e in joint_angle_errors(reference, estimated, body).items():
        scores[f"angle_error_deg/{name}"] = float(e.mean())
    return scores
