"""The end-to-end benchmark pipeline on one preset and seed.

Stages, each cached under a key of its inputs and settings (:mod:`dancebench.bench.cache`):

1. ``generate`` -- the world writes the training and test takes, the music tracks and
   the genre training music (``synth_data.scenarios.generate``);
2. ``capture`` -- every take is tracked by every tracker from its videos alone;
3. ``train`` -- figure HMMs and genre HMMs from the training takes' *APF-captured*
   angles and *detected* beats (never the truth), the genre HMMs also from the genre
   training music, labelled by the genre its scenario was made for;
4. ``audio`` -- the test takes' and tracks' audio: onsets, tempo, beats, genre windows
   with the trained model, and librosa's beat tracker beside;
5. ``synthesize`` -- the avatar dances to each music track;
6. ``score`` -- every output against the world's truth (:mod:`dancebench.bench.scoring`).

Independent units of a stage run on the executor (a local process pool, or Dask).
Every unit carries its own seed, so results do not depend on the executor. The run
records wall time and peak memory per stage. Metric names are dotted paths
``STAGE.SUBJECT[.VARIANT].METRIC``, for example ``tracking.salsa-test.apf.mpjpe_mm``.

This module offers :class:`Pipeline` and :func:`run_bench`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from dancebench.bench.cache import StageCache, stage_key
from dancebench.bench.config import MUSIC, BenchConfig, get_bench_preset
from dancebench.bench.report import StageMonitor

#: Stages whose units run numba kernels cached on disk (capture, librosa, the genre HMMs).
COMPILING_STAGES = {"capture", "train", "audio", "synthesize"}


def _run_unit(cache_root, fresh, stage, key, build):
    """Build or reuse one cache entry; returns ``(entry, reused)``."""
    cache = StageCache(cache_root, fresh=fresh)
    entry = cache.run(stage, key, build)
    return entry, bool(cache.hits)


def _generate_unit(args):
    cache_root, fresh, key, scenario, world, seed, options = args
    from synth_data.scenarios import generate

    def build(d):
        generate(scenario, preset=world, seed=seed, out=d / "data", progress=False,
                 workers=1, **options)

    return _run_unit(cache_root, fresh, "generate", key, build)


def _capture_unit(args):
    cache_root, fresh, key, take_dir, config = args
    from dancebench.capture.run import capture_take

    def build(d):
        capture_take(take_dir, d, config=config, progress=False)

    return _run_unit(cache_root, fresh, "capture", key, build)


def _train_unit(args):
    cache_root, fresh, key, pairs, music, motion, audio = args
    from dancebench.motion.pipeline import train_model
    from dancebench.motion.selection import RULES, SATURATION_FRACTION, STATE_RANGE

    if "n_states" in motion:
        states = range(int(motion["n_states"]), int(motion["n_states"]) + 1)
    else:
        states = range(int(motion.get("min_states", STATE_RANGE[0])),
                       int(motion.get("max_states", STATE_RANGE[-1])) + 1)
    fraction = float(motion.get("saturation_fraction", SATURATION_FRACTION))
    rule = str(motion.get("state_rule", RULES[0]))

    def build(d):
        train_model(pairs, d / "model", states=states, rule=rule, fraction=fraction,
                    genre_options=audio, music=music)

    return _run_unit(cache_root, fresh, "train", key, build)


def librosa_summary(audio_path):
    """Beats, tempo and wall time of librosa's beat tracker on an audio file (JSON-ready)."""
    from dancebench.audio.beats import librosa_beats
    from dancebench.io import load_audio

    beats, bpm, seconds = librosa_beats(*load_audio(audio_path))
    return {"beats": [round(float(b), 4) for b in beats], "tempo_bpm": bpm, "seconds": seconds}


def _audio_unit(args):
    cache_root, fresh, key, audio_path, model = args
    from dancebench.audio import analyze
    from dancebench.audio.beats import librosa_beats
    from dancebench.audio.outputs import analyze_file

    def build(d):
        # Warm the compiled kernels (numba) so the speed figures exclude compilation.
        warm = np.random.default_rng(0).normal(size=4 * 16000) * 0.1
        analyze(warm, 16000)
        librosa_beats(warm, 16000)
        analyze_file(audio_path, d, model=model)
        (d / "librosa.json").write_text(json.dumps(librosa_summary(audio_path)))

    return _run_unit(cache_root, fresh, "audio", key, build)


