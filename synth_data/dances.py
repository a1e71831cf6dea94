"""Dance scenarios: beat-locked performances of the figures, and the paper's test tracks.

A performance (the training data of Ofli et al., ICASSP 2008) repeats one figure
(:mod:`synth_data.figures`) back to back to music of its genre (:mod:`synth_data.music`).
Frame ``k`` at ``t = k / fps`` is danced at beat phase ``phi(t)`` of the music's tempo
curve (:mod:`synth_data.tempo`), so every repetition starts on a beat and follows the
tempo; repetition ``r`` spans beats ``[r * beats, (r + 1) * beats)`` from the first beat.
Before the first beat the dancer is already moving (a lead-in repetition); repetitions
that end after the last frame are danced but not labelled. ``segments`` lists each
complete repetition as ``(figure, genre, start_frame, end_frame)`` with
``start_frame = round(t_start * fps)`` and end exclusive, so segment boundaries fall on
beats to within half a frame and consecutive segments touch.

Feet stay on the floor: :func:`plant_feet` sets the root height so the lower ankle is at
its rest height (0.07 m for the default body).

Tracks (music only) for the synthesis demonstrations:

- :func:`mixed_track` -- salsa, then belly, then salsa, with the genre intervals;
- :func:`tempo_ramp_track` -- salsa slowed down, then sped up (``slow-fast`` curve);
- :func:`unknown_track` -- music of neither training genre (genre ``none``): the card's
  unknown style, one no rule was designed against (card ``paper``: rock or waltz).

And music to train the genre models on (a labelled music collection, as the paper's
genre HMMs had): :func:`salsa_music_track` and :func:`belly_music_track`, one genre at
its typical tempo, option ``index`` (0, 1, ...) picking one of a seed's independent
tracks; their streams are derived with ``MUSIC_KEY``, so they never repeat the music of
a take or of a test track of any seed.

And :func:`bvh_take`, a take driven by a motion-capture clip (:mod:`synth_data.bvh`).

Every dance take and track is made from a *world card* (:mod:`synth_data.family`), the
world all scenarios of one seed share: its figure per genre (beats, key poses, hold
share), its music (typical tempo, spread, style, drift), the unknown style, the rig and
whether the dancer is drawn (:func:`synth_data.bodies.draw_body_spec`, per take, from the
take's stream) or the default body. Without a card a factory uses the paper's.

The ``*_take`` and ``*_track`` functions here are the scenario factories
``factory(preset, rng, *, card=None, **options)`` registered in
:mod:`synth_data.scenarios`, which draws ``card`` from the seed; held-out ``*-test`` takes
draw from a stream derived from, and independent of, the training stream of the same
seed. Options (``--set KEY=VALUE``) arrive as strings or JSON values and are converted
and checked here: dance takes ``bpm``, ``variability``, ``tempo_kind`` (default: ``drift``
when the card's music drifts, else ``constant``); ``tempo-ramp`` ``depth``; ``unknown``
``style``; ``bvh`` ``bvh`` (a file); ``*-music`` ``index``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synth_data import choreography, family, figures, music
from synth_data.bodies import default_body_spec, draw_body_spec
from synth_data.bvh import load_bvh, resample, retarget
from synth_data.errors import InputError
from synth_data.humanoid import Humanoid
from synth_data.performance import Performance, Track
from synth_data.skeleton import Skeleton
from synth_data.tempo import phase_to_time, tempo_curve, time_to_phase

#: A ``ramp`` tempo curve of a performance ends this many times faster than it starts.
RAMP_END = 1.1
#: The first beat falls within this interval (s) after the start of the audio.
FIRST_BEAT_S = (0.2, 0.6)
#: Spawn key of the held-out (``*-test``) streams.
HELD_OUT_KEY = 7919
#: Spawn key of the genre training music (``*-music``) streams.
MUSIC_KEY = 7927
#: Genres of the ``unknown`` track of the paper's card.
UNKNOWN_GENRES = ("rock", "waltz")


def _body(spec=None):
    return Skeleton(spec or default_body_spec(), source="dancer" if spec else "default body")


def _card(card):
    """The world card a factory was given: a card dict, ``"paper"`` or None (the paper's)."""
    if card is None or card == "paper":
        return family.world_card(None, "paper")
    if isinstance(card, str):
        raise InputError(f"option card={card!r}: a factory needs the drawn card of a seed "
                         f"(synth_data.family.world_card(seed, {card!r})), or 'paper'; "
                         f"scenarios.generate and build draw it from the seed")
    return family.check_card(card)


def plant_feet(body, angles):
    """Set the root height so the lower ankle stays at its rest height (MuJoCo kinematics).

    Parameters
    ----------
    body : synth_data.skeleton.Skeleton
        A body with ``root_tz``, ``l_ankle`` and ``r_ankle``.
    angles : np.ndarray [shape=(T, n_dof)]

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
        A copy with ``root_tz`` replaced, clipped to its limits.
    """
    angles = np.array(angles, dtype=float)
    tz = body.dof_names.index("root_tz")
    ankles = [body.joint_index("l_ankle"), body.joint_index("r_ankle")]
    humanoid = Humanoid(body)
    rest_height = humanoid.positions(body.rest_pose()[None])[0][0, ankles, 2].min()
    low = humanoid.positions(angles)[0][:, ankles, 2].min(axis=1)
    angles[:, tz] += rest_height - low
    return body.clip(angles)


def dance(figure, body, tempo, *, n_frames, fps, first_beat_s, variability=1.0, rng=None):
    """The figure danced back to back on the beats of a tempo curve.

    Parameters
    ----------
    figure : synth_data.figures.Figure
    body : synth_data.skeleton.Skeleton
    tempo : np.ndarray [shape=(K, 2)]
        The music's tempo curve, rows of ``(time_s, bpm)``.
    n_frames : int
        Number of frames T.
    fps : float
        Frame rate (Hz).
    first_beat_s : float
        Time of beat 0 (s); repetition 0 starts there.
    variability : float
        Per-repetition variation (see :func:`synth_data.figures.realise`).
    rng : None, int or np.random.Generator

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
    segments : list of (str, str, int, int)
        ``(figure, genre, start_frame, end_frame)`` of every complete repetition.

    Raises
    ------
    InputError
        If a repetition at the fastest tempo spans fewer frames than the figure has key
        poses in a group.
    """
    if int(n_frames) < 1 or not fps > 0:
        raise InputError(f"a dance needs n_frames >= 1 and fps > 0, got {n_frames} at {fps}")
    tempo = np.asarray(tempo, dtype=float)
    frames_per_rep = figure.beats * 60.0 / tempo[:, 1].max() * fps
    most = max(figure.n_keys(g) for g in figure.key_poses)
    if most > frames_per_rep:
        raise InputError(f"figure {figure.name!r} has {most} key poses per repetition but a "
                         f"repetition of {figure.beats} beats at {tempo[:, 1].max():g} BPM "
                         f"spans only {frames_per_rep:.1f} frames at {fps:g} fps; use at most "
                         f"{int(frames_per_rep)} key poses, a higher fps or a slower tempo")
    times = np.arange(int(n_frames)) / fps
    phase = time_to_phase(tempo, times, first_beat_s=first_beat_s)
    angles = plant_feet(body, figures.motion(figure, body, phase, variability=variability,
                                             rng=rng))
    n_reps = int(np.floor(phase[-1] / figure.beats))
    bounds = phase_to_time(tempo, np.arange(n_reps + 1) * figure.beats,
                           first_beat_s=first_beat_s)
    frames = np.round(bounds * fps).astype(int)
    segments = [(figure.name, figure.genre, int(a), int(b))
                for a, b in zip(frames[:-1], frames[1:], strict=True) if b <= n_frames]
    return angles, segments


def _float(options, key, default):
    value = options.pop(key, default)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"option {key}={value!r}: expected a number") from None


