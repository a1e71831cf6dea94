"""Scenario registry and presets: what the world can perform, and at what scale.

A *scenario* is a small registered factory (dm_control ``suite`` style)::

    @register("random", kind="take", tags=("smoke",))
    def random_take(preset, rng, *, card=None, **options) -> Performance

``kind="take"`` factories return a :class:`~synth_data.performance.Performance` (motion,
music, labels, truth), which :func:`generate` renders into a take directory;
``kind="track"`` factories return a :class:`~synth_data.performance.Track` (music only),
written as a track directory. Factories draw all randomness from ``rng`` and produce
``round(preset.duration_s * preset.fps)`` frames of motion and audio at
``preset.sample_rate``.

Every scenario of one seed lives in one world: :func:`generate` and :func:`build` draw
the *world card* of the seed (:func:`synth_data.family.world_card`; option ``card``,
``family`` by default or ``paper``) and hand it to the factory as ``card``. Dance takes
and music tracks are made from it; ``random`` and ``bvh`` ignore it.

A :class:`Preset` fixes the scale of a take (length, frame rate, resolution, number of
cameras, codec) and the studio's degradations (``marker_dropout``, ``noise_sigma``).
Presets: ``smoke`` (CI: 4 s at 320x240), ``default`` (20 s at 640x480) and ``paper``
(300 s at 640x480, six cameras at 30 fps as in Ofli et al. 2008). Any preset field can
be overridden per call (``generate(..., width=160)``, CLI ``--set width=160``); the
remaining options go to the factory. Everything used is recorded in ``take.json``.

This module offers :func:`register`, :func:`get`, :func:`names`, :class:`Preset`,
:data:`PRESETS`, :func:`get_preset`, :func:`generate` and :func:`build` (the same
scenario in memory, without rendering).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from synth_data import dances, family, music, tracks
from synth_data.bodies import default_body_spec
from synth_data.errors import InputError, UnknownNameError
from synth_data.motion import random_motion
from synth_data.performance import Performance
from synth_data.realism import settings as realism_settings
from synth_data.skeleton import Skeleton

KINDS = ("take", "track")


@dataclass(frozen=True)
class Preset:
    """The scale of a take and the studio's degradations.

    Attributes
    ----------
    name : str
    duration_s : float
        Length of one take (s).
    fps : float
        Camera frame rate (Hz).
    sample_rate : int
        Audio sample rate (Hz).
    width, height : int
        Image size of every camera (pixels).
    n_cameras : int
        Number of cameras in the rig.
    lossless : bool
        Write FFV1 ``.mkv`` videos instead of lossy ``mp4v`` ``.mp4``.
    marker_dropout : float
        Fraction of (camera, frame, marker) marker drawings hidden (painted as body).
    noise_sigma : float
        Standard deviation of Gaussian pixel noise added to every frame (0-255 scale).
    music_realism : str
        How the music is made (:data:`synth_data.music.REALISMS`): ``studio``
        (synthesised), ``lab`` (sampled instruments in a room, mastered) or ``field``
        (a larger room, crowd noise, MP3 coding).
    realism : str
        Realism level, ``studio`` (the ideal), ``lab`` or ``field``
        (:data:`synth_data.realism.LEVELS`): the effects below that are left negative.
    shutter_s : float
        Exposure time (s) of the motion blur, 0 for none; negative: the level's.
    full_well_e, read_noise_e : float
        Sensor noise (electrons at white, read noise), full well 0 for none; negative:
        the level's.
    bitrate_mbps : float
        H.264 bitrate (Mbit/s) of lossy videos, 0 for ``mp4v``; negative: the level's.
    calibration : bool
        Also film a ChArUco calibration session into ``calib/`` (:mod:`synth_data.calibration`).
    calibration_frames : int
        Frames of that session.
    lit_markers, head : float
        Markers shaded as painted balls, a head on the humanoid: 1 on, 0 off; negative:
        the level's.
    key_light_k : float
        Colour temperature (K) of the key light, 0 for white; negative: drawn from the
        level's range by the take's seed (as are the next two).
    light_drop : float
        Fraction of the lights' brightness lost, steadily, by the take's end.
    lens_distortion : float
        Barrel distortion at the image corner, a fraction of its radius; 0 for none.
    """

    name: str
    duration_s: float
    fps: float = 30.0
    sample_rate: int = 16000
    width: int = 640
    height: int = 480
    n_cameras: int = 6
    lossless: bool = False
    marker_dropout: float = 0.0
    noise_sigma: float = 0.0
    music_realism: str = "studio"
    realism: str = "studio"
    shutter_s: float = -1.0
    full_well_e: float = -1.0
    read_noise_e: float = -1.0
    bitrate_mbps: float = -1.0
    calibration: bool = False
    calibration_frames: int = 90
    lit_markers: float = -1.0
    key_light_k: float = -1.0
    light_drop: float = -1.0
    head: float = -1.0
    lens_distortion: float = -1.0

    def __post_init__(self):
        if self.music_realism not in music.REALISMS:
            raise InputError(f"preset {self.name!r}: music_realism {self.music_realism!r} not "
                             f"one of {', '.join(music.REALISMS)}")
        numbers = (self.duration_s, self.fps, self.marker_dropout, self.noise_sigma)
        checks = [all(math.isfinite(v) for v in numbers),
                  self.duration_s > 0, self.fps > 0, self.sample_rate > 0, self.width >= 16,
                  self.height >= 16, self.n_cameras >= 1, 0.0 <= self.marker_dropout <= 1.0,
                  self.noise_sigma >= 0.0]
        if not all(checks):
            raise InputError(f"preset {self.name!r}: invalid values {dataclasses.asdict(self)}; "
                             "expected finite numbers: duration_s, fps, sample_rate > 0, "
                             "width and height >= 16, n_cameras >= 1, 0 <= marker_dropout "
                             "<= 1, noise_sigma >= 0")
        realism_settings(self)  # a known level, effects in range

    @property
    def n_frames(self):
        """Number of frames of one take."""
        return max(1, int(round(self.duration_s * self.fps)))

    def replace(self, **overrides):
        """A copy with some fields overridden, values coerced to the field types.

        Raises
        ------
        InputError
            A value cannot be converted to its field's type.
        """
        types = {f.name: f.type for f in dataclasses.fields(self)}
        coerced = {}
        for key, value in overrides.items():
            kind = {"str": str, "float": float, "int": int, "bool": _to_bool}[types[key]]
            try:
                coerced[key] = kind(value)
            except (TypeError, ValueError):
                raise InputError(f"preset field {key}={value!r}: expected a {types[key]}") from None
        return dataclasses.replace(self, **coerced)


def _to_bool(value):
    if isinstance(value, str):
        if value.lower() in ("1", "true", "yes", "on"):
            return True
        if value.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError(value)
    return bool(value)


#: The named presets.
PRESETS = {
    "smoke": Preset("smoke", duration_s=4.0, width=320, height=240),
    "default": Preset("default", duration_s=20.0),
    "paper": Preset("paper", duration_s=300.0),
}

_REGISTRY = {}


@dataclass(frozen=True)
class _Entry:
    name: str
    factory: object
    kind: str
    tags: tuple


def register(name, *, kind="take", tags=()):
    """Register a scenario factory under ``name`` (decorator).

    Parameters
    ----------
    name : str
    kind : {"take", "track"}
        What the factory returns: a Performance (rendered into a take) or a Track.
    tags : tuple of str
        Free labels, e.g. ``("smoke", "paper")``, for :func:`names`.
    """
    if kind not in KINDS:
        raise InputError(f"scenario {name!r}: kind {kind!r} not one of {KINDS}")

    def decorate(factory):
        if name in _REGISTRY:
            raise InputError(f"scenario {name!r} is already registered")
        _REGISTRY[name] = _Entry(name, factory, kind, tuple(tags))
        return factory

    return decorate


def get(name):
    """The registry entry of a scenario (``.factory``, ``.kind``, ``.tags``)."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownNameError("scenario", name, _REGISTRY) from None


