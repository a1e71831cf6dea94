"""The ``dancebench`` command line: one subcommand per stage (see ``dancebench -h``).

Each subcommand is a ``_cmd_*`` function taking the parsed arguments; errors derived
from :class:`~dancebench.errors.DancebenchError` are printed as one line and exit 2.
"""

from __future__ import annotations

import argparse
import sys

from dancebench.errors import DancebenchError, InputError


def _parse_overrides(pairs):
    """``key=value`` strings to a dict; values parsed as JSON when they are JSON."""
    import json

    options = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise InputError(f"--set {pair!r}: expected key=value, e.g. --set noise_sigma=2")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    return options


def _cmd_generate(args):
    from synth_data import scenarios  # the world: only `generate` may import it

    out = scenarios.generate(args.scenario, preset=args.preset, seed=args.seed, out=args.out,
                             force=args.force, workers=args.workers,
                             **_parse_overrides(args.set))
    print(f"wrote {out}")
    return 0


def _cmd_capture(args):
    from dancebench.capture.run import capture_take

    summary = capture_take(args.take, args.out, tracker=args.tracker, config=args.config,
                           progress=not args.quiet)
    t = summary["timing"]
    print(f"wrote {args.out}: {summary['frames_tracked']} frames, {summary['tracker']} "
          f"tracking {t['track_fps_cpu']:.1f} frames/s (CPU), detection "
          f"{t['detect_fps_cpu']:.1f} frames/s, {len(summary['held_frames'])} frames held")
    return 0


def _cmd_score_capture(args):
    import json
    from pathlib import Path

    import numpy as np

    from dancebench.body import Body
    from dancebench.metrics.tracking import evaluate
    from dancebench.metrics.truth import load_truth

    take, out = Path(args.take), Path(args.capture)
    angles_path = out / "angles.npy"
    try:
        estimated = np.load(angles_path)
    except FileNotFoundError:
        raise InputError(f"{angles_path}: not found; run `dancebench capture {take} --out "
                         f"{out}` first") from None
    scores = evaluate(load_truth(take)["angles"], estimated, Body.load(take / "body.json"))
    width = max(len(k) for k in scores)
    for k, v in scores.items():
        print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    target = out / "metrics.json"
    tmp = target.with_name(target.name + ".part")
    tmp.write_text(json.dumps({"capture": scores}, indent=1))
    tmp.replace(target)
    print(f"wrote {target}")
    return 0


def _cmd_gate(args):
    from dancebench.bench import gate

    if args.update:
        base = gate.update_baseline(args.metrics, args.baseline)
        print(f"wrote {args.baseline} with {len(base['gates'])} gates")
        return 0
    rows = gate.check(gate.load_metrics(args.metrics), gate.load_baseline(args.baseline))
    print(gate.format_table(rows))
    failed = [r["name"] for r in rows if not r["ok"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} gates pass"
          + (f"; regressions: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="dancebench",
        description="Audio-driven dance motion analysis and synthesis, benchmarked "
                    "against a simulated world (Ofli et al., ICASSP 2008).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # `score` holds one sub-subcommand per stage: score capture, score audio, ...
    score = sub.add_parser("score", help="score a stage's output against the world's truth")
    score_sub = score.add_subparsers(dest="what", required=True, metavar="STAGE")

    p = sub.add_parser("generate", help="render a take (or write a track) of a world scenario")
    p.add_argument("scenario", help="registered scenario, e.g. random")
    p.add_argument("--preset", default="default", help="smoke, default or paper")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="take or track directory to write")
    p.add_argument("--force", action="store_true", help="replace an existing directory")
    p.add_argument("--workers", type=int, default=None, help="render processes (default 2)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="preset override (width, n_cameras, lossless, marker_dropout, "
                        "noise_sigma, ...) or scenario option; repeatable")
    p.set_defaults(func=_cmd_generate)

    p = sub.add_parser("capture", help="track the 22 body parameters of a take from its videos")
    p.add_argument("take", help="take directory")
    p.add_argument("--out", required=True, help="directory for angles.npy, markers2d.npz, "
                                                "capture.json")
    p.add_argument("--tracker", choices=("apf", "triangulate"), default=None,
                   help="annealed particle filter (default) or the triangulation baseline")
    p.add_argument("--config", default=None, help="capture settings (TOML), e.g. "
                                                  "dancebench/configs/capture-default.toml")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_capture)

    p = score_sub.add_parser("capture", help="tracking metrics of a capture against the truth")
    p.add_argument("take", help="take directory (its truth/ is read)")
    p.add_argument("capture", help="capture output directory (angles.npy)")
    p.set_defaults(func=_cmd_score_capture)

    p = sub.add_parser("gate", help="compare metrics.json with the committed baseline thresholds")
    p.add_argument("metrics", help="metrics.json of a bench run")
    p.add_argument("--baseline", default="reports/baseline.json")
    p.add_argument("--update", action="store_true",
                   help="write the baseline from these metrics (measured values + margins)")
    p.set_defaults(func=_cmd_gate)
    del score_sub  # stage scorers add themselves to score_sub above
    return parser


def main(argv=None):
    """Run the command line; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DancebenchError as err:
        print(f"dancebench {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"dancebench {args.command}: interrupted; nothing half-written was kept",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
