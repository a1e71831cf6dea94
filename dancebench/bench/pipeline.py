"""The end-to-end benchmark pipeline on one preset over N worlds of a family.

A bench draws ``N`` worlds, one per report seed (:mod:`dancebench.bench.seeds`), and runs
the whole pipeline on each; the default and paper presets add one world of the paper's
own card beside them. Stages, each cached under a key of its inputs and settings
(:mod:`dancebench.bench.cache`):

1. ``generate`` -- the world writes the training and test takes, the music tracks and
   the genre training music (``synth_data.scenarios.generate``);
2. ``capture`` -- every take is tracked by every tracker from its videos alone;
3. ``train`` -- figure HMMs and genre HMMs from the training takes' *APF-captured*
   angles and *detected* beats (never the truth), the genre HMMs also from the genre
   training music, labelled by the genre its scenario was made for;
4. ``audio`` -- the test takes' and tracks' audio: onsets, tempo, beats, genre windows
   with the trained model;
5. ``plugins`` -- every installed tracker and beat tracker plugin (the field's peers
   among them: aniposelib, librosa, essentia) on the same recordings
   (:mod:`dancebench.bench.plugin_units`);
6. ``synthesize`` -- the avatar dances to each music track;
7. ``score`` -- every output against the world's truth (:mod:`dancebench.bench.scoring`).

A stage runs at once for every world: the units of all worlds go to the executor
together (a local process pool, or Dask), so the cores stay busy while one world trains.
Every unit carries its own seed, so results do not depend on the executor. The run
records wall time, CPU time and peak memory per stage. Metric names are dotted paths
``STAGE.SUBJECT[.VARIANT].METRIC``, for example ``tracking.salsa-test.apf.mpjpe_mm``.

The report (:mod:`dancebench.bench.report`) gives every metric's distribution over the
worlds (:mod:`dancebench.bench.stats`) beside the paper card world, with each world's own
report below.

This module offers :class:`World`, :class:`Pipeline` and :func:`run_bench`.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from dancebench.bench import units as stage_units
from dancebench.bench.cache import StageCache, stage_key
from dancebench.bench.config import MUSIC, BenchConfig, get_bench_preset
from dancebench.bench.plugin_units import WORLDS_PER_UNIT, plan, plugin_jobs, plugin_unit
from dancebench.bench.report import StageMonitor
from dancebench.bench.seeds import check_report_seeds
from dancebench.errors import InputError
from dancebench.outdir import OutputDir


@dataclasses.dataclass(frozen=True)
class World:
    """One world of a bench: its seed and card.

    Attributes
    ----------
    seed : int
        Root seed of the world (the scenarios' seed).
    card : str or None
        Scenario option ``card`` (``"family"``, ``"paper"``), or ``None`` to pass none.
    label : str
        Its name in ``metrics.json`` and the report: the seed, or ``"paper"``.
    """

    seed: int
    card: str | None
    label: str


class Pipeline:
    """One bench run over several worlds, stage by stage.

    Each stage builds the units of every world and maps them all through the executor in
    one call; entries are ``{world label: {subject: directory}}``.

    Parameters
    ----------
    preset : str or BenchPreset
        A bench preset (``smoke``, ``default``, ``paper``).
    worlds : sequence of World
    config : BenchConfig, optional
    cache_root : path-like
    fresh : bool
        Ignore cached stage outputs.
    executor : dancebench.bench.executor.Executor
    plugins : collection of str, optional
        Run only these plugins (also those not run by default); default: every one.
    """

    def __init__(self, preset, worlds, *, config=None, cache_root=".cache/bench", fresh=False,
                 executor, plugins=None):
        self.preset = get_bench_preset(preset)
        self.worlds = list(worlds)
        if not self.worlds or len({w.label for w in self.worlds}) != len(self.worlds):
            raise InputError(f"worlds {self.worlds}: expected at least one, with distinct "
                             "labels")
        self.config = config or BenchConfig()
        self.cache_root = str(cache_root)
        self.fresh = fresh
        self.executor = executor
        self.timings = {}
        self.keys = {}  # (stage, world label, subject) -> cache key
        self.reused = {}  # stage -> units reused / units
        self.only_plugins = None if plugins is None else set(plugins)
        self.skipped_plugins = {}  # plugin name -> why it did not run

    def _map(self, stage, fn, subjects, units, *, waves=None):
        """Run a stage's units; ``subjects`` are ``(world label, subject)`` pairs.

        Returns ``{label: {subject: entry}}``. ``waves`` (a number per unit, default all 0)
        runs the units wave by wave, for units that read an earlier wave's entries.
        """
        monitor = StageMonitor()
        cache = StageCache(self.cache_root)
        todo = [self.fresh or not cache.path(stage, u[2]).exists() for u in units]
        waves = waves or [0] * len(units)
        order = sorted(range(len(units)), key=lambda i: (waves[i], not todo[i]))
        with monitor:
            ran = []
            for wave in sorted(set(waves)):
                batch = [units[i] for i in order if waves[i] == wave]
                ran += self.executor.map(fn, batch, desc=stage)
        done = [r for _, r in sorted(zip(order, ran, strict=True), key=lambda p: p[0])]
        self.timings[stage] = monitor
        self.reused[stage] = f"{sum(r for _, r in done)}/{len(done)}"
        out = {w.label: {} for w in self.worlds}
        for (label, subject), unit, (entry, _) in zip(subjects, units, done, strict=True):
            self.keys[stage, label, subject] = unit[2]
            out[label][subject] = Path(entry)
        return out

    def generate(self):
        """Write every take and track of every world; returns ``{label: {scenario: dir}}``."""
        p = self.preset
        lengths = {s: p.train_s if s.endswith("-train") else p.test_s for s in p.takes}
        lengths |= {s: p.track_s for s in p.tracks}
        jobs = {s: (s, {"duration_s": length}) for s, length in lengths.items()}
        jobs |= {f"{music}.{i}": (music, {"duration_s": p.music_s, "index": i})
                 for take, music in MUSIC.items() if take in p.takes for i in range(p.music)}
        subjects, units = [], []
        for world in self.worlds:
            card = {} if world.card is None else {"card": world.card}
            for subject, (scenario, options) in jobs.items():
                options = {**options, **self.config.world, **card}
                key = stage_key("generate", scenario=scenario, world=p.world, seed=world.seed,
                                options=options)
                subjects.append((world.label, subject))
                units.append((self.cache_root, self.fresh, key, scenario, p.world, world.seed,
                              options))
        entries = self._map("generate", stage_units.generate_unit, subjects, units)
        return {w: {s: e / "data" for s, e in d.items()} for w, d in entries.items()}

    def capture(self, recordings):
        """Track every take with every tracker; returns ``{label: {(scenario, tracker): dir}}``.

        The first tracker of a take decodes and detects; the others run after it from its
        ``markers2d.npz`` (same detector settings, so the same detections).
        """
        subjects, units, waves = [], [], []
        cache = StageCache(self.cache_root)
        for world in self.worlds:
            for scenario in self.preset.takes:
                detections = None
                for tracker in self.preset.trackers:
                    config = dataclasses.replace(self.config.capture, tracker=tracker)
                    key = stage_key("capture",
                                    take=self.keys["generate", world.label, scenario],
                                    config=config.to_dict())
                    subjects.append((world.label, (scenario, tracker)))
                    units.append((self.cache_root, self.fresh, key,
                                  str(recordings[world.label][scenario]), config,
                                  detections))
                    waves.append(0 if detections is None else 1)
                    detections = detections or str(cache.path("capture", key) / "markers2d.npz")
        return self._map("capture", stage_units.capture_unit, subjects, units, waves=waves)

    def train(self, recordings, captures):
        """Train each world on its training takes' APF captures and genre training music.

        Returns ``{label: model directory}``.
        """
        train = [s for s in self.preset.takes if s.endswith("-train")]
        subjects, units = [], []
        for world in self.worlds:
            label, rec = world.label, recordings[world.label]
            pairs = [(str(rec[s]), str(captures[label][s, "apf"])) for s in train]
            music = [(MUSIC[s].removesuffix("-music"), f"{MUSIC[s]}.{i}")
                     for s in train if s in MUSIC for i in range(self.preset.music)]
            key = stage_key("train",
                            captures=[self.keys["capture", label, (s, "apf")] for s in train],
                            music=[self.keys["generate", label, m] for _, m in music],
                            motion=self.config.motion, audio=self.config.audio)
            music = [(genre, str(Path(rec[m]) / "audio.wav")) for genre, m in music]
            subjects.append((label, "model"))
            units.append((self.cache_root, self.fresh, key, pairs, music, self.config.motion,
                          self.config.audio))
        entries = self._map("train", stage_units.train_unit, subjects, units)
        return {label: d["model"] / "model" for label, d in entries.items()}

    def audio(self, recordings, models):
        """Analyse the test takes' and the tracks' audio; returns ``{label: {scenario: dir}}``."""
        subjects, units = [], []
        for world in self.worlds:
            label = world.label
            for s in recordings[label]:
                if s in self.preset.takes + self.preset.tracks and not s.endswith("-train"):
                    key = stage_key("audio", source=self.keys["generate", label, s],
                                    model=self.keys["train", label, "model"])
                    subjects.append((label, s))
                    units.append((self.cache_root, self.fresh, key,
                                  str(Path(recordings[label][s]) / "audio.wav"),
                                  str(models[label])))
        return self._map("audio", stage_units.audio_unit, subjects, units)

    def plugins(self, recordings):
        """Run every plugin on every world; returns ``{label: {name: (stage, entry)}}``.

        Trackers run on the test takes from the APF capture's detections, beat trackers
        on the audio the audio stage analysed.
        """
        specs, self.skipped_plugins = plan(self.config.plugins, self.only_plugins)
        cache = StageCache(self.cache_root)
        subjects, units = [], []  # subjects: (world label, plugin name, cache key)
        for spec in specs:
            worlds = []
            for world in self.worlds:
                jobs, inputs = plugin_jobs(spec, self.preset, self.keys, world.label,
                                           recordings[world.label], cache)
                key = stage_key("plugins", plugin=spec.to_dict(), inputs=inputs)
                subjects.append((world.label, spec.name, key))
                worlds.append((key, jobs))
            n = -(-len(worlds) // WORLDS_PER_UNIT)  # units of near-equal sizes
            units += [(self.cache_root, self.fresh, spec.to_dict(), worlds[i::n])
                      for i in range(n)]
        monitor = StageMonitor()
        with monitor:
            ran = self.executor.map(plugin_unit, units, desc="plugins") if units else []
        self.timings["plugins"] = monitor
        done = {(unit[2]["name"], key): result for unit, results in zip(units, ran, strict=True)
                for (key, _), result in zip(unit[3], results, strict=True)}
        self.reused["plugins"] = f"{sum(done[n, k][1] for _, n, k in subjects)}/{len(subjects)}"
        stage = {spec.name: spec.stage for spec in specs}
        out = {w.label: {} for w in self.worlds}
        for label, name, key in subjects:
            self.keys["plugins", label, name] = key
            out[label][name] = (stage[name], Path(done[name, key][0]))
        return out

    def synthesize(self, recordings, models):
        """Dance to every music track; returns ``{label: {scenario: dir}}``.

        The avatar's video (``animation.mp4``, scored by nothing) is rendered for the
        first world only, a sample to watch; every world's motion is scored.
        """
        switch = self.config.motion.get("switch", "beat")
        align = self.config.motion.get("align", True)
        subjects, units = [], []
        for world in self.worlds:
            label, video = world.label, world is self.worlds[0]
            for s in self.preset.tracks:
                key = stage_key("synthesize", track=self.keys["generate", label, s],
                                model=self.keys["train", label, "model"], switch=switch,
                                align=align, video=video)
                subjects.append((label, s))
                units.append((self.cache_root, self.fresh, key, str(recordings[label][s]),
                              str(models[label]), switch, align, video))
        return self._map("synthesize", stage_units.synthesize_unit, subjects, units)


def bench_worlds(preset, seeds, *, paper=None, dev=False):
    """The worlds of a bench: one per seed of the preset's card, and the paper world.

    Parameters
    ----------
    preset : str or BenchPreset
    seeds : sequence of int
        Report seeds (development seeds only with ``dev``).
    paper : bool, optional
        Add a world of the ``paper`` card on the first seed (default: the preset's
        ``paper_card``; never when the preset's card is ``None`` or already ``"paper"``).
    dev : bool
        Accept development seeds (a study, never a report).

    Returns
    -------
    list of World
    """
    preset = get_bench_preset(preset)
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise InputError(f"seeds {seeds}: expected at least one, each once")
    check_report_seeds(seeds, allow_dev=dev)
    worlds = [World(s, preset.card, str(s)) for s in seeds]
    paper = preset.paper_card if paper is None else paper
    if paper and preset.card not in (None, "paper"):
        worlds.append(World(seeds[0], "paper", "paper"))
    return worlds


def run_bench(preset, seeds, out, *, config=None, cache_root=".cache/bench", fresh=False,
              executor, say=print, paper=None, dev=False, force=False, against=None,
              plugins=None):
    """Run the whole pipeline on every world and write the report into ``out``.

    Parameters
    ----------
    preset : str or BenchPreset
    seeds : sequence of int
        One world per seed (:func:`dancebench.bench.seeds.report_seeds`).
    out : path-like
        Report directory, written whole when the run is complete
        (:class:`dancebench.outdir.OutputDir`).
    config : BenchConfig, optional
    cache_root : path-like
    fresh : bool
    executor : dancebench.bench.executor.Executor
    say : callable
        Progress messages.
    paper : bool, optional
        Run the paper card world too (default: the preset's ``paper_card``).
    dev : bool
        Accept development seeds; the report then says it is not a report.
    force : bool
        Replace an existing non-empty ``out`` (one dancebench made) whole.
    against : path-like, optional
        Run whose metrics the summary's change line compares with (default: the newest
        other run of the preset beside ``out``).
    plugins : collection of str, optional
        Run only these plugins (:class:`Pipeline`); default: every installed one.

    Returns
    -------
    metrics : dict
        The flat metrics written to ``metrics.json`` (each the mean over the worlds).
    """
    worlds = bench_worlds(preset, seeds, paper=paper, dev=dev)
    pipe = Pipeline(preset, worlds, config=config, cache_root=cache_root, fresh=fresh,
                    executor=executor, plugins=plugins)
    target = OutputDir(out, force=force, what="bench report", inputs=[cache_root])
    began = time.perf_counter()
    names = ", ".join(w.label for w in worlds)
    say(f"bench {pipe.preset.name}, worlds {names}: 1/7 generating the worlds")
    recordings = pipe.generate()
    say("2/7 capturing the takes from their videos")
    captures = pipe.capture(recordings)
    say("3/7 training figure and genre models on the captured training takes")
    models = pipe.train(recordings, captures)
    say("4/7 analysing the audio")
    audio = pipe.audio(recordings, models)
    say("5/7 running the plugins (trackers and beat trackers beside ours)")
    plugins = pipe.plugins(recordings)
    say("6/7 synthesising dances to the music tracks")
    synths = pipe.synthesize(recordings, models)
    say("7/7 scoring")
    with target as build:
        _report(pipe, build, recordings, captures, models, audio, synths, plugins, began=began,
                dev=dev, against=against)
        metrics = json.loads((build / "metrics.json").read_text())["metrics"]
    return metrics


def _report(pipe, out, recordings, captures, models, audio, synths, plugins, *, began, dev,
            against=None):
    """Score every world (on the executor) into ``out`` and write the report there."""
    from dancebench.bench.report import environment, write_bench_report

    units = []
    for world in pipe.worlds:
        w, rec = world.label, recordings[world.label]
        units.append((str(out / "worlds" / w), {s: rec[s] for s in pipe.preset.takes},
                      {s: rec[s] for s in pipe.preset.tracks}, rec, captures[w], models[w],
                      audio[w], synths[w], plugins[w]))
    monitor = StageMonitor()
    with monitor:
        scored = pipe.executor.map(stage_units.score_unit, units, desc="score")
    pipe.timings["score"] = monitor
    seeds = [w.seed for w in pipe.worlds if w.label != "paper"]
    env = environment(seed=seeds, config_hash=pipe.config.hash)
    env |= {"preset": pipe.preset.name, "config": pipe.config.name, "card": pipe.preset.card,
            "worlds": [w.label for w in pipe.worlds], "development_seeds": dev,
            "wall_s_total": round(time.perf_counter() - began, 1),
            "cpu_s_total": round(sum(m.cpu_s for m in pipe.timings.values()), 1),
            "peak_mb": round(max(m.peak_mb for m in pipe.timings.values())),
            "plugins": {"run": sorted({n for p in plugins.values() for n in p}),
                        "skipped": pipe.skipped_plugins},
            "stages": {name: {"wall_s": round(m.wall_s, 1), "cpu_s": round(m.cpu_s, 1),
                              "peak_mb": round(m.peak_mb),
                              "reused": pipe.reused.get(name, "-")}
                       for name, m in pipe.timings.items()},
            "speed": {w.label: speed for w, (_, speed, _) in zip(pipe.worlds, scored,
                                                                  strict=True)}}
    worlds = {w.label: (w, metrics, sections)
              for w, (metrics, _, sections) in zip(pipe.worlds, scored, strict=True)}
    write_bench_report(out, worlds, preset=pipe.preset.name, card=pipe.preset.card,
                       config=pipe.config.name, env=env, dev=dev, against=against)
