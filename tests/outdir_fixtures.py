"""Helpers of the output-folder tests: marked folders, snapshots, a dead pid, a tiny model."""

import json
import os
import subprocess
from pathlib import Path

import soundfile as sf

from dancebench.body import Body
from dancebench.motion.figures import fit_figures, save_figures
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.timing import figure_timing
from dancebench.outdir import MARKER
from synth_data import music
from synth_data.bodies import default_body_spec
from synth_data.tempo import tempo_curve

ROOT = Path(__file__).resolve().parents[1]
#: A take of 6 frames at 64x48 seen by two cameras: written in about a second.
TINY = dict(preset="smoke", workers=1, progress=False, duration_s=0.2, width=64, height=48,
            n_cameras=2)


def dead_pid():
    """The pid of a process that has ended (and been reaped)."""
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def folder(path, *, marked=True, text="old"):
    """A folder holding ``keep.txt`` (and the marker when ``marked``)."""
    path.mkdir(parents=True)
    (path / "keep.txt").write_text(text)
    if marked:
        (path / MARKER).write_text("{}")
    return path


def snapshot(path):
    """``{relative path: bytes}`` of every file below ``path``."""
    return {p.relative_to(path).as_posix(): p.read_bytes()
            for p in sorted(path.rglob("*")) if p.is_file()}


def hidden(parent):
    """Names of the hidden work folders (``.NAME.tmp-*``, ``.NAME.old-*``) in ``parent``."""
    return sorted(p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def env():
    """The environment of a subprocess that imports this tree, its output unbuffered."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"}


def song_and_model(root):
    """A 3 s salsa WAV and a model to synthesize with, under ``root``: (wav, model).

    The model has two states per figure group, fitted to the motion fixture, and a
    two-state genre classifier of one 3 s song per genre.
    """
    from motion_fixtures import make_take

    from dancebench.audio.genre import GenreClassifier

    songs = {g: music.render(g, tempo_curve("constant", music.GENRES[g]["bpm"], 3.0),
                             duration_s=3.0, sample_rate=16000, rng=0)[0]
             for g in ("salsa", "belly")}
    sf.write(root / "song.wav", songs["salsa"], 16000, subtype="PCM_16")
    body = Body(default_body_spec())
    angles, segments, beats = make_take(body, n_reps=2)
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = {(f, g): 2 for f in reps for g in ("torso", "upper", "lower")}
    model = root / "model"
    save_figures(fit_figures(reps, body, states, figure_timing(beats, segments, 30)), body, model)
    (model / "body.json").write_text(json.dumps(body.to_dict()))
    GenreClassifier(n_states=2, n_iter=2, transpose_semitones=[]).fit(
        list(songs.values()), list(songs)).save(model / "genre")
    return root / "song.wav", model