def names(tag=None):
    """Sorted names of the registered scenarios, optionally only those with ``tag``."""
    return sorted(n for n, e in _REGISTRY.items() if tag is None or tag in e.tags)


def get_preset(name):
    """A preset by name; a :class:`Preset` is returned unchanged."""
    if isinstance(name, Preset):
        return name
    try:
        return PRESETS[name]
    except KeyError:
        raise UnknownNameError("preset", name, PRESETS) from None


def generate(name, *, preset, seed, out, force=False, workers=None, progress=True, **options):
    """Build a scenario and write it as a take (or track) directory.

    Parameters
    ----------
    name : str
        A registered scenario.
    preset : str or Preset
    seed : int
        Root seed; the scenario and the studio (noise, dropout) get independent streams.
    out : str or Path
        Target directory; written atomically.
    force : bool
        Replace an existing directory at ``out``.
    workers : int, optional
        Render processes (default: up to 2, never more than the cameras).
    progress : bool
        Show a progress bar while rendering.
    **options
        Preset field overrides (``width=160``, ``marker_dropout=0.1``, ...); ``card``
        (``family`` or ``paper``) names the world card drawn from ``seed``; the rest are
        passed to the scenario factory.

    Returns
    -------
    Path
        The written directory.
    """
    from synth_data import take  # the writer imports the renderer; keep the registry light

    made, preset, studio_seq = _made(name, preset, seed, options)
    if get(name).kind == "track":
        return take.write_track(made, out, preset=preset, seed=seed, force=force)
    return take.write_take(made, out, preset=preset, seed=seed, force=force, workers=workers,
                           rng=np.random.default_rng(studio_seq), progress=progress)


def build(name, *, preset, seed, **options):
    """A scenario made in memory exactly as :func:`generate` seeds it, without the studio.

    Parameters are those of :func:`generate`; nothing is rendered or written.

    Returns
    -------
    made : synth_data.performance.Track or synth_data.performance.Performance
    """
    return _made(name, preset, seed, options)[0]


