"""Score every stage of a bench run against the world's truth, for the report.

Each ``score_*`` function reads stage outputs and truth and returns three things: the
flat metrics it adds (dotted names, see :mod:`dancebench.bench.pipeline`), which depend
only on the seed and the settings; the speed figures (frames/s, times real time), which
depend on the machine and so are kept out of ``metrics.json``; and a report
:class:`~dancebench.bench.report.Section` whose figures it has written into the report
directory. The scores themselves come from :mod:`dancebench.metrics`; this module only
gathers, names and tabulates them.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from dancebench.bench import plots
from dancebench.bench.report import Section, Table
from dancebench.body import Body
from dancebench.errors import InputError
from dancebench.metrics import beat_alignment, detection, tracking
from dancebench.metrics import synthesis as synth_metrics
from dancebench.metrics.truth import load_truth
from dancebench.motion.kinematics import motion_beats

#: The detection scores that go into ``metrics.json`` (the others only into the table).
DETECTION_METRICS = ("recall", "precision", "px_error_median")
TRACKING_COLUMNS = ("mpjpe_mm", "mpjpe_max_mm", "frames_over_50mm", "root_translation_mm",
                    "angle_error_deg", "angle_error_deg_torso", "angle_error_deg_upper",
                    "angle_error_deg_lower")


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
    from dancebench.capture.markers import MarkerDetections

    truth = load_truth(take)
    found = MarkerDetections.load(Path(capture) / "markers2d.npz")
    names = json.loads((Path(take) / "take.json").read_text())["cameras"]
    unknown = [c for c in found.cameras if c not in names]
    if unknown:
        raise InputError(f"{Path(capture) / 'markers2d.npz'}: cameras {unknown} are not "
                         f"cameras of {take} ({names})")
    idx = [names.index(c) for c in found.cameras]
    return detection.evaluate(truth["uv"][idx], truth["visible"][idx], found.uv, found.colour)


def score_tracking(takes, captures, out):
    """Tracking accuracy and speed of every (take, tracker), and marker detection per take.

    Parameters
    ----------
    takes : dict of str to Path
    captures : dict of (str, str) to Path
    out : Path
        Report directory (figures are written there).
    """
    metrics, speed, rows, figures, detection_rows = {}, {}, [], [], []
    for (scenario, tracker), cap in captures.items():
        take = Path(takes[scenario])
        body = Body.load(take / "body.json")
        truth = load_truth(take)
        estimated = np.load(cap / "angles.npy")
        info = json.loads((cap / "capture.json").read_text())
        scores = tracking.evaluate(truth["angles"], estimated, body,
                                   reference_markers=truth["markers3d"])
        scores["frames_held"] = len(info.get("held_frames", []))
        prefix = f"tracking.{scenario}.{tracker}"
        for k, v in scores.items():
            if "/" not in k:
                metrics[f"{prefix}.{k}"] = float(v)
        fps = float(info["timing"]["track_fps_cpu"])
        speed[f"{prefix}.fps_cpu"] = fps
        rows.append([scenario, tracker, *(float(scores[c]) for c in TRACKING_COLUMNS), fps,
                     scores["frames_held"]])
        if f"detection.{scenario}.recall" not in metrics:  # one detector feeds both trackers
            found = detection_scores(take, cap)
            for k in DETECTION_METRICS:
                metrics[f"detection.{scenario}.{k}"] = float(found[k])
            detection_rows.append([scenario, found["recall"], found["precision"],
                                   found["px_error_median"], found["px_error_p95"],
                                   found["n_visible"], found["n_ignored"]])
        if tracker == "apf" and scenario.endswith("-test"):
            fps = float(json.loads((take / "take.json").read_text())["fps"])
            d = tracking.marker_errors(truth["markers3d"], estimated, body)
            figures.append(plots.tracking_error(
                out / f"tracking_{scenario}.png", fps=fps,
                group_error_deg=_group_error_series(truth["angles"], estimated, body),
                mpjpe_mm=d, title=f"{scenario}: APF tracking error (MPJPE against MuJoCo)").name)
    header = ["take", "tracker", "MPJPE (mm)", "max (mm)", "share > 50 mm", "root (mm)",
              "angle (deg)", "torso (deg)", "upper (deg)", "lower (deg)", "frames/s (CPU)",
              "held"]
    detection_header = ["take", "recall", "precision", "pixel error median", "p95",
                        "visible markers", "ignored detections"]
    text = ("Marker-based capture from the videos alone: annealed particle filter (APF) "
            "and the triangulation + inverse-kinematics baseline. MPJPE over the 15 "
            "markers (HumanEva D) of the system's forward kinematics of the estimate "
            "against the world's own marker positions (MuJoCo, truth/markers3d.npy); joint "
            "angles by geodesic angle for ball joints; tracking speed is CPU time of the "
            "tracker, detection excluded. Marker detection against the world's projections "
            f"(truth/markers2d.npz): a detection finds a visible marker of its colour within "
            f"{detection.TOLERANCE_PX:g} px; detections of occluded markers are ignored.")
    tables = [Table(header, rows, "tracking"),
              Table(detection_header, detection_rows, "marker detection")]
    return metrics, speed, Section("Tracking", text, tables, figures)


def _keyposes(takes):
    """Key-pose truth and the average tempo (BPM) each training take's figure was danced at.

    The average tempo is the one the paper reports per genre: 60 over the mean true beat
    interval of the take (the tempo curve may drift; its nominal tempo would not be it).
    """
    keyposes, bpm = {}, {}
    for scenario, take in takes.items():
        if not scenario.endswith("-train"):
            continue
        truth = load_truth(take)
        keyposes.update(truth["keyposes"])
        times = truth["beats"][:, 0]
        if len(times) >= 2:
            average = 60.0 / float(np.mean(np.diff(times)))
            bpm.update({figure: average for figure in truth["keyposes"]})
    return keyposes, bpm


#: DoF drawn in Figure 5 (one panel each).
FIGURE5_DOFS = ("l_hip_ry", "l_knee", "l_shoulder_rx", "r_shoulder_ry")


def _start_relative(angles, body):
    """Angles with the torso made relative to the first frame (as the figure HMMs see it)."""
    from dancebench.motion.features import torso_features

    torso = body.group_indices("torso")
    angles = np.array(angles, dtype=float)
    angles[:, torso] = torso_features(angles[:, torso])
    return angles


def _figure5(takes, captures, model, out):
    """Figure 5 as numbers and a plot: state means vs the test takes' captured repetitions."""
    from dancebench.io import load_take
    from dancebench.metrics.synthesis import figure_fidelity
    from dancebench.motion.figures import load_figures
    from dancebench.motion.synthesis import figure_trajectory

    body = Body.load(Path(model) / "body.json")
    figures, _ = load_figures(model, body=body)
    metrics, rows, pngs = {}, [], []
    for fig in figures:
        tests = [s for s in takes if s.endswith("-test")
                 and any(seg[0] == fig.name for seg in load_take(takes[s]).segments)]
        if not tests:
            continue
        take = load_take(takes[tests[0]])
        angles = np.load(captures[tests[0], "apf"] / "angles.npy")
        if sum(seg[0] == fig.name for seg in take.segments) < 2:
            rows.append([fig.name, tests[0], "fewer than 2 repetitions", "-"])
            continue
        scores = figure_fidelity(fig, body, angles, take.segments, fps=take.fps)
        for k, v in scores.items():
            metrics[f"motion.{fig.name}.{k}"] = float(v)
        rows.append([fig.name, tests[0], scores["model_rms_deg"], scores["spread_rms_deg"]])
        reps = [_start_relative(angles[a:b], body) for name, _, a, b in take.segments
                if name == fig.name][:8]
        traj = _start_relative(figure_trajectory(fig, body, fps=take.fps), body)
        names = body.dof_names
        pngs.append(plots.figure5(out / f"figure5_{fig.name}.png", model=traj,
                                  realisations=reps, dof_names=names,
                                  dofs=[names.index(d) for d in FIGURE5_DOFS if d in names],
                                  title=f"{fig.name}: state means (red) over the held-out "
                                        "captured repetitions (grey)").name)
    table = Table(["figure", "held-out take", "model DTW RMS (deg)",
                   "spread between repetitions (deg)"], rows,
                  "Figure 5 as a number: the state-mean trajectory against held-out captured "
                  "repetitions, beside the repetitions' own spread")
    return metrics, table, pngs


