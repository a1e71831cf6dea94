"""Benchmark settings: the system-side presets and the TOML files that ``compare`` takes.

A bench preset (:data:`BENCH_PRESETS`) names the world preset, the length of each kind of
recording, how many worlds of the family one bench draws (each a full pipeline run on its
own report seed, :mod:`dancebench.bench.seeds`) and whether the paper's own world (the
``paper`` card) is run beside them; a bench config file overrides the stages' settings::

    name = "apf-400"          # label in comparison tables (default: the file name)

    [world]                   # synth_data preset overrides (n_cameras, marker_dropout,
    n_cameras = 4             # noise_sigma, width, height, lossless)

    [capture]                 # dancebench.capture.config (tracker, cameras, [apf], ...)
    [capture.apf]
    n_particles = 400

    [audio]                   # dancebench.audio.genre.GenreClassifier keywords
    n_states = 6              # (n_states, n_iter, window_s, hop_s, smoothing, reject_llr,
                              # reject_occupancy, reject_smoothing, transpose_semitones
                              # (e.g. [-2.0, 2.0]; [] learns from the clips alone), seed)

    [motion]                  # figure HMMs: n_states (forced, skips the sweep) or
    min_states = 2            # min_states/max_states of the sweep, state_rule ("holds"
    max_states = 19           # or "saturation"), saturation_fraction of the saturation
                              # rule, switch ("beat" or "boundary"), align
                              # (true: kinematic beats onto the beats)

Unknown tables and keys are errors naming the file; the stage tables are validated by
the stages' own parsers, so a key the stage does not know is refused here too.

- :class:`BenchPreset`, :data:`BENCH_PRESETS`, :func:`get_bench_preset`.
- :class:`BenchConfig`, :func:`load_bench_config`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from dancebench.capture.config import CaptureConfig, config_from_dict
from dancebench.errors import InputError, UnknownNameError
from dancebench.files import read_toml

WORLD_KEYS = {"n_cameras", "marker_dropout", "noise_sigma", "width", "height", "lossless"}
AUDIO_KEYS = {"n_states", "n_iter", "window_s", "hop_s", "smoothing", "reject_llr",
              "reject_occupancy", "reject_smoothing", "transpose_semitones", "seed"}
MOTION_KEYS = {"n_states", "min_states", "max_states", "state_rule", "saturation_fraction",
               "switch", "align"}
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
        20 s tracks; ``dancebench.metrics.genre.measure``).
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

    def to_dict(self):
        """Plain data of every setting (what the config hash covers)."""
        return {"world": dict(sorted(self.world.items())), "capture": self.capture.to_dict(),
                "audio": self.audio, "motion": self.motion}

    @property
    def hash(self):
        """12 hex digits identifying these settings."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()[:12]


def bench_config_from_dict(data, *, source="config", name=None):
    """Validate parsed TOML into a :class:`BenchConfig`."""
    known = {"name", "world", "capture", "audio", "motion"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{source}: unknown tables or keys {unknown}; known: {sorted(known)}")
    world = data.get("world", {})
    bad = sorted(set(world) - WORLD_KEYS)
    if bad:
        raise InputError(f"{source} [world]: unknown keys {bad}; known: {sorted(WORLD_KEYS)}")
    dropout = world.get("marker_dropout", 0.0)
    if not 0.0 <= dropout < 1.0:
        raise InputError(f"{source} [world]: marker_dropout = {dropout}, expected 0 <= x < 1")
    if not 1 <= world.get("n_cameras", 6) <= 12:
        raise InputError(f"{source} [world]: n_cameras = {world['n_cameras']}, expected 1..12")
    for table, keys in (("audio", AUDIO_KEYS), ("motion", MOTION_KEYS)):
        bad = sorted(set(data.get(table, {})) - keys)
        if bad:
            raise InputError(f"{source} [{table}]: unknown keys {bad}; known: {sorted(keys)}")
    motion = data.get("motion", {})
    states = [motion.get(k) for k in ("n_states", "min_states", "max_states") if k in motion]
    if any(not isinstance(n, int) or not 1 <= n <= 40 for n in states):
        raise InputError(f"{source} [motion]: state counts {states} must be integers in 1..40")
    if motion.get("min_states", 2) > motion.get("max_states", 19):
        raise InputError(f"{source} [motion]: min_states > max_states")
    if motion.get("state_rule", "holds") not in ("holds", "saturation"):
        raise InputError(f"{source} [motion]: state_rule = {motion['state_rule']!r}, expected "
                         "'holds' or 'saturation' (dancebench.motion.selection.RULES)")
    if motion.get("switch", "beat") not in ("beat", "boundary"):
        raise InputError(f"{source} [motion]: switch = {motion['switch']!r}, expected "
                         "'beat' or 'boundary'")
    if not isinstance(motion.get("align", True), bool):
        raise InputError(f"{source} [motion]: align = {motion['align']!r}, expected true or "
                         "false")
    capture = config_from_dict(data.get("capture", {}), source=f"{source} [capture]")
    return BenchConfig(name=data.get("name", name or "default"), world=dict(world),
                       capture=capture, audio=dict(data.get("audio", {})),
                       motion=dict(data.get("motion", {})))


def load_bench_config(path):
    """Read a bench config TOML file."""
    path = Path(path)
    data = read_toml(path, "bench config")
    return bench_config_from_dict(data, source=str(path), name=path.stem)
