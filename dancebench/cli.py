"""The ``dancebench`` command line: one subcommand per stage (see ``dancebench -h``).

Each subcommand is a ``cmd_*`` function of :mod:`dancebench.commands` (the application
layer) taking the parsed arguments, imported when it runs. Numbers on the command line
are checked when parsed (finite, in range). Errors derived from
:class:`~dancebench.errors.DancebenchError` (and the world's), and operating-system
errors on a file, are printed as one line and exit 2 (``--debug`` adds the traceback);
any other exception is a bug: its traceback is printed with a line asking for a report,
exit 70.
Ctrl-C exits 130 and SIGTERM 143 (:func:`dancebench.outdir.signals_raise`); every
output folder follows the contract of :class:`dancebench.outdir.OutputDir`
(docs/outputs.md).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import traceback

from dancebench.bench.seeds import REPORT_FIRST
from dancebench.errors import DancebenchError
from dancebench.outdir import Terminated, signals_raise
from synth_data.errors import WorldError

#: Where a bug (an error that is not the user's) is to be reported.
REPORT_TO = "the dancebench issue tracker (`issues`), with the command and this traceback"


def _number(kind, low=None, *, above=False):
    """An argparse type: a finite ``kind`` (int or float) at or above ``low``.

    Parsed up front, so a bad ``--workers``/``--seed``/``--fps`` is a usage error (exit 2,
    naming the option and the value) before any work.
    """
    bound = "" if low is None else f" {'>' if above else '>='} {low:g}"
    what = "a whole number" if kind is int else "a finite number"

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}{bound}") from None
        if not math.isfinite(value) or (low is not None and (
                value <= low if above else value < low)):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}{bound}")
        return value
    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


COUNT = _number(int, 1)
SEED = _number(int, 0)
FPS = _number(float, 0, above=True)
REAL = _number(float)


def _add_run_options(p):
    p.add_argument("--preset", default="default", help="smoke, default or paper")
    p.add_argument("--cache", default=".cache/bench", help="stage cache folder")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (tcp://host:8786); default a local process "
                        "pool; 'serial' runs in-process")
    p.add_argument("--workers", type=COUNT, default=None, help="local pool size (default: cores)")
    p.add_argument("--seed", type=SEED, default=REPORT_FIRST,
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


def _add_allow_outside(p):
    p.add_argument("--allow-outside", action="store_true",
                   help="read files that symbolic links in a take lead to outside it "
                        "(refused by default)")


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
    p.add_argument("--seed", type=SEED, default=0)
    _add_out(p, "take or track directory to write", required=True)
    p.add_argument("--workers", type=COUNT, default=None, help="render processes (default 2)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="preset override (width, n_cameras, lossless, marker_dropout, "
                        "noise_sigma, ...) or scenario option; repeatable")
    p.add_argument("--bvh", default=None, metavar="FILE",
                   help="motion-capture clip driving the `bvh` scenario (same as --set bvh=FILE)")
    p.add_argument("--skeleton", default=None, choices=("auto", "cmu", "bandai", "mixamo"),
                   help="the --bvh file's skeleton, for its joint map (default auto: picked "
                        "by the joint names; docs/bvh.md)")
    p.add_argument("--joint-map", default=None, metavar="MAP.toml",
                   help="a user joint map for the --bvh file: body joint = BVH joint "
                        "(docs/bvh.md); overrides --skeleton")
    p.set_defaults(func="world:cmd_generate")

    p = sub.add_parser("check", help="check a take (or music track) folder against the take "
                                      "format (docs/take-format.md); exit 1 on any problem")
    p.add_argument("take", help="take or track directory (its truth/ is not opened)")
    p.add_argument("--any-body", action="store_true",
                   help="accept a body.json of any DoF count (the system expects 22)")
    _add_allow_outside(p)
    p.set_defaults(func="world:cmd_check")

    p = sub.add_parser("analyze-audio", help="tempo, beats, onsets (and genre) of a recording")
    p.add_argument("audio", help="sound file (WAV, FLAC, OGG, MP3, AIFF, ...) or any file "
                                 "with an audio stream ffmpeg decodes (m4a, mp4, ...)")
    _add_out(p, "folder for beats.csv, tempo.csv, onsets.npy", required=True)
    p.add_argument("--model", default=None,
                   help="genre model folder (MODEL/genre of a trained model) for genre.csv")
    p.add_argument("--figure", action="store_true", help="also write figure3.png")
    p.set_defaults(func="audio:cmd_analyze_audio")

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
    p.add_argument("--cameras", default=None, metavar="FILE",
                   help="cameras.toml to capture on instead of the take's (e.g. from "
                        "`dancebench calibrate`)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_allow_outside(p)
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when the track is lost (most frames held or far from their "
                        "detections; capture.json's quality.warning says so either way)")
    p.set_defaults(func="capture:cmd_capture")

    p = sub.add_parser("calibrate", help="calibrate the rig from the take's ChArUco videos "
                                         "(calib/)")
    p.add_argument("take", help="take directory with calib/board.toml and calib/camNN.*")
    p.add_argument("--out", required=True, help="cameras.toml to write (atomically)")
    p.set_defaults(func="calibrate:cmd_calibrate")

    p = score_sub.add_parser("calibration", help="an estimated cameras.toml against the "
                                                 "world's rig")
    p.add_argument("take", help="take directory (its truth/cameras.toml is read)")
    p.add_argument("cameras", help="estimated cameras.toml")
    p.add_argument("--out", default=None, help="metrics JSON to write")
    p.set_defaults(func="calibrate:cmd_score_calibration")

    p = score_sub.add_parser("capture", help="tracking and marker detection metrics of a "
                                             "capture against the truth")
    p.add_argument("take", help="take directory (its truth/ is read)")
    p.add_argument("capture", help="capture output directory (angles.npy, markers2d.npz)")
    p.set_defaults(func="capture:cmd_score_capture")

    p = score_sub.add_parser("audio", help="beat, tempo and genre scores of an analyze-audio "
                                           "output, with librosa's tracker beside")
    p.add_argument("recording", help="take or track directory whose truth/ is read")
    p.add_argument("analysis", help="folder written by `dancebench analyze-audio`")
    p.add_argument("--model", default=None, help="trained model (its genres, for genre scores)")
    p.set_defaults(func="audio:cmd_score_audio")

    p = sub.add_parser("bench", help="run the whole pipeline on a preset and write the report")
    _add_run_options(p)
    p.add_argument("--worlds", type=COUNT, default=None,
                   help="worlds of the family (default: the preset's, smoke 3, default 8, "
                        "paper 2)")
    _add_out(p, "report folder (default reports/PRESET)", default=None)
    p.add_argument("--config", default=None, help="bench config TOML (see dancebench/configs)")
    p.add_argument("--fresh", action="store_true", help="ignore the cache, rebuild every stage")
    p.add_argument("--against", default=None, metavar="RUN",
                   help="run folder or metrics.json the summary's change line compares with "
                        "(default: the newest other run of the preset beside --out)")
    p.set_defaults(func="bench:cmd_bench")

    p = sub.add_parser("compare", help="run settings side by side over seeds, with intervals")
    p.add_argument("configs", nargs="+", help="bench config TOML files (the first is the "
                                              "reference) and plugin names (dancebench "
                                              "plugins), each a column against ours")
    _add_run_options(p)
    p.add_argument("--seeds", type=COUNT, default=3, help="number of seeds (K)")
    _add_out(p, "folder of the comparison (default reports/compare)",
             default="reports/compare")
    p.set_defaults(func="bench:cmd_compare")

    p = sub.add_parser("plugins", help="list the installed trackers, beat trackers, genre "
                                        "classifiers and dance models (docs/plugins.md)")
    p.add_argument("--config", default=None, help="bench config TOML whose command-template "
                                                  "plugins to list too")
    p.set_defaults(func="plugins:cmd_plugins")

    p = sub.add_parser("gate", help="compare a multi-world metrics.json with the committed "
                                     "baseline thresholds")
    p.add_argument("metrics", help="metrics.json of a bench run")
    p.add_argument("--baseline", default="reports/baseline.json")
    p.add_argument("--update", action="store_true",
                   help="write the baseline from these metrics (thresholds from the spread "
                        "over their worlds)")
    p.add_argument("--verbose", action="store_true",
                   help="list the ungated metrics with the reason each is not gated")
    p.set_defaults(func="bench:cmd_gate")

    p = sub.add_parser("diff", help="two bench runs side by side: every metric, its change, "
                                     "marked where it leaves the run-to-run spread")
    p.add_argument("run_a", help="reference run: its folder or metrics.json")
    p.add_argument("run_b", help="the other run")
    p.add_argument("--out", default=None, help="also write diff.html and diff.md here")
    p.set_defaults(func="bench:cmd_diff")

    p = score_sub.add_parser("synthesis", help="synthesis metrics of a dance against the "
                                               "track's truth")
    p.add_argument("track", help="track (or take) directory whose truth/ is read")
    p.add_argument("synthesis", help="output directory of `dancebench synthesize`")
    p.add_argument("--model", required=True, help="the model the dance was made with")
    p.add_argument("--fps", type=FPS, default=30.0, help="frame rate of motion.npy")
    p.add_argument("--out", default=None, help="also write the scores to this JSON file")
    p.set_defaults(func="motion:cmd_score_synthesis")

    p = sub.add_parser("train", help="learn figure HMMs, figure timing and genre models "
                                     "from captured takes")
    p.add_argument("--take", action="append", required=True, help="take directory; repeatable")
    p.add_argument("--capture", action="append", required=True,
                   help="capture directory (angles.npy) of the preceding --take; repeatable")
    p.add_argument("--music", action="append", default=[], metavar="GENRE=AUDIO",
                   help="extra music of a take's genre for the genre models (WAV or FLAC); "
                        "repeatable")
    _add_out(p, "model directory to write", required=True)
    _add_allow_outside(p)
    p.add_argument("--min-states", type=COUNT, default=2, help="state sweep start (default 2)")
    p.add_argument("--max-states", type=COUNT, default=19, help="state sweep end (default 19)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func="motion:cmd_train")

    p = sub.add_parser("synthesize", help="make the avatar dance to a music file")
    p.add_argument("audio", help="WAV or FLAC")
    p.add_argument("--model", required=True, help="model directory from `dancebench train`")
    _add_out(p, "directory for motion.npy, motion.bvh, timeline.csv, animation.mp4",
             required=True)
    p.add_argument("--fps", type=FPS, default=30.0)
    p.add_argument("--switch", choices=("boundary", "beat"), default="beat",
                   help="genre changes switch figure at the next beat (default) or at the "
                        "next figure boundary (the paper)")
    p.add_argument("--variability", type=_number(float, 0), default=0.0,
                   help="draws around the state means (0 = the means)")
    p.add_argument("--no-align", action="store_true",
                   help="do not time-warp the motion's kinematic beats onto the beats")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--no-video", action="store_true", help="skip animation.mp4")
    p.add_argument("--azimuth", type=REAL, default=20.0,
                   help="video viewpoint, degrees around the dancer (0 = in front)")
    p.add_argument("--elevation", type=REAL, default=12.0,
                   help="video viewpoint, degrees above the horizon")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func="motion:cmd_synthesize")

    del score_sub  # stage scorers add themselves to score_sub above
    return parser


def _add_debug(parser):
    """``--debug`` on the top parser and on every subcommand (before or after its name)."""
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of an error too (for a bug report)")
    stack = [parser]
    while stack:
        for action in stack.pop()._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    sub.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                                     help=argparse.SUPPRESS)
                    stack.append(sub)


def _os_error(err):
    """One line for an operating-system error on a file: what failed, where, what to do."""
    where = " -> ".join(str(f) for f in (err.filename, err.filename2) if f is not None)
    return (f"{where or 'a file'}: {err.strerror or err}; check that the path exists, is of "
            "the right kind and that you may read it (inputs) or write beside it (outputs)")


def main(argv=None):
    """Run the command line; returns the exit code.

    Exit codes: 0 done; 1 a check or gate that ran and failed; 2 a user error (one line
    naming the file, key or value and what to do; ``--debug`` adds the traceback); 70 a
    bug in dancebench (the traceback and where to report it); 130 Ctrl-C; 143 SIGTERM.
    """
    parser = _build_parser()
    _add_debug(parser)
    args = parser.parse_args(argv)
    if getattr(args, "command", None) == "bench" and args.out is None:
        args.out = f"reports/{args.preset}"
    module, _, name = args.func.partition(":")
    try:
        with signals_raise():
            # Each command's module is imported only when it runs: start-up time
            # (`dancebench -h` and one command load only what that command needs).
            command = getattr(importlib.import_module(f"dancebench.commands.{module}"), name)
            return int(command(args) or 0)
    except (DancebenchError, WorldError, OSError, MemoryError) as err:
        if args.debug:
            traceback.print_exc()
        text = (_os_error(err) if isinstance(err, OSError) else "out of memory; try a smaller "
                "preset or --workers 1" if isinstance(err, MemoryError) else str(err))
        print(f"dancebench {args.command}: error: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        what = "terminated" if isinstance(err, Terminated) else "interrupted"
        print(f"dancebench {args.command}: {what}; nothing half-written was kept, an output "
              "folder keeps its previous content", file=sys.stderr)
        return 143 if isinstance(err, Terminated) else 130
    except Exception:
        traceback.print_exc()
        print(f"dancebench {args.command}: internal error: this is a bug in dancebench, not "
              f"in your input; please report it to {REPORT_TO}", file=sys.stderr)
        return 70


if __name__ == "__main__":
    sys.exit(main())