def _no_more(options, scenario):
    if options:
        raise InputError(f"scenario {scenario!r}: unknown options {sorted(options)}")


def _held_out(rng, *key):
    """An independent stream derived from ``rng`` (default: for the held-out test takes)."""
    return np.random.default_rng(np.random.SeedSequence(int(rng.integers(2**63)),
                                                        spawn_key=key or (HELD_OUT_KEY,)))


def _tempo(kind, bpm, duration_s, entry, rng):
    """The tempo curve of a take or section: ``kind``, a drift of the card's depth."""
    if kind == "drift":
        return tempo_curve("drift", bpm, duration_s, depth=entry["drift"], rng=rng)
    return tempo_curve(kind, bpm, duration_s, end_bpm=RAMP_END * bpm)


def performance(genre, preset, rng, *, scenario, card=None, bpm=None, variability=1.0,
                tempo_kind=None):
    """A dancer performing the genre's figure to synthesised music.

    Parameters
    ----------
    genre : {"salsa", "belly"}
    preset : synth_data.scenarios.Preset
        Uses ``n_frames``, ``fps`` and ``sample_rate``.
    rng : np.random.Generator
    scenario : str
        Name recorded in the performance.
    card : dict, optional
        The world card (default: the paper's): figure, music, rig and dancer.
    bpm : float, optional
        Tempo; drawn within the card's spread of its typical tempo when omitted.
    variability : float
        Per-repetition variation of the dancer.
    tempo_kind : {"constant", "ramp", "slow-fast", "drift"}, optional
        Shape of the tempo curve (a ramp ends ``RAMP_END`` times faster; a drift has the
        card's depth). Default: ``drift`` if the card's music drifts, else ``constant``.

    Returns
    -------
    Performance
        With the card, the dancer's ``body_spec`` (None: the default body) and the
        card's rig as ``rig_options``.
    """
    card = _card(card)
    entry = card["genres"][genre]
    tempo_rng, music_rng, motion_rng = rng.spawn(3)
    spec = draw_body_spec(rng.spawn(1)[0]) if card["dancer"] == "family" else None
    body = _body(spec)
    figure = choreography.card_figure(genre, entry, body)
    spread = entry["tempo_spread"]
    bpm = entry["bpm"] * (1 + tempo_rng.uniform(-spread, spread)) if bpm is None else bpm
    duration = preset.n_frames / preset.fps
    first_beat = float(tempo_rng.uniform(*FIRST_BEAT_S))
    if tempo_kind is None:
        tempo_kind = "drift" if entry["drift"] > 0 else "constant"
    tempo = _tempo(tempo_kind, bpm, duration, entry, tempo_rng)
    audio, beats = music.render(genre, tempo, duration_s=duration,
                                sample_rate=preset.sample_rate, first_beat_s=first_beat,
                                rng=music_rng, style=entry["style"])
    angles, segments = dance(figure, body, tempo, n_frames=preset.n_frames, fps=preset.fps,
                             first_beat_s=first_beat, variability=variability, rng=motion_rng)
    return Performance(
        scenario=scenario, audio=audio, sample_rate=preset.sample_rate, beats=beats,
        tempo=tempo, genres=[(0.0, duration, genre)], angles=angles, fps=preset.fps,
        segments=segments, keyposes={figure.name: figure.keypose_truth()},
        config={"genre": genre, "bpm": float(bpm), "tempo_kind": tempo_kind,
                "variability": float(variability), "first_beat_s": first_beat,
                "repetitions": len(segments)},
        card=card, body_spec=spec, rig_options=card["rig"])