def _synthesize_unit(args):
    cache_root, fresh, key, track_dir, model, switch, align = args
    from dancebench.motion.pipeline import synthesize_audio

    def build(d):
        synthesize_audio(Path(track_dir) / "audio.wav", model, d, switch=switch, align=align)

    return _run_unit(cache_root, fresh, "synthesize", key, build)


class Pipeline:
    """One bench run, stage by stage.

    Parameters
    ----------
    preset : str
        A bench preset (``smoke``, ``default``, ``paper``).
    seed : int
        Root seed of the world; the system's seeds come from its config.
    config : BenchConfig, optional
    cache_root : path-like
    fresh : bool
        Ignore cached stage outputs.
    executor : dancebench.bench.executor.Executor
    """

    def __init__(self, preset, seed, *, config=None, cache_root=".cache/bench", fresh=False,
                 executor):
        self.preset = get_bench_preset(preset)
        self.seed = int(seed)
        self.config = config or BenchConfig()
        self.cache_root = str(cache_root)
        self.fresh = fresh
        self.executor = executor
        self.timings = {}
        self.keys = {}  # (stage, subject) -> cache key
        self.reused = {}  # stage -> units reused / units

    def _map(self, stage, fn, subjects, units):
        """Run a stage's units; returns ``{subject: entry}``.

        In a stage that runs compiled kernels the first unit still to build runs alone
        (:meth:`~dancebench.bench.executor.Executor.map`, ``first_alone``).
        """
        monitor = StageMonitor()
        cache = StageCache(self.cache_root)
        todo = [self.fresh or not cache.path(stage, u[2]).exists() for u in units]
        order = sorted(range(len(units)), key=lambda i: not todo[i])
        with monitor:
            ran = self.executor.map(fn, [units[i] for i in order], desc=stage,
                                    first_alone=stage in COMPILING_STAGES)
        done = [r for _, r in sorted(zip(order, ran, strict=True), key=lambda p: p[0])]
        self.timings[stage] = monitor
        self.reused[stage] = f"{sum(r for _, r in done)}/{len(done)}"
        for subject, unit in zip(subjects, units, strict=True):
            self.keys[stage, subject] = unit[2]
        return {s: Path(entry) for s, (entry, _) in zip(subjects, done, strict=True)}

    def generate(self):
        """Write every take and track; returns ``{scenario: directory}``."""
        p = self.preset
        lengths = {s: p.train_s if s.endswith("-train") else p.test_s for s in p.takes}
        lengths |= {s: p.track_s for s in p.tracks}
        jobs = {s: (s, {"duration_s": length}) for s, length in lengths.items()}
        jobs |= {f"{music}.{i}": (music, {"duration_s": p.music_s, "index": i})
                 for take, music in MUSIC.items() if take in p.takes for i in range(p.music)}
        units = []
        for scenario, options in jobs.values():
            options = {**options, **self.config.world}
            key = stage_key("generate", scenario=scenario, world=p.world, seed=self.seed,
                            options=options)
            units.append((self.cache_root, self.fresh, key, scenario, p.world, self.seed,
                          options))
        entries = self._map("generate", _generate_unit, list(jobs), units)
        return {s: e / "data" for s, e in entries.items()}

    def capture(self, takes):
        """Track every take with every tracker; returns ``{(scenario, tracker): directory}``."""
        subjects, units = [], []
        for scenario in self.preset.takes:
            for tracker in self.preset.trackers:
                config = dataclasses.replace(self.config.capture, tracker=tracker)
                key = stage_key("capture", take=self.keys["generate", scenario],
                                config=config.to_dict())
                subjects.append((scenario, tracker))
                units.append((self.cache_root, self.fresh, key, str(takes[scenario]), config))
        return self._map("capture", _capture_unit, subjects, units)

    def train(self, recordings, captures):
        """Train on the training takes' APF captures and the genre training music.

        Returns the model directory.
        """
        train = [s for s in self.preset.takes if s.endswith("-train")]
        pairs = [(str(recordings[s]), str(captures[s, "apf"])) for s in train]
        music = [(MUSIC[s].removesuffix("-music"), f"{MUSIC[s]}.{i}")
                 for s in train if s in MUSIC for i in range(self.preset.music)]
        key = stage_key("train", captures=[self.keys["capture", (s, "apf")] for s in train],
                        music=[self.keys["generate", m] for _, m in music],
                        motion=self.config.motion, audio=self.config.audio)
        music = [(genre, str(Path(recordings[m]) / "audio.wav")) for genre, m in music]
        unit = (self.cache_root, self.fresh, key, pairs, music, self.config.motion,
                self.config.audio)
        return self._map("train", _train_unit, ["model"], [unit])["model"] / "model"

    def audio(self, recordings, model):
        """Analyse the test takes' and the tracks' audio; returns ``{scenario: directory}``."""
        subjects = [s for s in recordings if s in self.preset.takes + self.preset.tracks
                    and not s.endswith("-train")]
        units = [(self.cache_root, self.fresh,
                  stage_key("audio", source=self.keys["generate", s],
                            model=self.keys["train", "model"]),
                  str(Path(recordings[s]) / "audio.wav"), str(model)) for s in subjects]
        return self._map("audio", _audio_unit, subjects, units)

    def synthesize(self, tracks, model):
        """Dance to every music track; returns ``{scenario: directory}``."""
        switch = self.config.motion.get("switch", "beat")
        align = self.config.motion.get("align", True)
        units = [(self.cache_root, self.fresh,
                  stage_key("synthesize", track=self.keys["generate", s],
                            model=self.keys["train", "model"], switch=switch, align=align),
                  str(tracks[s]), str(model), switch, align) for s in self.preset.tracks]
        return self._map("synthesize", _synthesize_unit, list(self.preset.tracks), units)


