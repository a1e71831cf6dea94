"""The bench's plugin stage: every installed tracker and beat tracker beside ours.

After the capture and audio stages, :func:`plan` picks the plugins a bench runs (every
available one of :func:`dancebench.plugins.registry.discover`, those a bench config's
command templates add, and any named with ``only``), and :func:`plugin_unit` runs one
plugin on one world's recordings in a cache entry (:mod:`dancebench.plugins.run`): a
tracker on the test takes, from the APF capture's ``markers2d.npz``; a beat tracker on
the audio of every recording our beat tracker analyses. The entry holds one folder per
recording and ``outcomes.json`` (each recording's :class:`~dancebench.plugins.base.Outcome`):
a plugin that fails leaves its error there and costs nothing else. A tracker's folder
gets the ``capture.json`` the tracking scores read (its CPU frame rate; no held frames).

A unit is one plugin on up to :data:`WORLDS_PER_UNIT` worlds, run in one child process:
a plugin's imports and warm-up (numba kernels of librosa and aniposelib) cost seconds,
once per child, against a fraction of a second per recording.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import tempfile
from pathlib import Path

from dancebench.bench.cache import StageCache
from dancebench.files import atomic_write
from dancebench.plugins.base import PluginError
from dancebench.plugins.registry import PluginSpec, availability, discover
from dancebench.plugins.run import run_beat_trackers, run_trackers

#: Stages the bench runs plugins of, and names a plugin may not take (ours).
BENCH_STAGES = ("tracker", "beat_tracker")
RESERVED = {"apf", "triangulate", "ours"}
#: Worlds one plugin unit (one child process) runs; a plugin's worlds split evenly.
WORLDS_PER_UNIT = 5


def plan(commands=(), only=None):
    """The plugins a bench runs and those it skips.

    Parameters
    ----------
    commands : sequence of PluginSpec
        A bench config's command-template plugins.
    only : collection of str, optional
        Run these plugins even if not run by default (``in_bench`` False), and no others.

    Returns
    -------
    run : list of PluginSpec
    skipped : dict
        ``{name: why}`` of the known plugins not run.
    """
    run, skipped = [], {}
    for spec in [s for st in BENCH_STAGES for s in discover(st, commands=commands)]:
        if only is not None and spec.name not in only:
            continue
        if spec.name in RESERVED:
            skipped[spec.name] = str(PluginError(spec.name, "the name is one of ours"))
            continue
        ok, why, in_bench = availability(spec)
        if not ok:
            skipped[spec.name] = why
        elif not in_bench and only is None:
            skipped[spec.name] = "runs only when named (dancebench compare NAME)"
        else:
            run.append(spec)
    return run, skipped


def plugin_jobs(spec, preset, keys, label, rec, cache):
    """The jobs of one plugin on one world, and the cache keys they depend on.

    ``keys`` are the pipeline's ``{(stage, world label, subject): cache key}``; a
    tracker's jobs are the preset's test takes, a beat tracker's every recording the
    audio stage analysed.
    """
    import soundfile

    jobs, inputs = [], []
    if spec.stage == "tracker":
        for s in (s for s in preset.takes if s.endswith("-test")):
            capture = keys["capture", label, (s, "apf")]
            info = json.loads((Path(rec[s]) / "take.json").read_text())
            body = json.loads((Path(rec[s]) / "body.json").read_text())
            jobs.append({"subject": s, "take": str(rec[s]), "n_frames": info["n_frames"],
                         "n_dof": len(body["dofs"]),
                         "detections": str(cache.path("capture", capture) / "markers2d.npz")})
            inputs.append([keys["generate", label, s], capture])
        return jobs, inputs
    for s in rec:
        if ("audio", label, s) in keys:
            audio = Path(rec[s]) / "audio.wav"
            jobs.append({"subject": s, "audio": str(audio),
                         "duration_s": float(soundfile.info(str(audio)).duration)})
            inputs.append(keys["generate", label, s])
    return jobs, inputs


def plugin_unit(args):
    """One plugin on several worlds' recordings; returns ``[(entry, reused)]`` per world.

    ``args`` is ``(cache_root, fresh, spec dict, [(key, jobs), ...])``, one pair per world.
    Every world keeps its own cache entry, but the worlds still to build run in one child
    process (:mod:`dancebench.plugins.run`), which imports and warms the plugin once for
    all of them; each world's outputs then move into its entry.
    """
    cache_root, fresh, spec, worlds = args
    spec = PluginSpec(**spec)
    cache = StageCache(cache_root, fresh=fresh)
    done = {}  # world index -> (scratch folder, outcomes) of the shared child run
    with tempfile.TemporaryDirectory(prefix="plugins-") as scratch:

        def run_pending(first):
            pending = [i for i in range(first, len(worlds)) if i == first or (
                i not in done and (fresh or not cache.path("plugins", worlds[i][0]).exists()))]
            jobs = [dict(job, out=str(Path(scratch, str(i), job["subject"])))
                    for i in pending for job in worlds[i][1]]
            runner = run_trackers if spec.stage == "tracker" else run_beat_trackers
            outcomes = iter(runner(spec, jobs) if jobs else [])
            for i in pending:
                done[i] = [next(outcomes) for _ in worlds[i][1]]

        def builder(i):
            def build(d):
                if i not in done:
                    run_pending(i)
                for job in worlds[i][1]:
                    shutil.move(Path(scratch, str(i), job["subject"]), d / job["subject"])
                _write_outcomes(spec, d, worlds[i][1], done[i])
            return build

        out = []
        for i, (key, _) in enumerate(worlds):
            cache.hits.clear()
            entry = cache.run("plugins", key, builder(i))
            out.append((entry, bool(cache.hits)))
    return out


def _write_outcomes(spec, d, jobs, outcomes):
    """A world's ``outcomes.json`` and, per tracked take, the ``capture.json`` scores read."""
    doc = {}
    for job, outcome in zip(jobs, outcomes, strict=True):
        doc[job["subject"]] = dataclasses.asdict(outcome)
        if spec.stage == "tracker" and outcome.ok:
            fps = job["n_frames"] / max(outcome.cpu_s, 1e-9)
            atomic_write(d / job["subject"] / "capture.json", json.dumps(
                {"status": "complete", "tracker": spec.name, "plugin": spec.to_dict(),
                 "held_frames": [], "timing": {"track_fps_cpu": fps,
                                               "track_cpu_s": outcome.cpu_s}}))
    atomic_write(d / "outcomes.json", json.dumps(doc, indent=1))