def _dance_factory(genre, split):
    scenario = f"{genre}-{split}"

    def factory(preset, rng, *, card=None, **options):
        bpm = _float(options, "bpm", None) if "bpm" in options else None
        variability = _float(options, "variability", 1.0)
        tempo_kind = options.pop("tempo_kind", None)
        _no_more(options, scenario)
        stream = _held_out(rng) if split == "test" else rng
        return performance(genre, preset, stream, scenario=scenario, card=card,
                           variability=variability, bpm=bpm,
                           tempo_kind=None if tempo_kind is None else str(tempo_kind))

    factory.__name__ = f"{genre}_{split}_take"
    factory.__doc__ = (f"{genre.capitalize()} {split} take: the {genre} figure repeated to "
                       f"{genre} music (options: card, bpm, variability, tempo_kind).")
    return factory


salsa_train_take = _dance_factory("salsa", "train")
salsa_test_take = _dance_factory("salsa", "test")
belly_train_take = _dance_factory("belly", "train")
belly_test_take = _dance_factory("belly", "test")


# ---------------------------------------------------------------- tracks
def _sections(parts, preset, rng, scenario, card):
    """Music sections back to back, each ending on its own next beat.

    ``parts`` lists ``(genre, tempo_kind, bpm, fraction of the duration)``; a dance
    genre plays in the card's style, and a ``constant`` section drifts as the card says.
    Returns a Track.
    """
    total = preset.n_frames / preset.fps
    audio, beats, tempo, genres, start = [], [], [], [], 0.0
    for i, ((genre, kind, bpm, share), part_rng) in enumerate(
            zip(parts, rng.spawn(len(parts)), strict=True)):
        first = float(part_rng.uniform(*FIRST_BEAT_S)) if i == 0 else 0.0
        want = total - start if i == len(parts) - 1 else share * total
        entry = card["genres"].get(genre, {"style": None, "drift": 0.0})
        if kind == "constant" and entry["drift"] > 0:
            kind = "drift"
        curve = _tempo(kind, bpm, want, entry, part_rng)
        if i < len(parts) - 1:  # end on the beat after the wanted length
            n = np.ceil(time_to_phase(curve, [want], first_beat_s=first)[0])
            want = float(phase_to_time(curve, [n], first_beat_s=first)[0])
        samples = int(round((start + want) * preset.sample_rate)) - \
            int(round(start * preset.sample_rate))
        a, b = music.render(genre, curve, duration_s=samples / preset.sample_rate,
                            sample_rate=preset.sample_rate, first_beat_s=first, rng=part_rng,
                            style=entry["style"])
        audio.append(a)
        beats.append(b[b[:, 0] < want - 1e-9] + [start, 0.0])  # the next section's first beat
        tempo.append(curve + [start, 0.0])
        genres.append((start, start + want, genre))
        start += want
    return Track(scenario=scenario, audio=np.concatenate(audio)[:int(round(
        total * preset.sample_rate))], sample_rate=preset.sample_rate,
        beats=np.concatenate(beats), tempo=np.concatenate(tempo), genres=genres,
        config={"sections": [list(p) for p in parts]}, card=card)


