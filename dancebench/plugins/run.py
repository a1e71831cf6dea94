"""Running plugins: each in its own process, with a timeout, its outputs checked.

A plugin is foreign code: it may hang, crash or write garbage, and none of that may cost
the rest of a run. So every plugin runs in a child process:

- a **Python plugin** runs all its jobs (the takes or clips of one world) in one child,
  ``python -m dancebench.plugins.worker JOBS.json``, which imports it once and writes each
  job's ``result.json`` (an exception of one job is that job's error); the child's
  timeout is the plugin's ``timeout_s`` per job;
- a **command plugin** runs once per job, its template filled in
  (:mod:`dancebench.plugins.registry`), with ``timeout_s`` each.

A child that outlives its timeout is killed with its process group. Then the parent
checks what each job left (:mod:`dancebench.plugins.base`): a tracker's ``angles.npy``
must have the take's frame count and the body's DoF and be finite; beat times finite,
increasing, within the clip. Every failure becomes the job's
:class:`~dancebench.plugins.base.Outcome` with an error naming the plugin; the other
jobs, and the other plugins, keep their results.

:func:`run_trackers` and :func:`run_beat_trackers` offer this per stage.
"""

from __future__ import annotations

import json
import os
import resource
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from dancebench.plugins.base import (
    Beats,
    Outcome,
    PluginError,
    check_angles,
    check_beats,
    load_array,
)


def _children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run_child(name, argv, timeout_s, *, cwd=None):
    """Run ``argv`` in its own process group; returns ``(seconds, cpu_s)``.

    Raises PluginError naming ``name`` on a missing command, a timeout or a non-zero exit.
    """
    began, cpu = time.perf_counter(), _children_cpu()
    try:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                stdin=subprocess.DEVNULL, cwd=cwd, start_new_session=True)
    except FileNotFoundError:
        raise PluginError(name, f"command {argv[0]!r} not found (is it on PATH?)") from None
    except OSError as err:
        raise PluginError(name, f"command {argv[0]!r} could not start: {err}") from None
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise PluginError(name, f"timed out after {timeout_s:g} s (killed)") from None
    if proc.returncode != 0:
        tail = err.decode(errors="replace").strip().splitlines()[-3:]
        how = (f"was killed by signal {-proc.returncode}" if proc.returncode < 0
               else f"exited with code {proc.returncode}")
        raise PluginError(name, f"{how}" + (f": {' / '.join(tail)}" if tail else ""))
    return time.perf_counter() - began, _children_cpu() - cpu


def _failed(name, jobs, err):
    return [Outcome(name, False, str(err) if isinstance(err, PluginError)
                    else str(PluginError(name, str(err)))) for _ in jobs]


def _python_batch(spec, stage, jobs):
    """Run a Python plugin's jobs in one worker child; per-job result dicts or an error."""
    for job in jobs:
        Path(job["out"]).mkdir(parents=True, exist_ok=True)
    jobfile = Path(jobs[0]["out"]).parent / f".{spec.name}.jobs.json"
    jobfile.write_text(json.dumps({"spec": spec.to_dict(), "stage": stage, "jobs": jobs}))
    try:
        _run_child(spec.name, [sys.executable, "-m", "dancebench.plugins.worker", str(jobfile)],
                   spec.timeout_s * len(jobs))
    except PluginError as err:
        done = [Path(j["out"]) / "result.json" for j in jobs]
        return [json.loads(p.read_text()) if p.exists() else {"ok": False, "error": str(err)}
                for p in done]
    finally:
        jobfile.unlink(missing_ok=True)
    results = []
    for job in jobs:
        path = Path(job["out"]) / "result.json"
        results.append(json.loads(path.read_text()) if path.exists() else
                       {"ok": False, "error": str(PluginError(spec.name, "wrote no result"))})
    return results


def _command_job(spec, job):
    """Run one job of a command plugin; its result dict."""
    words = [w.format(**{k: str(v) for k, v in job.items()}) for w in shlex.split(spec.target)]
    Path(job["out"]).mkdir(parents=True, exist_ok=True)
    try:
        seconds, cpu = _run_child(spec.name, words, spec.timeout_s)
    except PluginError as err:
        return {"ok": False, "error": str(err)}
    return {"ok": True, "seconds": seconds, "cpu_s": cpu}