def score_motion(takes, captures, model, out):
    """State selection, figure timing, Figure 5 and the paper-reproduction table."""
    summary = json.loads((Path(model) / "model.json").read_text())
    keyposes, true_bpm = _keyposes(takes)
    rows = synth_metrics.reproduction_table(summary, keyposes, true_bpm)
    metrics = {}
    for figure, fig in summary["figures"].items():
        truth = keyposes.get(figure, {})
        for group, n in fig["states"].items():
            metrics[f"motion.{figure}.states_{group}"] = float(n)
            if group in truth:
                metrics[f"motion.{figure}.state_count_error_{group}"] = float(abs(n - truth[group]))
        metrics[f"motion.{figure}.beats_per_figure"] = float(fig["beats"])
        if "beats" in truth:
            metrics[f"motion.{figure}.beats_per_figure_error"] = float(abs(fig["beats"]
                                                                           - truth["beats"]))
        metrics[f"motion.{figure}.bpm"] = float(fig["bpm"])
        if figure in true_bpm:
            metrics[f"motion.{figure}.bpm_rel_error"] = float(abs(fig["bpm"] / true_bpm[figure]
                                                                  - 1))
        metrics[f"motion.{figure}.train_repetitions"] = float(fig["repetitions"])
    speed = {"motion.train_seconds": float(summary["train_seconds"])}
    figures = []
    if (Path(model) / "states.png").exists():
        shutil.copy(Path(model) / "states.png", out / "figure4_states.png")
        figures.append("figure4_states.png")
    table = Table(["figure", "quantity", "paper", "generator truth", "model", "ok"],
                  [[r["figure"], r["quantity"], _cell(r["paper"]), _cell(r["truth"]),
                    _cell(r["model"]), _cell(r["ok"])] for r in rows])
    fidelity, fidelity_table, pngs = _figure5(takes, captures, model, out)
    metrics.update(fidelity)
    figures += pngs
    rule = json.loads((Path(model) / "selection.json").read_text())["rule"]["name"]
    chosen = {"poses": "one state per pose: the holds where the motion rests, else the "
                       "variation of the repetitions",
              "holds": "one state per pose the dancer holds (speed minima of the mean "
                       "repetition)",
              "saturation": "where the average log-likelihood per frame saturates"}[rule]
    text = ("Three left-to-right HMMs per figure (torso, upper, lower), trained on the "
            "APF-captured angles; the sweep over 2..19 states is Figure 4, the count "
            f"chosen {chosen} (rule {rule!r}); figure tempo and beats from the detected "
            "beats. Beside the paper's numbers and the generator's key-pose counts.")
    return metrics, speed, Section("Motion models (paper reproduction)", text,
                                   [table, fidelity_table], figures)