def _typical(genre, rng, card):
    """A take's tempo of a dance genre: the card's typical tempo within its spread."""
    entry = card["genres"][genre]
    spread = entry["tempo_spread"]
    return entry["bpm"] * (1 + rng.uniform(-spread, spread))


def mixed_track(preset, rng, *, card=None, **options):
    """Salsa, then belly dance, then salsa (each about a third); genre intervals in truth."""
    _no_more(options, "mixed")
    card = _card(card)
    parts = [(g, "constant", _typical(g, rng, card), 1 / 3) for g in ("salsa", "belly", "salsa")]
    return _sections(parts, preset, rng, "mixed", card)


def tempo_ramp_track(preset, rng, *, card=None, **options):
    """Salsa slowed down, then sped up (option ``depth``, default 0.25 of the tempo)."""
    depth = _float(options, "depth", 0.25)
    _no_more(options, "tempo-ramp")
    card = _card(card)
    total = preset.n_frames / preset.fps
    bpm = _typical("salsa", rng, card)
    first = float(rng.uniform(*FIRST_BEAT_S))
    curve = tempo_curve("slow-fast", bpm, total, depth=depth)
    audio, beats = music.render("salsa", curve, duration_s=total,
                                sample_rate=preset.sample_rate, first_beat_s=first, rng=rng,
                                style=card["genres"]["salsa"]["style"])
    return Track(scenario="tempo-ramp", audio=audio, sample_rate=preset.sample_rate,
                 beats=beats, tempo=curve, genres=[(0.0, total, "salsa")],
                 config={"bpm": float(bpm), "depth": depth, "first_beat_s": first}, card=card)


