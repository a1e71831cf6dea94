"""The audio commands: ``analyze-audio`` a recording, ``score audio`` against the truth.

Each function takes the parsed arguments of its subcommand (:mod:`dancebench.cli`).
"""

from __future__ import annotations

import json
from pathlib import Path

from dancebench.audio.outputs import analyze_file
from dancebench.files import atomic_write


def cmd_analyze_audio(args):
    """``dancebench analyze-audio``: tempo, beats and genre of a recording into ``--out``."""
    result = analyze_file(args.audio, args.out, model=args.model, figure=args.figure,
                          force=args.force)
    if result.tempo_bpm is None:
        print(f"{args.audio}: {result.reason}")
    else:
        print(f"{args.audio}: {result.tempo_bpm:.1f} BPM, {len(result.beats)} beats "
              f"({result.duration_s:.1f} s analysed in {result.seconds:.2f} s)")
    print(f"wrote {args.out}")
    return 0


def cmd_score_audio(args):
    """``dancebench score audio``: beat, tempo and genre scores of an analysis against the truth."""
    # The harness's scorers (librosa, hmmlearn, matplotlib) load only here, not for
    # `analyze-audio` (start-up time).
    from dancebench.bench.scoring import audio_scores

    known = None
    if args.model:
        model = json.loads((Path(args.model) / "model.json").read_text())
        known = {f["genre"] for f in model["figures"].values()}
    result = audio_scores(args.recording, args.analysis, known_genres=known)
    report = {k: dict(result[k]) for k in ("ours", "librosa", "genre") if k in result}
    report["x_realtime"] = result["speed"]
    text = json.dumps(report, indent=1)
    atomic_write(Path(args.analysis) / "metrics.json", text + "\n")
    print(text)
    return 0
