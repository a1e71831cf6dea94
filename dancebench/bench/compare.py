"""Compare settings over seeds: means with 95 % intervals and paired differences.

Each configuration is run on the same K worlds (report seeds,
:mod:`dancebench.bench.seeds`; one world of the preset's card per seed), so configuration
B is compared with the reference A (the first one) seed by seed: the paired difference
``B - A`` has a mean, a Student-t 95 % interval and a two-sided paired t-test p-value;
the difference is called significant when the interval excludes zero (equivalently
p < 0.05). With one seed no interval exists and none is printed. Identical values on
every seed give a zero-width interval and are reported as not significant.

- :func:`summarise` -- mean and interval of one metric over seeds.
- :func:`paired` -- paired difference of two configurations on one metric.
- :func:`compare_table` -- the side-by-side text table of every metric.
- :func:`plugin_view` -- a plugin's metrics in the place of ours, for its column.

A plugin name may stand beside the configuration files (``dancebench compare
reference.toml essentia``): its column holds the plugin's scores on the reference
configuration's runs under our metric names -- a beat tracker's in place of our beat
tracker's (``audio.S.K``), a tracker's in place of the APF's (``tracking.S.apf.K``) --
so the paired differences read plugin against ours, seed by seed. Metrics the plugin
has no counterpart of are ``n/a`` in its column.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from dancebench.bench.executor import Executor
from dancebench.bench.pipeline import run_bench
from dancebench.bench.seeds import check_report_seeds
from dancebench.errors import InputError
from dancebench.outdir import OutputDir, check_name

CONFIDENCE = 0.95


def summarise(values):
    """Mean and half-width of the 95 % t-interval of ``values`` (NaN half-width for n < 2)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    if v.size < 2:
        return float(v.mean()), math.nan
    half = stats.t.ppf(0.5 + CONFIDENCE / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size)
    return float(v.mean()), float(half)