def unknown_track(preset, rng, *, card=None, **options):
    """Music of neither training genre (genre ``none``): the card's unknown style.

    Option ``style`` picks one of the paper's (rock, waltz) or of the styles no rule
    saw (:data:`synth_data.music.UNKNOWN_STYLES`). Without it the paper's card draws rock
    or waltz from ``rng``. The tempo is the card's unknown tempo, or (paper) the style's
    typical tempo within the paper's spread.
    """
    card = _card(card)
    known = UNKNOWN_GENRES + tuple(music.UNKNOWN_STYLES)
    style = options.pop("style", None) or card["unknown"]["style"] or \
        UNKNOWN_GENRES[int(rng.integers(len(UNKNOWN_GENRES)))]
    _no_more(options, "unknown")
    if style not in known:
        raise InputError(f"unknown: style {style!r} not one of {known}")
    if card["unknown"]["bpm"] is not None:
        bpm = card["unknown"]["bpm"]
    else:
        bpm = music.GENRES[style]["bpm"] * (1 + rng.uniform(-family.TEMPO_SPREAD,
                                                             family.TEMPO_SPREAD))
    track = _sections([(style, "constant", bpm, 1.0)], preset, rng, "unknown", card)
    track.genres = [(a, b, "none") for a, b, _ in track.genres]
    track.config["style"] = style
    return track


def _music_factory(genre):
    scenario = f"{genre}-music"

    def factory(preset, rng, *, card=None, **options):
        index = _float(options, "index", 0)
        _no_more(options, scenario)
        if index < 0 or index != int(index):
            raise InputError(f"{scenario}: option index={index:g} must be a whole number >= 0")
        card = _card(card)
        stream = _held_out(rng, MUSIC_KEY, int(index))
        parts = [(genre, "constant", _typical(genre, stream, card), 1.0)]
        track = _sections(parts, preset, stream, scenario, card)
        track.config["index"] = int(index)
        return track

    factory.__name__ = f"{genre}_music_track"
    factory.__doc__ = (f"{genre.capitalize()} music alone, at the card's typical tempo and in "
                       f"its style, to train the genre models on (options: card, index).")
    return factory


salsa_music_track = _music_factory("salsa")
belly_music_track = _music_factory("belly")


# ---------------------------------------------------------------- real motion
def bvh_take(preset, rng, *, card=None, **options):
    """A take driven by a motion-capture clip (option ``bvh=FILE``), to salsa music.

    The clip is resampled to the preset's fps, retargeted onto the default body
    (:func:`synth_data.bvh.retarget`), its feet planted, and cut or held at its last
    frame to the preset's length. The music is synthesised salsa at the typical tempo;
    the motion is not locked to it, so there are no figure segments (one ``bvh``
    segment spans the take) and no key-pose truth. The clip is its own world: a
    ``card`` is accepted and ignored.
    """
    path = options.pop("bvh", None)
    _no_more(options, "bvh")
    if path is None:
        raise InputError("scenario 'bvh' needs a motion-capture file: --set bvh=FILE.bvh")
    body = _body()
    clip = load_bvh(path)
    angles = plant_feet(body, retarget(resample(clip, preset.fps), body))
    n = preset.n_frames
    angles = angles[np.minimum(np.arange(n), len(angles) - 1)]
    duration = n / preset.fps
    first = float(rng.uniform(*FIRST_BEAT_S))
    tempo = tempo_curve("constant", _typical("salsa", rng, _card(None)), duration)
    audio, beats = music.render("salsa", tempo, duration_s=duration,
                                sample_rate=preset.sample_rate, first_beat_s=first, rng=rng)
    return Performance(
        scenario="bvh", audio=audio, sample_rate=preset.sample_rate, beats=beats, tempo=tempo,
        genres=[(0.0, duration, "salsa")], angles=angles, fps=preset.fps,
        segments=[("bvh", "salsa", 0, n)], keyposes={},
        config={"bvh": Path(path).name, "bvh_frames": clip.n_frames, "bvh_fps": clip.fps})
