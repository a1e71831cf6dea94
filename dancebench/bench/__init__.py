"""The end-to-end benchmark: pipeline, stage cache, executors, report, gates and comparisons.

- :mod:`dancebench.bench.executor` -- run independent units on a local process pool or
  a Dask distributed cluster, with identical results.
- :mod:`dancebench.bench.cache` -- content-addressed stage outputs, verified on reuse.
- :mod:`dancebench.bench.pipeline` -- generate -> capture -> audio -> train -> synthesise
  -> score on a preset.
- :mod:`dancebench.bench.report` -- ``report.md``, ``report.html`` and ``metrics.json``.
- :mod:`dancebench.bench.gate` -- regression gates against a committed baseline
  (:mod:`~dancebench.bench.baseline` makes its thresholds, :mod:`~dancebench.bench.gate_rules`
  says what is gated).
- :mod:`dancebench.bench.compare` -- settings over seeds, with intervals and paired tests.
"""