def _cell(v):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return v


def _truth_beat_align(takes):
    """Beat Align Scores of the ground-truth motion of the training takes (the reference)."""
    out = {}
    for scenario, take in takes.items():
        if scenario.endswith("-train"):
            truth = load_truth(take)
            fps = float(json.loads((Path(take) / "take.json").read_text())["fps"])
            kinematic = motion_beats(truth["joints3d"], fps)
            for k, v in beat_alignment.beat_align(truth["beats"][:, 0], kinematic).items():
                out[f"synthesis.{scenario}-truth.beat_align_{k}"] = float(v)
            out[f"synthesis.{scenario}-truth.beat_align_aist"] = beat_alignment.beat_align_aist(
                truth["beats"][:, 0], truth["joints3d"], fps=fps)
    return out


def _stills(body, synths, out, *, n=4):
    """Stick-figure stills of the synthesised dance on the first track, one per figure start."""
    from dancebench.animate.stick import render_frames
    from dancebench.motion.schedule import read_timeline

    scenario = next(iter(synths))
    motion = np.load(Path(synths[scenario]) / "motion.npy")
    timeline = read_timeline(Path(synths[scenario]) / "timeline.csv")
    starts = [e for e in timeline if e.figure != "idle"][::max(1, len(timeline) // n)][:n]
    wanted = {min(len(motion) - 1, int(round((e.start_s + e.end_s) / 2 * 30.0))): e
              for e in starts}
    frames, labels = [], []
    for k, frame in enumerate(render_frames(body, motion, 30.0, timeline=timeline,
                                            size=(320, 240))):
        if k in wanted:
            frames.append(frame)
            labels.append(f"{scenario} {k / 30.0:.1f} s: {wanted[k].figure}")
        if len(frames) == len(wanted):
            break
    return plots.stills(out / "stills.png", frames, labels=labels).name


def score_synthesis(takes, tracks, synths, model, out):
    """Synthesis scores on every music track, beside the training takes' true motion."""
    body = Body.load(Path(model) / "body.json")
    summary = json.loads((Path(model) / "model.json").read_text())
    known = {f["genre"] for f in summary["figures"].values()}
    from dancebench.motion.schedule import read_timeline

    metrics, rows, figures = {}, [], []
    for scenario, d in synths.items():
        truth = load_truth(tracks[scenario])
        motion = np.load(Path(d) / "motion.npy")
        timeline = read_timeline(Path(d) / "timeline.csv")
        scores = synth_metrics.evaluate(truth, timeline, known_genres=known,
                                        positions=body.fk(motion), fps=30.0)
        for k, v in scores.items():
            metrics[f"synthesis.{scenario}.{k}"] = float(v)
        rows.append([scenario] + [float(scores.get(k, float("nan"))) for k in (
            "figure_accuracy", "boundary_offset_median_ms", "boundary_offset_p95_ms",
            "tempo_ratio_median", "tempo_following_share", "beat_align_motion_to_music",
            "beat_align_music_to_motion", "beat_align_harmonic_mean", "beat_align_aist")])
        windows = [(e.start_s, e.end_s, e.genre) for e in timeline]
        figures.append(plots.genre_timeline(out / f"timeline_{scenario}.png",
                                            truth=truth["genres"], windows=windows,
                                            title=f"{scenario}: danced genre vs truth").name)
    figures.append(_stills(body, synths, out))
    reference = _truth_beat_align(takes)
    metrics.update(reference)
    for scenario in sorted({k.split(".")[1] for k in reference}):
        rows.append([scenario] + [float("nan")] * 5 + [
            reference[f"synthesis.{scenario}.beat_align_{k}"]
            for k in ("motion_to_music", "music_to_motion", "harmonic_mean", "aist")])
    header = ["track", "right figure", "boundary offset median (ms)", "p95 (ms)",
              "period ratio", "tempo followed", "BAS motion->music", "BAS music->motion",
              "BAS harmonic", "BAS AIST++"]
    text = ("The avatar dances to music it has never heard: genre per window, beats, figures "
            "scheduled on beats at the local tempo. Beat Align Score with sigma = 50 ms: "
            "FACT's motion-to-music and Bailando's music-to-motion on the system's own "
            "kinematic beats (those the synthesis aligns), and BAS AIST++, the standard "
            "definition computed independently by the metric (Bailando's code: joint speed "
            "smoothed by 83 ms, its minima, music-to-motion, sigma 50 ms); the *-truth rows "
            "score the world's own motion of the training takes (MuJoCo's joints), the "
            "level to reach.")
    return metrics, {}, Section("Synthesis", text, [Table(header, rows)], figures)


def _read_rows(path):
    import csv

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _librosa_result(analysis_dir, audio_path):
    """The bench's stored ``librosa.json`` beside an analysis, else librosa run now."""
    path = Path(analysis_dir) / "librosa.json"
    if path.exists():
        return json.loads(path.read_text())
    from dancebench.bench.pipeline import librosa_summary

    return librosa_summary(audio_path)


def audio_scores(recording, analysis_dir, *, known_genres=None):
    """Scores of one ``analyze-audio`` output against a take's or track's truth.

    Parameters
    ----------
    recording : path-like
        The take or track directory (its ``truth/`` and ``audio.wav``).
    analysis_dir : path-like
        What ``dancebench analyze-audio`` wrote.
    known_genres : collection of str, optional
        Genres of the classifier, for the genre scores (with ``genre.csv``).

    Returns
    -------
    scores : dict
        ``ours`` and ``librosa`` beat and tempo scores (:func:`dancebench.metrics.beats.
        evaluate`), ``genre`` scores when ``genre.csv`` exists, ``speed`` (times real
        time of both), and the parsed ``curve`` and ``windows``.
    """
    from dancebench.metrics import beats as beat_metrics
    from dancebench.metrics import genre as genre_metrics

    d = Path(analysis_dir)
    truth = load_truth(recording)
    info = json.loads((d / "analysis.json").read_text())
    ours = np.array([r["time_s"] for r in _read_rows(d / "beats.csv")], dtype=float)
    curve = np.loadtxt(d / "tempo.csv", delimiter=",", skiprows=1, ndmin=2).reshape(-1, 2)
    lib = _librosa_result(d, Path(recording) / "audio.wav")
    out = {"curve": curve, "windows": [], "speed": {}, "truth": truth}
    for who, beats, bpm, est_curve, seconds in (
            ("ours", ours, info["tempo_bpm"], curve if len(curve) else None, info["seconds"]),
            ("librosa", np.asarray(lib["beats"]), lib["tempo_bpm"], None, lib["seconds"])):
        out[who] = beat_metrics.evaluate(truth["beats"][:, 0], beats, truth["tempo"],
                                         estimated_bpm=bpm, estimated_curve=est_curve)
        out["speed"][who] = info["duration_s"] / max(seconds, 1e-9)
    if (d / "genre.csv").exists():
        out["windows"] = [(float(r["start_s"]), float(r["end_s"]), r["genre"])
                          for r in _read_rows(d / "genre.csv")]
        out["genre"] = genre_metrics.evaluate(truth["genres"], out["windows"],
                                              known_genres=known_genres)
    return out


def score_audio(recordings, audio, model, out):
    """Tempo, beats (ours and librosa's) and genre of every analysed recording."""
    from dancebench.audio import analyze
    from dancebench.audio.figure import plot_figure3
    from dancebench.io import load_audio

    known = {f["genre"] for f in json.loads((Path(model) / "model.json")
                                             .read_text())["figures"].values()}
    metrics, speed, rows, genre_rows, figures = {}, {}, [], [], []
    for scenario, d in audio.items():
        result = audio_scores(recordings[scenario], d, known_genres=known)
        truth, curve, windows = result["truth"], result["curve"], result["windows"]
        for who in ("ours", "librosa"):
            scores = result[who]
            prefix = f"audio.{scenario}" + ("" if who == "ours" else ".librosa")
            for k, v in scores.items():
                metrics[f"{prefix}.{k}"] = float(v)
            speed[f"{prefix}.x_realtime"] = result["speed"][who]
            rows.append([scenario, who, scores["reference_bpm"], scores["estimated_bpm"],
                         float(scores["acc1"]), float(scores["acc2"]), scores["f_measure"],
                         scores["cmlt"], scores["amlt"], scores["cemgil"],
                         scores.get("local_tempo_within", float("nan")),
                         result["speed"][who]])
        g = result["genre"]
        for k, v in g.items():
            metrics[f"genre.{scenario}.{k}"] = float(v)
        genre_rows.append([scenario, g["window_accuracy"], g["unknown_rate"], g["n_windows"],
                           g["max_change_delay_s"]])
        if scenario == "tempo-ramp" and len(curve):
            figures.append(plots.tempo_curves(out / "tempo_ramp.png", truth=truth["tempo"],
                                              estimate=curve, title="tempo-ramp: local tempo")
                           .name)
        if scenario == "mixed":
            figures.append(plots.genre_timeline(out / "genre_mixed.png", truth=truth["genres"],
                                                windows=windows, title="mixed: genre windows")
                           .name)
        if scenario == "salsa-test":
            samples, sr = load_audio(Path(recordings[scenario]) / "audio.wav")
            plot_figure3(samples, sr, analyze(samples, sr), true_beats=truth["beats"][:, 0],
                         span_s=(0.0, min(6.0, len(samples) / sr)),
                         path=out / "figure3_beats.png")
            figures.append("figure3_beats.png")
    header = ["recording", "tracker", "true BPM", "estimated BPM", "Acc1", "Acc2", "F",
              "CMLt", "AMLt", "Cemgil", "local tempo within 4 %", "x real time"]
    genre_header = ["recording", "window accuracy", "unknown rate", "windows",
                    "change delay (s)"]
    text = ("Tempo and beats after Alonso, David & Richard (2004) beside librosa's "
            "beat_track on the same audio; beat scores by mir_eval (first 5 s skipped on "
            "clips over 15 s). Genre by 39-D MFCC HMMs over sliding windows; music of "
            "neither genre should be called unknown.")
    return metrics, speed, Section("Tempo, beats and genre", text,
                            [Table(header, rows, "tempo and beats"),
                             Table(genre_header, genre_rows, "genre")], figures)