def _made(name, preset, seed, options):
    """The scenario, its preset and the studio's seed stream, from ``generate``'s options."""
    fields = {f.name for f in dataclasses.fields(Preset)} - {"name"}
    preset = get_preset(preset).replace(**{k: v for k, v in options.items() if k in fields})
    factory_options = {k: v for k, v in options.items() if k not in fields}
    card = family.world_card(seed, str(factory_options.pop("card", "family")))
    scenario_seq, studio_seq = np.random.SeedSequence(int(seed)).spawn(2)
    made = get(name).factory(preset, np.random.default_rng(scenario_seq), card=card,
                             **factory_options)
    made.config = {**made.config, **factory_options}
    return made, preset, studio_seq


# ---------------------------------------------------------------------- scenarios
def click_track(beat_times_s, n_samples, sample_rate, *, downbeat_every=4, rng=None,
                noise_level=0.01):
    """A metronome: short decaying tone bursts on the beats over faint white noise.

    Parameters
    ----------
    beat_times_s : np.ndarray [shape=(B,)]
    n_samples : int
    sample_rate : int
    downbeat_every : int
        Beats per bar; downbeats click at 1.5 kHz, other beats at 1 kHz.
    rng : np.random.Generator or seed
    noise_level : float
        Standard deviation of the background noise.

    Returns
    -------
    audio : np.ndarray [shape=(n_samples,)]
        Samples in [-1, 1].
    """
    rng = np.random.default_rng(rng)
    audio = noise_level * rng.standard_normal(n_samples)
    t = np.arange(int(0.05 * sample_rate)) / sample_rate
    for i, start in enumerate(np.round(np.asarray(beat_times_s) * sample_rate).astype(int)):
        freq = 1500.0 if i % downbeat_every == 0 else 1000.0
        burst = 0.6 * np.sin(2 * np.pi * freq * t) * np.exp(-t / 0.01)
        stop = min(n_samples, start + len(burst))
        audio[start:stop] += burst[:stop - start]
    return np.clip(audio, -1.0, 1.0)


@register("random", kind="take", tags=("smoke", "studio"))
def random_take(preset, rng, *, card=None, tempo_bpm=None, knot_interval_s=1.0):
    """Smooth random motion within the joint limits to a click track.

    Parameters
    ----------
    preset : Preset
    rng : np.random.Generator
    card : dict, optional
        Ignored: the random dancer, its clicks and the preset's rig are not drawn from
        the world card.
    tempo_bpm : float, optional
        Click tempo; drawn from 60-200 BPM when omitted.
    knot_interval_s : float
        Spacing of the motion's random knots (s).

    Returns
    -------
    Performance
        One segment (figure ``random``, genre ``none``), 4/4 bars of clicks.
    """
    motion_rng, audio_rng = rng.spawn(2)
    body = Skeleton(default_body_spec(), source="default body")
    angles = random_motion(body, preset.n_frames, fps=preset.fps, rng=motion_rng,
                           knot_interval_s=float(knot_interval_s))
    bpm = float(tempo_bpm) if tempo_bpm is not None else float(rng.uniform(60.0, 200.0))
    duration = preset.n_frames / preset.fps
    times = np.arange(0.0, duration, 60.0 / bpm)
    beats = np.column_stack([times, np.arange(len(times)) % 4 + 1.0])
    n_samples = int(round(duration * preset.sample_rate))
    audio = click_track(times, n_samples, preset.sample_rate, rng=audio_rng)
    return Performance(scenario="random", audio=audio, sample_rate=preset.sample_rate,
                       beats=beats, tempo=np.array([[0.0, bpm]]),
                       genres=[(0.0, duration, "none")], angles=angles, fps=preset.fps,
                       segments=[("random", "none", 0, preset.n_frames)],
                       keyposes={}, config={"tempo_bpm": bpm, "knot_interval_s": knot_interval_s})


# The paper's scenarios: factories in synth_data.dances.
for _name, _kind, _tags, _factory in (
        ("salsa-train", "take", ("dance", "train", "paper"), dances.salsa_train_take),
        ("belly-train", "take", ("dance", "train", "paper"), dances.belly_train_take),
        ("salsa-test", "take", ("dance", "test", "paper"), dances.salsa_test_take),
        ("belly-test", "take", ("dance", "test", "paper"), dances.belly_test_take),
        ("bvh", "take", ("dance", "real"), dances.bvh_take),
        ("mixed", "track", ("music", "demo", "paper"), tracks.mixed_track),
        ("tempo-ramp", "track", ("music", "demo", "paper"), tracks.tempo_ramp_track),
        ("unknown", "track", ("music", "demo", "paper"), tracks.unknown_track),
        ("salsa-music", "track", ("music", "train"), tracks.salsa_music_track),
        ("belly-music", "track", ("music", "train"), tracks.belly_music_track)):
    register(_name, kind=_kind, tags=_tags)(_factory)
