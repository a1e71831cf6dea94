"""The child process of a Python plugin: ``python -m dancebench.plugins.worker JOBS.json``.

Imports the plugin once (:func:`dancebench.plugins.registry.instantiate`), warms it up
untimed (:meth:`~dancebench.plugins.base.Plugin.warm_up`; numba compilations share the
bench's lock, :mod:`dancebench.compile_lock`) and runs each job of the file, writing
``OUT/result.json`` per job: ``ok``, ``error`` (the exception,
naming the plugin), ``seconds`` and ``cpu_s`` of the call and, for a beat tracker, its
``beats`` and ``tempo_bpm``. The parent (:mod:`dancebench.plugins.run`) checks them.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from dancebench import compile_lock
from dancebench.files import atomic_write
from dancebench.plugins.base import Beats, PluginError
from dancebench.plugins.registry import PluginSpec, instantiate


def _one(plugin, stage, job):
    """Run one job; its result dict (without timing)."""
    if stage == "tracker":
        plugin.track(job["take"], job["out"], detections=job["detections"] or None)
        return {}
    from dancebench.io import load_audio

    samples, sr = load_audio(job["audio"])
    result = plugin.beats(samples, sr)
    if not isinstance(result, Beats):
        raise PluginError(plugin.name, f"beats() returned {type(result).__name__}, expected "
                                       "dancebench.plugins.Beats")
    return {"beats": np.asarray(result.times, dtype=float).ravel().tolist(),
            "tempo_bpm": None if result.tempo_bpm is None else float(result.tempo_bpm)}


def main(argv=None):
    """Run the jobs of the file named by ``argv[0]``; exit 0 unless the plugin fails to load."""
    argv = sys.argv[1:] if argv is None else argv
    doc = json.loads(Path(argv[0]).read_text())
    spec = PluginSpec(**doc["spec"])
    try:
        plugin = instantiate(spec)
        ok, why = plugin.available()
        if not ok:
            raise PluginError(spec.name, f"not available here: {why}")
    except PluginError as err:
        print(err, file=sys.stderr)
        return 2
    compile_lock.install()
    try:
        plugin.warm_up()
    except Exception:  # foreign code: the first job meets the same failure and reports it
        pass
    for job in doc["jobs"]:
        began, cpu = time.perf_counter(), time.process_time()
        try:
            result = {"ok": True, **_one(plugin, doc["stage"], job)}
        except Exception as err:  # foreign code: any failure is this job's error
            msg = str(err) if isinstance(err, PluginError) else str(
                PluginError(spec.name, f"{type(err).__name__}: {err}"))
            result = {"ok": False, "error": msg}
        result |= {"seconds": time.perf_counter() - began, "cpu_s": time.process_time() - cpu}
        atomic_write(Path(job["out"]) / "result.json", json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
