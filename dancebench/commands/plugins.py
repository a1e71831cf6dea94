"""``dancebench plugins``: what plugins are installed, and whether each can run here."""

from __future__ import annotations


def plugin_rows(commands=()):
    """One row per known plugin: stage, name, source, target, status."""
    from dancebench.plugins.registry import availability, discover

    rows = []
    for spec in discover(commands=commands):
        ok, why, in_bench = availability(spec)
        status = ("ready" + ("" if in_bench else ", runs only when named")) if ok \
            else f"not available: {why}"
        rows.append([spec.stage, spec.name, spec.source, spec.target, status])
    return rows


def cmd_plugins(args):
    """``dancebench plugins``: a table of every shipped, entry-point and config plugin."""
    from dancebench.bench.config import load_bench_config

    commands = load_bench_config(args.config).plugins if args.config else ()
    rows = plugin_rows(commands)
    header = ["stage", "name", "source", "target", "status"]
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(4)]
    for r in [header, *rows]:
        print("  ".join(str(c).ljust(w) for c, w in zip(r[:4], widths, strict=True)) + "  "
              + str(r[4]))
    return 0
