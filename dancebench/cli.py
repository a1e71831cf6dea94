"""The ``dancebench`` command line: one subcommand per stage (see ``dancebench -h``).

Each subcommand is a ``_cmd_*`` function taking the parsed arguments; errors derived
from :class:`~dancebench.errors.DancebenchError` are printed as one line and exit 2.
Ctrl-C exits 130 and SIGTERM 143 (:func:`dancebench.outdir.signals_raise`); every
output folder follows the contract of :class:`dancebench.outdir.OutputDir`
(docs/outputs.md).
"""

from __future__ import annotations

import argparse
import sys

from dancebench.bench.seeds import REPORT_FIRST
from dancebench.errors import DancebenchError, InputError
from dancebench.outdir import Terminated, signals_raise
from synth_data.errors import WorldError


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

    options = _parse_overrides(args.set)
    if args.bvh is not None:
        options["bvh"] = args.bvh
    out = scenarios.generate(args.scenario, preset=args.preset, seed=args.seed, out=args.out,
                             force=args.force, workers=args.workers, **options)
    print(f"wrote {out}")
    return 0


def _cmd_capture(args):
    from dancebench.capture.run import capture_take

    summary = capture_take(args.take, args.out, tracker=args.tracker, config=args.config,
                           detections=args.detections, progress=not args.quiet,
                           force=args.force)
    t = summary["timing"]
    detection = (f"detections reused from {args.detections}" if t["detections_reused"]
                 else f"detection {t['detect_fps_cpu']:.1f} frames/s")
    print(f"wrote {args.out}: {summary['frames_tracked']} frames, {summary['tracker']} "
          f"tracking {t['track_fps_cpu']:.1f} frames/s (CPU), {detection}, "
          f"{len(summary['held_frames'])} frames held")
    return 0


def _cmd_score_capture(args):
    import json
    from pathlib import Path

    import numpy as np

    from dancebench.bench.scoring import detection_scores
    from dancebench.body import Body
    from dancebench.files import atomic_write
    from dancebench.metrics.tracking import evaluate
    from dancebench.metrics.truth import load_truth

    take, out = Path(args.take), Path(args.capture)
    truth = load_truth(take)
    angles_path = out / "angles.npy"
    try:
        estimated = np.load(angles_path)
    except FileNotFoundError:
        raise InputError(f"{angles_path}: not found; run `dancebench capture {take} --out "
                         f"{out}` first") from None
    report = {"capture": evaluate(truth["angles"], estimated, Body.load(take / "body.json"),
                                  reference_markers=truth["markers3d"]),
              "detection": detection_scores(take, out)}
    width = max(len(k) for scores in report.values() for k in scores) + len("detection.")
    for stage, scores in report.items():
        for k, v in scores.items():
            name = f"{stage}.{k}"
            print(f"{name:<{width}}  {v:.4g}" if isinstance(v, float) else f"{name:<{width}}  {v}")
    target = out / "metrics.json"
    atomic_write(target, json.dumps(report, indent=1) + "\n")
    print(f"wrote {target}")
    return 0


def _cmd_gate(args):
    from dancebench.bench import baseline as bench_baseline
    from dancebench.bench import gate

    if args.update:
        base = gate.update_baseline(args.metrics, args.baseline)
        n = len(base["seeds"])
        partial = [f"{name} ({g['n']} of {n})" for name, g in base["gates"].items()
                   if g["n"] < n]
        print(f"wrote {args.baseline} with {len(base['gates'])} gates over {n} worlds"
              + (f" and {len(base['paper'])} on the paper world" if base.get("paper") else "")
              + (f"; defined in fewer worlds: {', '.join(partial)}" if partial else ""))
        return 0
    result = gate.check(gate.load_run(args.metrics), bench_baseline.load_baseline(args.baseline))
    rows = result["rows"]
    print(gate.format_table(rows))
    if args.verbose:
        for name, reason in sorted(result["ungated"].items()):
            print(f"ungated {name}: {reason}")
    failed = [r["name"] + (" (paper)" if r["block"] == "paper" else "")
              for r in rows if not r["ok"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} gates pass; "
          f"{len(result['ungated'])} metrics ungated"
          + ("" if args.verbose else " (--verbose gives the reasons)")
          + (f"; regressions: {', '.join(failed)}" if failed else ""))
    if result["unlisted"]:
        print(f"FAIL: {len(result['unlisted'])} metric(s) neither gated by the baseline nor "
              f"listed in UNGATED: {', '.join(result['unlisted'])} (add a gate rule or a "
              "reason in dancebench/bench/gate_rules.py, then --update the baseline)")
    if result["invalid"]:
        print(f"FAIL: invalid values: {'; '.join(result['invalid'])}")
    return 0 if result["ok"] else 1


