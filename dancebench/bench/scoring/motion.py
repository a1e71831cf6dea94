"""Scores of the motion stages: key poses and state counts, Figure 5, the synthesised dances."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from dancebench.animate.stick import render_frames
from dancebench.bench import plots
from dancebench.bench.report import Section, Table
from dancebench.body import Body
from dancebench.io import load_take
from dancebench.metrics import beat_alignment
from dancebench.metrics import synthesis as synth_metrics
from dancebench.metrics.synthesis import figure_fidelity
from dancebench.metrics.truth import load_truth
from dancebench.motion.features import torso_features
from dancebench.motion.figures import load_figures
from dancebench.motion.kinematics import motion_beats
from dancebench.motion.schedule import read_timeline
from dancebench.motion.synthesis import figure_trajectory


def true_keyposes(takes):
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
    torso = body.group_indices("torso")
    angles = np.array(angles, dtype=float)
    angles[:, torso] = torso_features(angles[:, torso])
    return angles


def _figure5(takes, captures, model, out):
    """Figure 5 as numbers and a plot: state means vs the test takes' captured repetitions."""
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
    keyposes, true_bpm = true_keyposes(takes)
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


def truth_beat_align(takes):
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
    reference = truth_beat_align(takes)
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