def paired(reference, other):
    """Paired difference ``other - reference`` over seeds.

    Returns
    -------
    result : dict
        ``mean``, ``half_width`` (95 %), ``p`` (paired t-test) and ``significant``.
    """
    a, b = np.asarray(reference, dtype=float), np.asarray(other, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = b[ok] - a[ok]
    mean, half = summarise(d)
    if d.size < 2:
        return {"mean": mean, "half_width": half, "p": math.nan, "significant": False}
    if np.allclose(d, d[0]):
        p = 0.0 if d[0] != 0 else 1.0
        return {"mean": mean, "half_width": 0.0, "p": p, "significant": bool(d[0] != 0)}
    p = float(stats.ttest_rel(b[ok], a[ok]).pvalue)
    return {"mean": mean, "half_width": half, "p": p, "significant": p < 1 - CONFIDENCE}


def _cell(mean, half):
    if not math.isfinite(mean):
        return "n/a"
    return f"{mean:.4g}" if not math.isfinite(half) else f"{mean:.4g} ± {half:.2g}"


def compare_table(names, runs):
    """Side-by-side table of every metric.

    Parameters
    ----------
    names : list of str
        Configuration names; the first is the reference.
    runs : list of list of dict
        ``runs[i][k]`` is the flat metrics of configuration ``i`` on seed ``k``.

    Returns
    -------
    table : str
        Markdown table: per metric the mean ± 95 % half-width of every configuration and,
        for each other configuration, the paired difference with ``*`` when significant.
    """
    metrics = sorted({m for cfg in runs for seed in cfg for m, v in seed.items()
                      if isinstance(v, int | float)})
    head = ["metric"] + list(names) + [f"{n} - {names[0]}" for n in names[1:]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m in metrics:
        series = [[seed.get(m, math.nan) for seed in cfg] for cfg in runs]
        cells = [_cell(*summarise(s)) for s in series]
        for s in series[1:]:
            d = paired(series[0], s)
            cells.append(_cell(d["mean"], d["half_width"]) + (" *" if d["significant"] else ""))
        lines.append("| " + " | ".join([m] + cells) + " |")
    return "\n".join(lines)


def plugin_view(metrics, name, stage):
    """``name``'s metrics renamed to ours (module docstring); the others dropped."""
    out = {}
    for key, value in metrics.items():
        parts = key.split(".")
        if len(parts) != 4 or parts[2] != name:
            continue
        if stage == "beat_tracker" and parts[0] == "audio":
            out[f"audio.{parts[1]}.{parts[3]}"] = value
        elif stage == "tracker" and parts[0] == "tracking":
            out[f"tracking.{parts[1]}.apf.{parts[3]}"] = value
    return out


def _bench_unit(args):
    """One (configuration, seed) bench run in a worker; returns its flat metrics."""
    preset, seed, config, out, cache_root, dev, plugins = args

    with Executor("serial", progress=False) as serial:
        return run_bench(preset, [seed], out, config=config, cache_root=cache_root,
                         executor=serial, say=lambda msg: None, paper=False, dev=dev,
                         plugins=plugins)


def run_compare(configs, *, seeds, preset, out, executor, cache_root=".cache/bench",
                dev=False, force=False, plugins=()):
    """Run every configuration on the same seeds and tabulate the metrics.

    Parameters
    ----------
    configs : list of BenchConfig
        The first is the reference of the paired differences.
    seeds : sequence of int
        Report seeds, one world each (development seeds only with ``dev``).
    preset : str
    out : path-like
        Folder for the per-run reports ``NAME/seedS/`` and ``compare.md``, written whole
        when every run is done (:class:`dancebench.outdir.OutputDir`).
    executor : dancebench.bench.executor.Executor
        Runs the (configuration, seed) units.
    cache_root : path-like
        Shared stage cache: configurations with equal world settings share the takes.
    dev : bool
        Accept development seeds (a study while tuning, never a report).
    force : bool
        Replace an existing non-empty ``out`` (one dancebench made) whole.
    plugins : sequence of str
        Plugin names, each a column beside the configurations (module docstring); the
        runs then run only these plugins. An unknown name is refused before any run.

    Returns
    -------
    table : str
        The markdown table (also written to ``OUT/compare.md``).
    """
    from dancebench.plugins.registry import find

    check_report_seeds(seeds, allow_dev=dev)
    names = [check_name(c.name, "configuration name") for c in configs]
    names += [check_name(p, "plugin name") for p in plugins]
    if len(set(names)) != len(names):
        raise InputError(f"configuration and plugin names must differ to be compared: {names}")
    specs = [find(p, commands=configs[0].plugins) for p in plugins]
    only = set(plugins) if plugins else None
    target = OutputDir(out, force=force, what="comparison", inputs=[cache_root])
    with target as folder:
        units = [(preset, seed, cfg, str(folder / cfg.name / f"seed{seed}"), str(cache_root),
                  dev, only) for cfg in configs for seed in seeds]
        flat = executor.map(_bench_unit, units, desc="compare")
        flat += [plugin_view(m, spec.name, spec.stage) for spec in specs
                 for m in flat[:len(seeds)]]
        table = _write_compare(folder, names, flat, len(seeds), preset, seeds, dev)
    return table


def _write_compare(folder, names, flat, k, preset, seeds, dev):
    """Tabulate the flat metrics of every (configuration, seed) run into ``compare.md``."""
    runs = [flat[i * k:(i + 1) * k] for i in range(len(names))]
    table = compare_table(names, runs)
    what = "development seeds, not a report" if dev else "report seeds"
    head = (f"# dancebench compare: preset {preset}, seeds {list(seeds)} ({what})\n\n"
            f"Mean ± 95 % t-interval half-width over seeds; differences are paired by seed "
            f"against {names[0]}; * marks p < 0.05 (paired t-test).\n\n")
    (folder / "compare.md").write_text(head + table + "\n")
    return table
