"""The ``train`` and ``synthesize`` stages on files.

Takes and captures in, a model out; music and a model in, a dance out.

Training reads, per take, ``segments.csv``, ``body.json`` and the audio through
:func:`dancebench.io.load_take` (never ``truth/``) and the captured angles
``CAPTURE/angles.npy`` (T, n_dof). Repetitions whose captured angles are not finite
are left out (and counted). The audio stage gives the beats for the figure timing; the
genre classifier learns from the audio of each labelled genre run, and from any extra
labelled music given as ``(genre, audio file)`` pairs (a music collection, as the paper's
genre HMMs had: one take per genre is too little music to learn a genre from). The model folder
holds::

    MODEL/
      model.json       schema, takes, per figure: genre, beats, bpm, states, repetitions
      body.json        the subject the model was trained for
      figures.json     figure metadata, body layout, sha256 of figures.npz
      figures.npz      HMM arrays (startprob, transmat, means, covars, phases)
      selection.json   the state sweeps: states, curves, selected counts, rule
      states.png       the sweeps plotted (the paper's Figure 4)
      genre/           the genre classifier (dancebench.audio.genre)

Synthesis writes ``motion.npy`` (T, n_dof) at ``fps``, ``timeline.csv``, ``motion.bvh``
and ``animation.mp4`` (the music muxed in) into the output folder. Both folders follow
the output-folder contract (:class:`dancebench.outdir.OutputDir`): checked before any
work, written aside and renamed into place whole (a synthesis without video keeps no
older ``animation.mp4``), the old folder intact on an error or an interruption.

This module offers :func:`train_model` and :func:`synthesize_audio`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from dancebench.body import Body
from dancebench.errors import InputError
from dancebench.files import atomic_write
from dancebench.motion.figures import fit_figures, load_figures, save_figures
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.schedule import write_timeline
from dancebench.motion.selection import (
    HOLD_PROMINENCE,
    RULES,
    SATURATION_FRACTION,
    STATE_RANGE,
    STILL_SHARE,
    plot_sweeps,
    select_states,
)
from dancebench.motion.synthesis import synthesize
from dancebench.motion.timing import combine_timings, figure_timing
from dancebench.outdir import OutputDir

MODEL_SCHEMA = 1
SAMPLE_RATE = 16000


def _write_json(path, doc):
    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(doc, indent=1)))


def load_angles(capture_dir, n_frames, n_dof):
    """``CAPTURE/angles.npy`` checked against the take, shape ``(n_frames, n_dof)``."""
    path = Path(capture_dir) / "angles.npy"
    try:
        angles = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"{path}: captured angles not found; run `dancebench capture` "
                         "first") from None
    except ValueError as err:
        raise InputError(f"{path}: not a plain .npy array ({err})") from None
    if angles.shape != (n_frames, n_dof):
        raise InputError(f"{path}: shape {angles.shape}, the take needs ({n_frames}, {n_dof}); "
                         "is this the capture of another take?")
    return angles


def _genre_runs(samples, sr, segments, fps):
    """Audio of each run of consecutive segments with one genre: (arrays, labels)."""
    runs = []
    for _, genre, start, end in sorted(segments, key=lambda s: s[2]):
        if runs and runs[-1][0] == genre and runs[-1][2] == start:
            runs[-1][2] = end
        else:
            runs.append([genre, start, end])
    arrays = [samples[int(a / fps * sr):int(b / fps * sr)] for _, a, b in runs]
    return arrays, [g for g, _, _ in runs]


def train_model(pairs, out, *, states=STATE_RANGE, rule=RULES[0], fraction=SATURATION_FRACTION,
                genre_options=None, music=(), progress=None, force=False, allow_outside=False):
    """Train figure HMMs, state sweeps, figure timing and the genre classifier.

    Parameters
    ----------
    pairs : list of (path, path)
        ``(take directory, capture directory)`` per training take.
    out : path
        The model folder to write (:class:`dancebench.outdir.OutputDir`).
    states : sequence of int
        State counts swept.
    rule : {"poses", "holds", "saturation"}
        State rule (:mod:`dancebench.motion.selection`).
    fraction : float
        Saturation rule parameter.
    genre_options : dict, optional
        Keyword arguments of :class:`dancebench.audio.genre.GenreClassifier`.
    music : sequence of (str, path)
        Extra genre training music: ``(genre, audio file)``; each genre must be one of
        the takes' genres.
    progress : callable, optional
        Called with a message string at each step.
    force : bool
        Replace an existing non-empty ``out`` (one dancebench made) whole.
    allow_outside : bool
        Read take files that symbolic links lead to outside the take
        (:func:`dancebench.io.load_take`).

    Returns
    -------
    summary : dict
        The contents of ``model.json``.
    """
    # One BLAS thread: the many small matrix operations of hmmlearn and librosa run several
    # times slower when threads contend for the cores (measured: genre fit 103 s -> 13 s).
    inputs = [p for pair in pairs for p in pair] + [path for _, path in music]
    target = OutputDir(out, force=force, what="model", inputs=inputs)
    with threadpool_limits(1):
        return _train_model(pairs, target, states=states, rule=rule, fraction=fraction,
                            genre_options=genre_options, music=music, progress=progress,
                            allow_outside=allow_outside)


def _train_model(pairs, target, *, states, rule, fraction, genre_options, music, progress,
                 allow_outside):
    from dancebench.audio import analyze
    from dancebench.audio.genre import GenreClassifier
    from dancebench.io import load_audio, load_take
    from dancebench.io.capture import check_capture

    say = progress or (lambda msg: None)
    began = time.perf_counter()
    if not pairs:
        raise InputError("no training takes given (use --take T --capture C)")
    body, per_take, timings, audio, labels, takes = None, [], [], [], [], []
    for take_path, capture_path in pairs:
        take = load_take(take_path, allow_outside=allow_outside)
        check_capture(capture_path, take)
        if body is None:
            body = take.body
        elif take.body.dof_names != body.dof_names or [d.group for d in take.body.dofs] != [
                d.group for d in body.dofs]:
            raise InputError(f"{take_path}/body.json: its DoF layout differs from "
                             f"{pairs[0][0]}; train one model per body")
        source = f"{take_path}/segments.csv"
        if not take.segments:
            raise InputError(f"{source}: no labelled repetitions to learn from")
        angles = load_angles(capture_path, take.n_frames, body.n_dof)
        finite = [s for s in take.segments if np.isfinite(angles[s[2]:s[3]]).all()]
        per_take.append((repetitions(angles, finite, source=source), source))
        say(f"{take_path}: {len(finite)} of {len(take.segments)} repetitions usable; "
            "analysing the audio")
        samples, sr = load_audio(take.audio_path, SAMPLE_RATE)
        analysis = analyze(samples, sr)
        if analysis.tempo_bpm is None:
            raise InputError(f"{take.audio_path}: {analysis.reason}; figure timing needs beats")
        timings.append(figure_timing(analysis.beats, take.segments, take.fps, source=source))
        a, g = _genre_runs(samples, sr, take.segments, take.fps)
        audio += a
        labels += g
        takes.append({"take": str(take_path), "capture": str(capture_path),
                      "repetitions": len(take.segments), "usable": len(finite),
                      "beats_detected": len(analysis.beats), "tempo_bpm": analysis.tempo_bpm})
    for genre, path in music:
        if genre not in labels:
            raise InputError(f"{path}: genre {genre!r} is none of the takes' genres "
                             f"({', '.join(sorted(set(labels)))}); a genre needs its figure")
        audio.append(load_audio(path, SAMPLE_RATE)[0])
        labels.append(genre)
    reps = merge_repetitions(per_take)
    timing = combine_timings(timings)
    chosen, curves = select_states(reps, body, states=states, rule=rule, fraction=fraction,
                                   progress=lambda f, g: say(f"state sweep {f}/{g}"))
    say("fitting the figure HMMs")
    figures = fit_figures(reps, body, chosen, timing)
    say("training the genre classifier")
    classifier = GenreClassifier(**(genre_options or {})).fit(audio, labels)
    with target as tmp:
        save_figures(figures, body, tmp)
        _write_json(tmp / "body.json", body.to_dict())
        _write_json(tmp / "selection.json", {
            "states": list(states),
            "rule": {"name": rule, "saturation_fraction": fraction,
                     "hold_prominence": HOLD_PROMINENCE, "still_share": STILL_SHARE},
            "curves": {f: {g: curves[f, g].tolist() for (ff, g) in curves if ff == f}
                       for f in reps},
            "selected": {f: {g: chosen[f, g] for (ff, g) in chosen if ff == f} for f in reps}})
        plot_sweeps(list(states), curves, chosen, tmp / "states.png")
        classifier.save(tmp / "genre")
        summary = {"schema": MODEL_SCHEMA, "takes": takes,
                   "music": [{"genre": g, "audio": str(a)} for g, a in music],
                   "train_seconds": 0.0,
                   "figures": {f.name: {"genre": f.genre, "beats": f.beats, "bpm": f.bpm,
                                        "beat_counts": list(timing[f.name].beat_counts),
                                        "states": f.n_states, "repetitions": f.n_repetitions}
                               for f in figures}}
        summary["train_seconds"] = round(time.perf_counter() - began, 2)
        _write_json(tmp / "model.json", summary)
    return summary


def synthesize_audio(audio_path, model_dir, out_dir, *, fps=30.0, switch="beat",
                     variability=0.0, align=True, seed=0, video=True, view=None,
                     progress=None, force=False):
    """Dance to a music file with a trained model; writes the outputs of the module docstring.

    Parameters
    ----------
    audio_path : path
        WAV or FLAC.
    model_dir : path
        From :func:`train_model`.
    out_dir : path
        The dance folder to write (:class:`dancebench.outdir.OutputDir`).
    fps : float
        Frame rate of the motion.
    switch : str
        ``"boundary"`` or ``"beat"`` (:mod:`dancebench.motion.synthesis`).
    variability : float
        Draws around the state means, 0 = the means.
    align : bool
        Move the motion's kinematic beats near a beat onto it (:mod:`dancebench.motion.synthesis`).
    seed : int
        Root seed of those draws.
    video : bool
        Also render ``animation.mp4``.
    view : dict, optional
        Viewpoint of the video (``azimuth_deg``, ``elevation_deg``, ``distance_m``, ``size``;
        :func:`dancebench.animate.stick.render_frames`).
    progress : callable, optional
    force : bool
        Replace an existing non-empty ``out_dir`` (one dancebench made) whole.

    Returns
    -------
    synthesis : Synthesis
    seconds : dict
        Wall time of ``analysis``, ``synthesis`` and ``writing``.
    """
    target = OutputDir(out_dir, force=force, what="dance", inputs=[audio_path, model_dir])
    with threadpool_limits(1):  # see train_model
        return _synthesize_audio(audio_path, model_dir, target, fps=fps, switch=switch,
                                 variability=variability, align=align, seed=seed, video=video,
                                 view=view or {}, progress=progress)


def _synthesize_audio(audio_path, model_dir, target, *, fps, switch, variability, align, seed,
                      video, view, progress):
    from dancebench.animate.bvh import write_bvh
    from dancebench.animate.stick import write_animation
    from dancebench.audio import analyze
    from dancebench.io import load_audio

    say = progress or (lambda msg: None)
    model_dir = Path(model_dir)
    body = Body.load(model_dir / "body.json")
    figures, _ = load_figures(model_dir, body=body)
    from dancebench.audio.genre import GenreClassifier  # after the cheap model checks

    classifier = GenreClassifier.load(model_dir / "genre")
    t0 = time.perf_counter()
    samples, sr = load_audio(audio_path, SAMPLE_RATE)
    analysis = analyze(samples, sr)
    windows = classifier.predict_windows(samples, sr)
    t1 = time.perf_counter()
    say(f"{len(analysis.beats)} beats, {len(windows)} genre windows")
    syn = synthesize(figures, body, analysis.beats, windows, len(samples) / sr, fps=fps,
                     switch=switch, variability=variability, align=align, rng=seed)
    t2 = time.perf_counter()
    with target as out_dir:
        np.save(out_dir / "motion.npy", syn.motion)
        write_timeline(out_dir / "timeline.csv", syn.timeline)
        write_bvh(out_dir / "motion.bvh", body, syn.motion, fps)
        if video:
            say("rendering animation.mp4")
            write_animation(out_dir / "animation.mp4", body, syn.motion, fps,
                            audio_path=audio_path, timeline=syn.timeline, **view)
    t3 = time.perf_counter()
    return syn, {"analysis": t1 - t0, "synthesis": t2 - t1, "writing": t3 - t2}
