"""Benchmark settings: the system-side presets and the TOML files that ``compare`` takes.

A bench preset (:data:`BENCH_PRESETS`) names the world preset, the length of each kind of
recording, how many worlds of the family one bench draws (each a full pipeline run on its
own report seed, :mod:`dancebench.bench.seeds`) and whether the paper's own world (the
``paper`` card) is run beside them; a bench config file overrides the stages' settings::

    name = "apf-400"          # label in comparison tables (default: the file name)

    [world]                   # synth_data preset overrides (n_cameras, marker_dropout,
    n_cameras = 4             # noise_sigma, width, height, lossless, music_realism,
                              # realism and its effects: shutter_s, full_well_e, read_noise_e,
                              # bitrate_mbps, lit_markers, head, key_light_k, light_drop,
                              # lens_distortion; synth_data/realism.py)

    [capture]                 # dancebench.capture.config (tracker, cameras, [apf], ...)
    [capture.apf]
    n_particles = 400

    [capture.plugins.mytracker]          # a tracker plugin in any language
    command = "mytracker {take} {out}"   # (dancebench.plugins.registry; also
    timeout_s = 600                      # [audio.plugins.NAME] for a beat tracker)

    [audio]                   # dancebench.audio.genre.GenreClassifier keywords
    n_states = 6              # (n_states, n_iter, window_s, hop_s, smoothing, reject_llr,
                              # reject_share, reject_occupancy, reject_occupancy_copies,
                              # reject_smoothing, transpose_semitones
                              # (e.g. [-2.0, 2.0]; [] learns from the clips alone), seed)

    [motion]                  # figure HMMs: n_states (forced, skips the sweep) or
    min_states = 2            # min_states/max_states of the sweep, state_rule ("poses", "holds"
    max_states = 19           # or "saturation"), saturation_fraction of the saturation
                              # rule, switch ("beat" or "boundary"), align
                              # (true: kinematic beats onto the beats)

Unknown tables and keys are errors naming the file. Every value of ``[world]``,
``[audio]`` and ``[motion]`` is checked for type and range here (:data:`RULES`), and
``[capture]`` by the capture stage's own parser, so a bad setting is refused when the
file is read, before any stage runs.

- :class:`BenchPreset`, :data:`BENCH_PRESETS`, :func:`get_bench_preset`.
- :class:`BenchConfig`, :func:`load_bench_config`.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from dancebench.capture.config import CaptureConfig, config_from_dict
from dancebench.errors import InputError, UnknownNameError
from dancebench.files import read_toml, short_repr
from dancebench.motion.selection import RULES as STATE_RULES
from dancebench.outdir import check_name

TAKES = ("salsa-train", "belly-train", "salsa-test", "belly-test")
TRACKS = ("mixed", "tempo-ramp", "unknown")
#: Genre training music scenario of each training take's genre.
MUSIC = {"salsa-train": "salsa-music", "belly-train": "belly-music"}


@dataclass(frozen=True)
class BenchPreset:
    """What one bench run records and at what length.

    Attributes
    ----------
    name : str
    world : str
        The synth_data preset (resolution, fps, cameras, codec).
    train_s, test_s, track_s : float
        Length (s) of each training take, test take and music track. A training take
        holds at least two repetitions of a figure of up to 6 s (the longest phrase a
        family world draws), or the figure HMMs of such a world have nothing to learn.
    music, music_s : int, float
        Genre training music (``salsa-music``, ``belly-music``): tracks per genre, and
        the length (s) of each. The genre models learn from these and the training
        takes' audio; one take per genre is too little music (measured: held-out belly
        windows 0-100 % right with one 20 s take, 100 % on every seed with three more
        20 s tracks; ``dancebench.studies.genre.measure``).
    worlds : int
        Worlds of the family per bench (consecutive report seeds): the report gives every
        metric's distribution over them.
    card : str or None
        The world card of those worlds (scenario option ``card``): ``"family"`` draws each
        world from the family, ``"paper"`` is the paper's world; ``None`` passes no card
        (the world's own default).
    paper_card : bool
        Also run one world of the ``paper`` card on the first seed, reported beside the
        family.
    """

    name: str
    world: str
    train_s: float
    test_s: float
    track_s: float
    music: int = 3
    music_s: float = 20.0
    takes: tuple = TAKES
    tracks: tuple = TRACKS
    trackers: tuple = ("apf", "triangulate")
    worlds: int = 8
    card: str | None = "family"
    paper_card: bool = True


#: The bench presets. ``smoke`` runs in CI (three worlds, no paper world, for time);
#: ``paper`` is two worlds of two 5-minute performances each.
BENCH_PRESETS = {
    "smoke": BenchPreset("smoke", "smoke", train_s=13.0, test_s=7.0, track_s=20.0, music=2,
                         music_s=9.0, worlds=3, paper_card=False),
    "default": BenchPreset("default", "default", train_s=20.0, test_s=20.0, track_s=60.0),
    "paper": BenchPreset("paper", "paper", train_s=300.0, test_s=60.0, track_s=120.0,
                         music_s=60.0, worlds=2),
}


def get_bench_preset(name):
    """A bench preset by name (a :class:`BenchPreset` is returned as it is)."""
    if isinstance(name, BenchPreset):
        return name
    try:
        return BENCH_PRESETS[name]
    except KeyError:
        raise UnknownNameError("bench preset", name, BENCH_PRESETS) from None


@dataclass(frozen=True)
class BenchConfig:
    """Stage settings of one bench run; the defaults when built without arguments."""

    name: str = "default"
    world: dict = field(default_factory=dict)
    capture: CaptureConfig = field(default_factory=CaptureConfig)
    audio: dict = field(default_factory=dict)
    motion: dict = field(default_factory=dict)
    #: command-template plugins (:func:`dancebench.plugins.registry.command_specs`)
    plugins: tuple = ()

    def to_dict(self):
        """Plain data of every setting (what the config hash covers)."""
        out = {"world": dict(sorted(self.world.items())), "capture": self.capture.to_dict(),
               "audio": self.audio, "motion": self.motion}
        if self.plugins:  # absent when none, so that older configs keep their hash
            out["plugins"] = [p.to_dict() for p in self.plugins]
        return out

    @property
    def hash(self):
        """12 hex digits identifying these settings."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()[:12]


def _whole(low, high=None):
    """Rule: an integer (not a boolean) in ``[low, high]``."""
    def test(v):
        return (isinstance(v, int) and not isinstance(v, bool) and v >= low
                and (high is None or v <= high))
    return test, f"an integer >= {low}" + (f" and <= {high}" if high is not None else "")


def _real(test, expected):
    """Rule: a finite number (not a boolean) that passes ``test``."""
    def check(v):
        return (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                and test(v))
    return check, expected


_ANY = _real(lambda v: True, "a finite number")
#: Type and range of every key of the [world], [audio] and [motion] tables.
RULES = {
    "world": {"n_cameras": _whole(1, 12),
              "marker_dropout": _real(lambda v: 0 <= v < 1, "0 <= x < 1"),
              "noise_sigma": _real(lambda v: v >= 0, "a finite number >= 0 (pixels)"),
              "width": _whole(16, 8192), "height": _whole(16, 8192),
              "lossless": (lambda v: isinstance(v, bool), "true or false"),
              "music_realism": (lambda v: v in ("studio", "lab", "field"),
                                "'studio', 'lab' or 'field' (the world's music)"),
              "realism": (lambda v: v in ("studio", "lab", "field"),
                          "'studio', 'lab' or 'field' (the world's cameras)"),
              # each camera effect on its own; negative: the realism level's value
              "shutter_s": _ANY, "full_well_e": _ANY, "read_noise_e": _ANY,
              "bitrate_mbps": _ANY, "lit_markers": _ANY, "head": _ANY, "key_light_k": _ANY,
              "light_drop": _ANY, "lens_distortion": _ANY},
    "audio": {"n_states": _whole(1), "n_iter": _whole(1),
              "window_s": _real(lambda v: v > 0, "a finite number > 0 (s)"),
              "hop_s": _real(lambda v: v > 0, "a finite number > 0 (s)"),
              "smoothing": _whole(1), "reject_smoothing": _whole(1),
              "reject_llr": _ANY, "reject_occupancy": _ANY,
              "reject_occupancy_copies": _ANY,
              "reject_share": _real(lambda v: 0 <= v < 1, "0 <= x < 1"),
              "transpose_semitones": (lambda v: isinstance(v, list) and all(
                  _ANY[0](x) and x != 0 for x in v), "a list of finite, non-zero semitones"),
              "seed": _whole(0)},
    "motion": {"n_states": _whole(1, 40), "min_states": _whole(1, 40),
               "max_states": _whole(1, 40),
               "state_rule": (lambda v: v in STATE_RULES,
                              f"one of {', '.join(map(repr, STATE_RULES))} "
                              "(dancebench.motion.selection.RULES)"),
               "saturation_fraction": _real(lambda v: 0 < v < 1, "0 < x < 1"),
               "switch": (lambda v: v in ("beat", "boundary"), "'beat' or 'boundary'"),
               "align": (lambda v: isinstance(v, bool), "true or false")},
}


def bench_config_from_dict(data, *, source="config", name=None):
    """Validate parsed TOML into a :class:`BenchConfig`.

    Every key of ``[world]``, ``[audio]`` and ``[motion]`` is checked against
    :data:`RULES` (type and range) and ``[capture]`` by
    :func:`dancebench.capture.config.config_from_dict`, so a bad value is refused before
    any stage runs, naming the file, the table and the key.
    """
    known = {"name", "world", "capture", "audio", "motion"}
    data, plugins = _split_plugins(data, source)
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{source}: unknown tables or keys {unknown}; known: {sorted(known)}")
    if not isinstance(data.get("name", ""), str):
        raise InputError(f"{source}: name = {short_repr(data['name'])}, expected a string")
    check_name(data.get("name", name or "default"), f"{source}: name")
    motion = data.get("motion", {})
    states = [motion.get(k) for k in ("n_states", "min_states", "max_states")
              if isinstance(motion, dict) and k in motion]
    if any(not isinstance(n, int) or not 1 <= n <= 40 for n in states):
        raise InputError(f"{source} [motion]: state counts {short_repr(states)} must be "
                         "integers in 1..40")
    if not isinstance(data.get("capture", {}), dict):
        raise InputError(f"{source}: capture = {short_repr(data['capture'])}, expected a "
                         "table [capture]")
    for table, rules in RULES.items():
        values = data.get(table, {})
        if not isinstance(values, dict):
            raise InputError(f"{source}: {table} = {short_repr(values)}, expected a table "
                             f"[{table}]")
        bad = sorted(set(values) - set(rules))
        if bad:
            raise InputError(f"{source} [{table}]: unknown keys {bad}; known: {sorted(rules)}")
        for key, value in values.items():
            test, expected = rules[key]
            if not test(value):
                raise InputError(f"{source} [{table}]: {key} = {short_repr(value)}, expected "
                                 f"{expected}")
    if motion.get("min_states", 2) > motion.get("max_states", 19):
        raise InputError(f"{source} [motion]: min_states = {motion.get('min_states', 2)} > "
                         f"max_states = {motion.get('max_states', 19)}")
    capture = config_from_dict(data.get("capture", {}), source=f"{source} [capture]")
    return BenchConfig(name=data.get("name", name or "default"),
                       world=dict(data.get("world", {})), capture=capture,
                       audio=dict(data.get("audio", {})), motion=dict(motion),
                       plugins=tuple(plugins))


def _split_plugins(data, source):
    """``data`` without the ``plugins`` sub-tables of [capture] and [audio], and their specs."""
    from dancebench.plugins.registry import COMMAND_TABLES, command_specs

    data, tables = dict(data), {}
    for table in COMMAND_TABLES:
        if isinstance(data.get(table), dict) and "plugins" in data[table]:
            data[table] = dict(data[table])
            tables[table] = data[table].pop("plugins")
            if not isinstance(tables[table], dict):
                raise InputError(f"{source} [{table}.plugins]: expected tables "
                                 f"[{table}.plugins.NAME], got {short_repr(tables[table])}")
    return data, command_specs(tables, source=source)


def load_bench_config(path):
    """Read a bench config TOML file."""
    path = Path(path)
    data = read_toml(path, "bench config")
    return bench_config_from_dict(data, source=str(path), name=path.stem)
