"""Scores of the capture stage: marker detection and tracking of every (take, tracker)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dancebench.bench import plots
from dancebench.bench.report import Section, Table
from dancebench.bench.scoring.plugins import plugin_error_table, plugin_outcomes
from dancebench.body import Body
from dancebench.capture.markers import MarkerDetections
from dancebench.errors import InputError
from dancebench.metrics import detection, tracking
from dancebench.metrics.truth import load_truth

DETECTION_METRICS = ("recall", "precision", "px_error_median")
TRACKING_COLUMNS = ("mpjpe_mm", "mpjpe_max_mm", "frames_over_50mm", "lost_run_max_s",
                    "root_translation_mm", "angle_error_deg", "angle_error_deg_torso",
                    "angle_error_deg_upper", "angle_error_deg_lower", "root_yaw_error_deg",
                    "n_turns", "turn_recovery_max_s")


def _group_error_series(reference, estimated, body):
    """Mean joint-angle error per frame of each group, degrees."""
    errors = tracking.joint_angle_errors(reference, estimated, body)
    group_of = {name: body.dofs[sl.start].group for name, sl, _ in body.rotation_blocks()}
    out = {}
    for g in ("torso", "upper", "lower"):
        members = [e for n, e in errors.items() if group_of[n] == g]
        if members:
            out[g] = np.mean(members, axis=0)
    return out


def detection_scores(take, capture):
    """Marker detection scores of one capture against the take's true projections.

    Parameters
    ----------
    take : path-like
        The take directory (its ``take.json`` camera order and ``truth/markers2d.npz``).
    capture : path-like
        What ``dancebench capture`` wrote (its ``markers2d.npz``).

    Returns
    -------
    scores : OrderedDict
        :func:`dancebench.metrics.detection.evaluate` of the detections, the true
        projections taken in the detections' camera order.
    """
    truth = load_truth(take)
    found = MarkerDetections.load(Path(capture) / "markers2d.npz")
    names = json.loads((Path(take) / "take.json").read_text())["cameras"]
    unknown = [c for c in found.cameras if c not in names]
    if unknown:
        raise InputError(f"{Path(capture) / 'markers2d.npz'}: cameras {unknown} are not "
                         f"cameras of {take} ({names})")
    idx = [names.index(c) for c in found.cameras]
    return detection.evaluate(truth["uv"][idx], truth["visible"][idx], found.uv, found.colour)


def score_tracking(takes, captures, out, *, plugins=None):
    """Tracking accuracy and speed of every (take, tracker), and marker detection per take.

    Parameters
    ----------
    takes : dict of str to Path
    captures : dict of (str, str) to Path
    out : Path
        Report directory (figures are written there).
    plugins : dict, optional
        The world's plugin entries (``{name: (stage, entry)}``); each tracker plugin's
        captures are scored beside ours and its failures listed.
    """
    metrics, speed, rows, figures, detection_rows = {}, {}, [], [], []
    outcomes = plugin_outcomes(plugins, "tracker")
    captures = dict(captures) | {(s, name): entry / s for name, (entry, done) in outcomes.items()
                                 for s, o in done.items() if o["ok"]}
    for (scenario, tracker), cap in captures.items():
        take = Path(takes[scenario])
        body = Body.load(take / "body.json")
        truth = load_truth(take)
        estimated = np.load(cap / "angles.npy")
        info = json.loads((cap / "capture.json").read_text())
        fps = float(json.loads((take / "take.json").read_text())["fps"])
        scores = tracking.evaluate(truth["angles"], estimated, body,
                                   reference_markers=truth["markers3d"], fps=fps)
        scores["frames_held"] = len(info.get("held_frames", []))
        prefix = f"tracking.{scenario}.{tracker}"
        for k, v in scores.items():
            if "/" not in k:
                metrics[f"{prefix}.{k}"] = float(v)
        fps = float(info["timing"]["track_fps_cpu"])
        speed[f"{prefix}.fps_cpu"] = fps
        rows.append([scenario, tracker, *(float(scores[c]) for c in TRACKING_COLUMNS), fps,
                     scores["frames_held"]])
        if f"detection.{scenario}.recall" not in metrics and (cap / "markers2d.npz").exists():
            found = detection_scores(take, cap)
            for k in DETECTION_METRICS:
                metrics[f"detection.{scenario}.{k}"] = float(found[k])
            detection_rows.append([scenario, found["recall"], found["precision"],
                                   found["px_error_median"], found["px_error_p95"],
                                   found["n_visible"], found["n_ignored"]])
        if tracker == "apf" and scenario.endswith("-test"):
            d = tracking.marker_errors(truth["markers3d"], estimated, body)
            series = _group_error_series(truth["angles"], estimated, body)
            series["root yaw"] = tracking.root_yaw_errors(truth["angles"], estimated, body)
            figures.append(plots.tracking_error(
                out / f"tracking_{scenario}.png", fps=fps,
                group_error_deg=series,
                mpjpe_mm=d, title=f"{scenario}: APF tracking error (MPJPE against MuJoCo)").name)
    header = ["take", "tracker", "MPJPE (mm)", "max (mm)", "share > 50 mm (lost)",
              "longest lost (s)", "root (mm)", "angle (deg)", "torso (deg)", "upper (deg)",
              "lower (deg)", "root yaw (deg)", "turns", "recovery after a turn (s)",
              "frames/s (CPU)", "held"]
    detection_header = ["take", "recall", "precision", "pixel error median", "p95",
                        "visible markers", "ignored detections"]
    text = ("Marker-based capture from the videos alone: annealed particle filter (APF) "
            "and the triangulation + inverse-kinematics baseline, beside every tracker "
            "plugin on the test takes (aniposelib: its triangulation of our detections, "
            "then our IK; frames/s for a plugin is the CPU time of its whole process). "
            "MPJPE over the 15 markers (HumanEva D) of the system's forward kinematics of "
            "the estimate against the world's own marker positions (MuJoCo, "
            "truth/markers3d.npy); joint angles by geodesic angle for ball joints; the root "
            "yaw error is the wrapped heading difference; a turn is a run of frames whose "
            f"true heading turns faster than {tracking.TURN_RATE_DEG_S:g} deg/s and by at "
            f"least {tracking.TURN_MIN_DEG:g} deg, and the recovery is the longest time from "
            "a turn's end until the MPJPE is back under 50 mm (NaN without turns); tracking "
            "speed is CPU time of the tracker, detection excluded. Marker detection against "
            "the world's projections (truth/markers2d.npz): a detection finds a visible "
            f"marker of its colour within {detection.TOLERANCE_PX:g} px; detections of "
            "occluded markers are ignored.")
    tables = [Table(header, rows, "tracking"),
              Table(detection_header, detection_rows, "marker detection")]
    errors = plugin_error_table(outcomes)
    tables += [errors] if errors is not None else []
    return metrics, speed, Section("Tracking", text, tables, figures)