def _cmd_check(args):
    from pathlib import Path

    from dancebench.io import check_take

    if not Path(args.take).is_dir():
        raise InputError(f"{args.take}: no such folder; expected a take or music track "
                         "directory")
    import cv2

    # a video OpenCV cannot open is reported as a problem line; its own log would repeat it
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    checks = check_take(args.take, n_dof=None if args.any_body else 22)
    for check in checks:
        print(check)
    problems = sum(c.status == "problem" for c in checks)
    print(f"{args.take}: " + (f"{problems} of {len(checks)} checks found a problem"
                              if problems else f"follows the take format ({len(checks)} checks)"))
    return 1 if problems else 0


def _cmd_train(args):
    from dancebench.motion.pipeline import train_model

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
                          progress=None if args.quiet else print, force=args.force)
    for name, f in summary["figures"].items():
        print(f"{name} ({f['genre']}): {f['beats']} beats at {f['bpm']:.1f} BPM, states "
              + ", ".join(f"{g} {n}" for g, n in f["states"].items()))
    print(f"model written to {args.out} in {summary['train_seconds']:.1f} s")


def _cmd_synthesize(args):
    from dancebench.motion.pipeline import synthesize_audio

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


def _cmd_score_synthesis(args):
    import json
    from pathlib import Path

    import numpy as np

    from dancebench.body import Body
    from dancebench.metrics.synthesis import evaluate
    from dancebench.metrics.truth import load_truth
    from dancebench.motion.figures import load_figures
    from dancebench.motion.schedule import read_timeline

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
        from dancebench.files import atomic_write

        atomic_write(args.out, text + "\n")
    print(text)


def _cmd_analyze_audio(args):
    from dancebench.audio.outputs import analyze_file

    result = analyze_file(args.audio, args.out, model=args.model, figure=args.figure,
                          force=args.force)
    if result.tempo_bpm is None:
        print(f"{args.audio}: {result.reason}")
    else:
        print(f"{args.audio}: {result.tempo_bpm:.1f} BPM, {len(result.beats)} beats "
              f"({result.duration_s:.1f} s analysed in {result.seconds:.2f} s)")
    print(f"wrote {args.out}")
    return 0


def _cmd_score_audio(args):
    import json
    from pathlib import Path

    from dancebench.bench.scoring import audio_scores
    from dancebench.files import atomic_write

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


def _seeds(args, n):
    """The seeds of ``n`` worlds from ``--seed``; development seeds only with ``--dev``."""
    from dancebench.bench.seeds import check_report_seeds

    seeds = list(range(args.seed, args.seed + n)) if n >= 1 else []
    if not seeds:
        raise InputError(f"--worlds/--seeds {n}: expected a whole number >= 1")
    check_report_seeds(seeds, allow_dev=args.dev)
    return seeds


def _cmd_bench(args):
    from dancebench.bench.config import BenchConfig, get_bench_preset, load_bench_config
    from dancebench.bench.executor import make_executor
    from dancebench.bench.pipeline import run_bench

    preset = get_bench_preset(args.preset)
    seeds = _seeds(args, preset.worlds if args.worlds is None else args.worlds)
    config = load_bench_config(args.config) if args.config else BenchConfig()
    if args.dev:
        print("development seeds, not a report")
    if args.against:
        from dancebench.bench import diff, summary

        diff.load_run(args.against)  # a bad --against fails before the bench runs
    with make_executor(args.scheduler, workers=args.workers) as executor:
        metrics = run_bench(preset, seeds, args.out, config=config, cache_root=args.cache,
                            fresh=args.fresh, executor=executor, dev=args.dev,
                            force=args.force)
    if args.against:
        summary.restate(args.out, args.against)
    print(f"wrote {args.out}/report.md, report.html and metrics.json ({len(metrics)} metrics, "
          f"{len(seeds)} worlds)")
    return 0


def _cmd_diff(args):
    from dancebench.bench import diff

    a, b = diff.load_run(args.run_a), diff.load_run(args.run_b)
    rows = diff.compare(a, b)
    print(diff.diff_markdown(a, b, rows), end="")
    if args.out:
        print(f"wrote {diff.write_diff_html(args.out, a, b, rows)} and diff.md")
    return 0


def _cmd_compare(args):
    from dancebench.bench.compare import run_compare
    from dancebench.bench.config import load_bench_config
    from dancebench.bench.executor import make_executor

    seeds = _seeds(args, args.seeds)
    configs = [load_bench_config(path) for path in args.configs]
    with make_executor(args.scheduler, workers=args.workers) as executor:
        table = run_compare(configs, seeds=seeds, preset=args.preset, out=args.out,
                            executor=executor, cache_root=args.cache, dev=args.dev,
                            force=args.force)
    print(table)
    print(f"wrote {args.out}/compare.md")
    return 0


