"""The harness's commands: ``bench``, ``compare``, ``gate`` and ``diff``.

Each function takes the parsed arguments of its subcommand (:mod:`dancebench.cli`).
"""

from __future__ import annotations

from dancebench.bench import baseline as bench_baseline
from dancebench.bench import diff, gate
from dancebench.bench.compare import run_compare
from dancebench.bench.config import BenchConfig, get_bench_preset, load_bench_config
from dancebench.bench.executor import make_executor
from dancebench.bench.pipeline import run_bench
from dancebench.bench.seeds import check_report_seeds
from dancebench.errors import InputError


def seeds_of(args, n):
    """The seeds of ``n`` worlds from ``--seed``; development seeds only with ``--dev``."""
    seeds = list(range(args.seed, args.seed + n)) if n >= 1 else []
    if not seeds:
        raise InputError(f"--worlds/--seeds {n}: expected a whole number >= 1")
    check_report_seeds(seeds, allow_dev=args.dev)
    return seeds


def cmd_bench(args):
    """``dancebench bench``: the whole pipeline over the preset's worlds, and its report."""
    preset = get_bench_preset(args.preset)
    seeds = seeds_of(args, preset.worlds if args.worlds is None else args.worlds)
    config = load_bench_config(args.config) if args.config else BenchConfig()
    if args.dev:
        print("development seeds, not a report")
    if args.against:
        diff.load_run(args.against)  # a bad --against fails before the bench runs
    with make_executor(args.scheduler, workers=args.workers) as executor:
        metrics = run_bench(preset, seeds, args.out, config=config, cache_root=args.cache,
                            fresh=args.fresh, executor=executor, dev=args.dev,
                            force=args.force, against=args.against)
    print(f"wrote {args.out}/report.md, report.html and metrics.json ({len(metrics)} metrics, "
          f"{len(seeds)} worlds)")
    return 0


def cmd_diff(args):
    """``dancebench diff``: two bench runs side by side, every metric and its change."""
    a, b = diff.load_run(args.run_a), diff.load_run(args.run_b)
    rows = diff.compare(a, b)
    print(diff.diff_markdown(a, b, rows), end="")
    if args.out:
        print(f"wrote {diff.write_diff_html(args.out, a, b, rows)} and diff.md")
    return 0


def cmd_compare(args):
    """``dancebench compare``: settings side by side over seeds."""
    from pathlib import Path

    seeds = seeds_of(args, args.seeds)
    files = [a for a in args.configs if a.endswith(".toml") or Path(a).exists()]
    plugins = [a for a in args.configs if a not in files]
    configs = [load_bench_config(path) for path in files] or [BenchConfig(name="reference")]
    with make_executor(args.scheduler, workers=args.workers) as executor:
        table = run_compare(configs, seeds=seeds, preset=args.preset, out=args.out,
                            executor=executor, cache_root=args.cache, dev=args.dev,
                            force=args.force, plugins=plugins)
    print(table)
    print(f"wrote {args.out}/compare.md")
    return 0


def cmd_gate(args):
    """``dancebench gate``: a run against the baseline (exit 1 on a regression), or ``--update``."""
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
