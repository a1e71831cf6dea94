"""Take commands: ``generate`` a take or track of the world, ``check`` one against the format.

Each function takes the parsed arguments of its subcommand (:mod:`dancebench.cli`).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2

from dancebench.errors import InputError
from dancebench.io import check_take
from synth_data import scenarios


def parse_overrides(pairs):
    """``key=value`` strings to a dict; values parsed as JSON when they are JSON."""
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


def cmd_generate(args):
    """``dancebench generate``: a take or track of a world scenario."""
    options = parse_overrides(args.set)
    for key in ("bvh", "skeleton", "joint_map"):
        if getattr(args, key, None) is not None:
            options[key] = getattr(args, key)
    if args.scenario != "bvh" and {"skeleton", "joint_map"} & set(options):
        raise InputError("--skeleton and --joint-map apply to the bvh scenario only "
                         f"(dancebench generate bvh --bvh FILE), not {args.scenario!r}")
    out = scenarios.generate(args.scenario, preset=args.preset, seed=args.seed, out=args.out,
                             force=args.force, workers=args.workers, **options)
    # the world's record of how it made the take (truth/, the world's own folder)
    world = Path(out) / "truth" / "world.json"
    retargeted = json.loads(world.read_text())["config"].get("bvh_retarget") if (
        world.is_file()) else None
    if retargeted:
        print(f"retargeted: {retargeted}")
    print(f"wrote {out}")
    return 0


def cmd_check(args):
    """``dancebench check``: a take or track folder against the take format (exit 1: a problem)."""
    if not Path(args.take).is_dir():
        raise InputError(f"{args.take}: no such folder; expected a take or music track "
                         "directory")
    # a video OpenCV cannot open is reported as a problem line; its own log would repeat it
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    checks = check_take(args.take, n_dof=None if args.any_body else 22,
                        allow_outside=args.allow_outside)
    for check in checks:
        print(check)
    problems = sum(c.status == "problem" for c in checks)
    print(f"{args.take}: " + (f"{problems} of {len(checks)} checks found a problem"
                              if problems else f"follows the take format ({len(checks)} checks)"))
    return 1 if problems else 0