def _add_run_options(p):
    p.add_argument("--preset", default="default", help="smoke, default or paper")
    p.add_argument("--cache", default=".cache/bench", help="stage cache folder")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (tcp://host:8786); default a local process "
                        "pool; 'serial' runs in-process")
    p.add_argument("--workers", type=int, default=None, help="local pool size (default: cores)")
    p.add_argument("--seed", type=int, default=REPORT_FIRST,
                   help=f"first report seed (default {REPORT_FIRST}); worlds use consecutive "
                        "seeds")
    p.add_argument("--dev", action="store_true",
                   help=f"allow development seeds (< {REPORT_FIRST}) for a study; the report "
                        "then says it is not a report")


def _add_out(p, what, **kwargs):
    """``--out`` and ``--force`` of a command that writes the folder ``what``."""
    p.add_argument("--out", help=f"{what}; written aside and renamed into place when "
                                 "complete, an existing non-empty folder only with --force",
                   **kwargs)
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out whole (only a folder dancebench made, "
                        "holding a .dancebench file; never merged)")


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="dancebench",
        description="Audio-driven dance motion analysis and synthesis, benchmarked "
                    "against a simulated world (Ofli et al., ICASSP 2008).",
        epilog="Every --out folder is written aside and renamed into place when complete; an "
               "existing non-empty one is replaced only with --force, and only if dancebench "
               "made it. Ctrl-C exits 130, SIGTERM 143, and leaves it as it was "
               "(docs/outputs.md).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # `score` holds one sub-subcommand per stage: score capture, score audio, ...
    score = sub.add_parser("score", help="score a stage's output against the world's truth")
    score_sub = score.add_subparsers(dest="what", required=True, metavar="STAGE")

    p = sub.add_parser("generate", help="render a take (or write a track) of a world scenario")
    p.add_argument("scenario", help="registered scenario, e.g. random")
    p.add_argument("--preset", default="default", help="smoke, default or paper")
    p.add_argument("--seed", type=int, default=0)
    _add_out(p, "take or track directory to write", required=True)
    p.add_argument("--workers", type=int, default=None, help="render processes (default 2)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="preset override (width, n_cameras, lossless, marker_dropout, "
                        "noise_sigma, ...) or scenario option; repeatable")
    p.add_argument("--bvh", default=None, metavar="FILE",
                   help="motion-capture clip driving the `bvh` scenario (same as --set bvh=FILE)")
    p.set_defaults(func=_cmd_generate)

    p = sub.add_parser("check", help="check a take (or music track) folder against the take "
                                      "format (docs/take-format.md); exit 1 on any problem")
    p.add_argument("take", help="take or track directory (its truth/ is not opened)")
    p.add_argument("--any-body", action="store_true",
                   help="accept a body.json of any DoF count (the system expects 22)")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("analyze-audio", help="tempo, beats, onsets (and genre) of a WAV/FLAC")
    p.add_argument("audio", help="WAV or FLAC file, any rate, mono or stereo")
    _add_out(p, "folder for beats.csv, tempo.csv, onsets.npy", required=True)
    p.add_argument("--model", default=None,
                   help="genre model folder (MODEL/genre of a trained model) for genre.csv")
    p.add_argument("--figure", action="store_true", help="also write figure3.png")
    p.set_defaults(func=_cmd_analyze_audio)

    p = sub.add_parser("capture", help="track the 22 body parameters of a take from its videos")
    p.add_argument("take", help="take directory")
    _add_out(p, "directory for angles.npy, markers2d.npz, capture.json", required=True)
    p.add_argument("--tracker", choices=("apf", "triangulate"), default=None,
                   help="annealed particle filter (default) or the triangulation baseline")
    p.add_argument("--config", default=None, help="capture settings (TOML), e.g. "
                                                  "dancebench/configs/capture-default.toml")
    p.add_argument("--detections", default=None, metavar="MARKERS2D",
                   help="markers2d.npz of an earlier capture of this take (same [detector] "
                        "settings): track from it instead of decoding and detecting")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_capture)

    p = score_sub.add_parser("capture", help="tracking and marker detection metrics of a "
                                             "capture against the truth")
    p.add_argument("take", help="take directory (its truth/ is read)")
    p.add_argument("capture", help="capture output directory (angles.npy, markers2d.npz)")
    p.set_defaults(func=_cmd_score_capture)

    p = score_sub.add_parser("audio", help="beat, tempo and genre scores of an analyze-audio "
                                           "output, with librosa's tracker beside")
    p.add_argument("recording", help="take or track directory whose truth/ is read")
    p.add_argument("analysis", help="folder written by `dancebench analyze-audio`")
    p.add_argument("--model", default=None, help="trained model (its genres, for genre scores)")
    p.set_defaults(func=_cmd_score_audio)

    p = sub.add_parser("bench", help="run the whole pipeline on a preset and write the report")
    _add_run_options(p)
    p.add_argument("--worlds", type=int, default=None,
                   help="worlds of the family (default: the preset's, smoke 3, default 8, "
                        "paper 2)")
    _add_out(p, "report folder (default reports/PRESET)", default=None)
    p.add_argument("--config", default=None, help="bench config TOML (see dancebench/configs)")
    p.add_argument("--fresh", action="store_true", help="ignore the cache, rebuild every stage")
    p.add_argument("--against", default=None, metavar="RUN",
                   help="run folder or metrics.json the summary's change line compares with "
                        "(default: the newest other run of the preset beside --out)")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("compare", help="run settings side by side over seeds, with intervals")
    p.add_argument("configs", nargs="+", help="bench config TOML files; the first is the "
                                              "reference")
    _add_run_options(p)
    p.add_argument("--seeds", type=int, default=3, help="number of seeds (K)")
    _add_out(p, "folder of the comparison (default reports/compare)",
             default="reports/compare")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("gate", help="compare a multi-world metrics.json with the committed "
                                     "baseline thresholds")
    p.add_argument("metrics", help="metrics.json of a bench run")
    p.add_argument("--baseline", default="reports/baseline.json")
    p.add_argument("--update", action="store_true",
                   help="write the baseline from these metrics (thresholds from the spread "
                        "over their worlds)")
    p.add_argument("--verbose", action="store_true",
                   help="list the ungated metrics with the reason each is not gated")
    p.set_defaults(func=_cmd_gate)

    p = sub.add_parser("diff", help="two bench runs side by side: every metric, its change, "
                                     "marked where it leaves the run-to-run spread")
    p.add_argument("run_a", help="reference run: its folder or metrics.json")
    p.add_argument("run_b", help="the other run")
    p.add_argument("--out", default=None, help="also write diff.html and diff.md here")
    p.set_defaults(func=_cmd_diff)

    p = score_sub.add_parser("synthesis", help="synthesis metrics of a dance against the "
                                               "track's truth")
    p.add_argument("track", help="track (or take) directory whose truth/ is read")
    p.add_argument("synthesis", help="output directory of `dancebench synthesize`")
    p.add_argument("--model", required=True, help="the model the dance was made with")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of motion.npy")
    p.add_argument("--out", default=None, help="also write the scores to this JSON file")
    p.set_defaults(func=_cmd_score_synthesis)

    p = sub.add_parser("train", help="learn figure HMMs, figure timing and genre models "
                                     "from captured takes")
    p.add_argument("--take", action="append", required=True, help="take directory; repeatable")
    p.add_argument("--capture", action="append", required=True,
                   help="capture directory (angles.npy) of the preceding --take; repeatable")
    p.add_argument("--music", action="append", default=[], metavar="GENRE=AUDIO",
                   help="extra music of a take's genre for the genre models (WAV or FLAC); "
                        "repeatable")
    _add_out(p, "model directory to write", required=True)
    p.add_argument("--min-states", type=int, default=2, help="state sweep start (default 2)")
    p.add_argument("--max-states", type=int, default=19, help="state sweep end (default 19)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("synthesize", help="make the avatar dance to a music file")
    p.add_argument("audio", help="WAV or FLAC")
    p.add_argument("--model", required=True, help="model directory from `dancebench train`")
    _add_out(p, "directory for motion.npy, motion.bvh, timeline.csv, animation.mp4",
             required=True)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--switch", choices=("boundary", "beat"), default="beat",
                   help="genre changes switch figure at the next beat (default) or at the "
                        "next figure boundary (the paper)")
    p.add_argument("--variability", type=float, default=0.0,
                   help="draws around the state means (0 = the means)")
    p.add_argument("--no-align", action="store_true",
                   help="do not time-warp the motion's kinematic beats onto the beats")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-video", action="store_true", help="skip animation.mp4")
    p.add_argument("--azimuth", type=float, default=20.0,
                   help="video viewpoint, degrees around the dancer (0 = in front)")
    p.add_argument("--elevation", type=float, default=12.0,
                   help="video viewpoint, degrees above the horizon")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=_cmd_synthesize)

    del score_sub  # stage scorers add themselves to score_sub above
    return parser


def main(argv=None):
    """Run the command line; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "command", None) == "bench" and args.out is None:
        args.out = f"reports/{args.preset}"
    try:
        with signals_raise():
            return int(args.func(args) or 0)
    except (DancebenchError, WorldError) as err:
        print(f"dancebench {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        what = "terminated" if isinstance(err, Terminated) else "interrupted"
        print(f"dancebench {args.command}: {what}; nothing half-written was kept, an output "
              "folder keeps its previous content", file=sys.stderr)
        return 143 if isinstance(err, Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())
