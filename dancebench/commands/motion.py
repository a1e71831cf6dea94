"""The motion commands: ``train`` models, ``synthesize`` a dance, ``score synthesis``.

Each function takes the parsed arguments of its subcommand (:mod:`dancebench.cli`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dancebench.body import Body
from dancebench.errors import InputError
from dancebench.files import atomic_write
from dancebench.metrics.synthesis import evaluate
from dancebench.metrics.truth import load_truth
from dancebench.motion.figures import load_figures
from dancebench.motion.pipeline import synthesize_audio, train_model
from dancebench.motion.schedule import read_timeline


def cmd_train(args):
    """``dancebench train``: figure HMMs, timing and genre models from takes and captures."""
    if len(args.take) != len(args.capture):
        raise InputError(f"{len(args.take)} --take but {len(args.capture)} --capture; give "
                         "one capture directory per take, in the same order")
    music = []
    for item in args.music:
        genre, sep, path = item.partition("=")
        if not sep or not genre or not path:
            raise InputError(f"--music {item!r}: expected GENRE=AUDIO, e.g. salsa=song.wav")
        music.append((genre, path))
    summary = train_model(list(zip(args.take, args.capture, strict=True)), args.out,
                          states=range(args.min_states, args.max_states + 1), music=music,
                          progress=None if args.quiet else print, force=args.force,
                          allow_outside=args.allow_outside)
    for name, f in summary["figures"].items():
        print(f"{name} ({f['genre']}): {f['beats']} beats at {f['bpm']:.1f} BPM, states "
              + ", ".join(f"{g} {n}" for g, n in f["states"].items()))
    print(f"model written to {args.out} in {summary['train_seconds']:.1f} s")


def cmd_synthesize(args):
    """``dancebench synthesize``: the avatar dancing to a music file."""
    syn, seconds = synthesize_audio(args.audio, args.model, args.out, fps=args.fps,
                                    switch=args.switch, variability=args.variability,
                                    align=not args.no_align, seed=args.seed,
                                    video=not args.no_video,
                                    view={"azimuth_deg": args.azimuth,
                                          "elevation_deg": args.elevation},
                                    progress=None if args.quiet else print,
                                    force=args.force)
    danced = sorted({e.figure for e in syn.timeline})
    print(f"{len(syn.motion)} frames, {len(syn.timeline)} timeline rows ({', '.join(danced)}); "
          + ", ".join(f"{k} {v:.2f} s" for k, v in seconds.items()) + f"; written to {args.out}")


def cmd_score_synthesis(args):
    """``dancebench score synthesis``: a dance against the track's truth."""
    truth = load_truth(args.track)  # first: without truth there is nothing to score
    model, out = Path(args.model), Path(args.synthesis)
    body = Body.load(model / "body.json")
    figures, _ = load_figures(model, body=body)
    try:
        motion = np.load(out / "motion.npy", allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"{out / 'motion.npy'}: not found; run `dancebench synthesize`") from None
    scores = evaluate(truth, read_timeline(out / "timeline.csv"),
                      known_genres={f.genre for f in figures}, positions=body.fk(motion),
                      fps=args.fps)
    text = json.dumps(scores, indent=1)
    if args.out:

        atomic_write(args.out, text + "\n")
    print(text)