def run_bench(preset, seed, out, *, config=None, cache_root=".cache/bench", fresh=False,
              executor, say=print):
    """Run the whole pipeline and write the report into ``out``.

    Parameters
    ----------
    preset : str
    seed : int
    out : path-like
        Report directory (created; its report files are replaced).
    config : BenchConfig, optional
    cache_root : path-like
    fresh : bool
    executor : dancebench.bench.executor.Executor
    say : callable
        Progress messages.

    Returns
    -------
    metrics : dict
        The flat metrics written to ``metrics.json``.
    """
    pipe = Pipeline(preset, seed, config=config, cache_root=cache_root, fresh=fresh,
                    executor=executor)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    say(f"bench {preset}, seed {seed}: 1/6 generating the world")
    recordings = pipe.generate()
    takes = {s: recordings[s] for s in pipe.preset.takes}
    tracks = {s: recordings[s] for s in pipe.preset.tracks}
    say("2/6 capturing the takes from their videos")
    captures = pipe.capture(takes)
    say("3/6 training figure and genre models on the captured training takes")
    model = pipe.train(recordings, captures)
    say("4/6 analysing the audio")
    audio = pipe.audio(recordings, model)
    say("5/6 synthesising dances to the music tracks")
    synths = pipe.synthesize(tracks, model)
    say("6/6 scoring")
    # The report is built aside and swapped in whole: a failed run leaves the old one intact.
    build = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.tmp-"))
    os.chmod(build, 0o755)
    try:
        _report(pipe, build, takes, tracks, recordings, captures, model, audio, synths,
                began=began)
        _swap_dir(build, out)
    finally:
        shutil.rmtree(build, ignore_errors=True)
    return json.loads((out / "metrics.json").read_text())["metrics"]


def _swap_dir(new, out):
    """Replace the folder ``out`` by ``new`` (two renames; the old one is then deleted)."""
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    if out.exists():
        os.replace(out, old)
    os.replace(new, out)
    shutil.rmtree(old, ignore_errors=True)


def _report(pipe, out, takes, tracks, recordings, captures, model, audio, synths, *, began):
    """Score every stage into the folder ``out`` and write the report there."""
    from dancebench.bench import scoring
    from dancebench.bench.report import environment, write_report

    monitor = StageMonitor()
    with monitor:
        metrics, speed, sections = {}, {}, []
        for m, v, s in (scoring.score_tracking(takes, captures, out),
                        scoring.score_audio(recordings, audio, model, out),
                        scoring.score_motion(takes, captures, model, out),
                        scoring.score_synthesis(takes, tracks, synths, model, out)):
            metrics.update(m)
            speed.update(v)
            sections.append(s)
    pipe.timings["score"] = monitor
    env = environment(seed=pipe.seed, config_hash=pipe.config.hash)
    env |= {"preset": pipe.preset.name, "config": pipe.config.name,
            "wall_s_total": round(time.perf_counter() - began, 1),
            "stages": {name: {"wall_s": round(m.wall_s, 1), "peak_mb": round(m.peak_mb),
                              "reused": pipe.reused.get(name, "-")}
                       for name, m in pipe.timings.items()},
            "speed": speed}
    write_report(out, sections, metrics,
                 title=f"dancebench {pipe.preset.name} (seed {pipe.seed})",
                 preset=pipe.preset.name, seed=pipe.seed, env=env)