def _results(spec, stage, jobs):
    if spec.is_command:
        return [_command_job(spec, job) for job in jobs]
    return _python_batch(spec, stage, jobs)


def run_trackers(spec, jobs):
    """Run a tracker plugin on takes and check each ``angles.npy``.

    Parameters
    ----------
    spec : dancebench.plugins.registry.PluginSpec
    jobs : list of dict
        ``take`` (folder), ``out`` (folder, created), ``detections`` (``markers2d.npz`` or
        ``""``), ``n_frames`` and ``n_dof`` (what the angles must hold).

    Returns
    -------
    list of Outcome
        ``data`` holds ``n_frames``; the checked angles stay in ``OUT/angles.npy``.
    """
    outcomes = []
    for job, res in zip(jobs, _results(spec, "tracker", [_tracker_args(j) for j in jobs]),
                        strict=True):
        if not res["ok"]:
            outcomes.append(Outcome(spec.name, False, res["error"]))
            continue
        try:
            angles = load_array(spec.name, Path(job["out"]) / "angles.npy", "joint angles")
            check_angles(spec.name, angles, n_frames=job["n_frames"], n_dof=job["n_dof"])
            markers = Path(job["out"]) / "markers3d.npy"
            if markers.exists():
                m = load_array(spec.name, markers, "3D markers")
                if m.ndim != 3 or m.shape[0] != job["n_frames"] or m.shape[2] != 3:
                    raise PluginError(spec.name, f"markers3d.npy has shape {m.shape}, expected "
                                                 f"({job['n_frames']}, M, 3)")
        except PluginError as err:
            outcomes.append(Outcome(spec.name, False, str(err)))
            continue
        outcomes.append(Outcome(spec.name, True, seconds=res["seconds"], cpu_s=res["cpu_s"],
                                data={"n_frames": int(job["n_frames"])}))
    return outcomes


def _tracker_args(job):
    return {"take": str(job["take"]), "out": str(job["out"]),
            "detections": str(job.get("detections") or "")}


def _read_command_beats(name, out):
    """A command beat tracker's ``beats.txt`` (one time per line) and ``tempo.txt``."""
    path = Path(out) / "beats.txt"
    if not path.is_file():
        raise PluginError(name, f"wrote no beats.txt into {out}")
    try:
        times = np.loadtxt(path, ndmin=1, dtype=float)
        tempo = Path(out) / "tempo.txt"
        bpm = float(np.loadtxt(tempo, ndmin=1)[0]) if tempo.is_file() else None
    except (ValueError, IndexError) as err:
        raise PluginError(name, f"{path.parent}: beats.txt / tempo.txt are not numbers, one "
                                f"per line ({err})") from None
    return Beats(times, bpm)


def run_beat_trackers(spec, jobs):
    """Run a beat-tracker plugin on audio files and check its beats.

    Parameters
    ----------
    spec : dancebench.plugins.registry.PluginSpec
    jobs : list of dict
        ``audio`` (file), ``out`` (folder, created), ``duration_s``.

    Returns
    -------
    list of Outcome
        ``data`` holds ``beats`` (list of s), ``tempo_bpm`` (or None) and ``seconds``.
    """
    args = [{"audio": str(j["audio"]), "out": str(j["out"])} for j in jobs]
    outcomes = []
    for job, res in zip(jobs, _results(spec, "beat_tracker", args), strict=True):
        if not res["ok"]:
            outcomes.append(Outcome(spec.name, False, res["error"]))
            continue
        try:
            raw = (_read_command_beats(spec.name, job["out"]) if spec.is_command else
                   Beats(np.asarray(res["beats"], dtype=float), res["tempo_bpm"]))
            beats = check_beats(spec.name, raw, duration_s=job["duration_s"])
        except PluginError as err:
            outcomes.append(Outcome(spec.name, False, str(err)))
            continue
        outcomes.append(Outcome(spec.name, True, seconds=res["seconds"], cpu_s=res["cpu_s"],
                                data={"beats": [round(float(b), 4) for b in beats.times],
                                      "tempo_bpm": beats.tempo_bpm,
                                      "seconds": res["seconds"]}))
    return outcomes
