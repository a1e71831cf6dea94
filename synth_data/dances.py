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
when the card's music drifts, else ``constant``), ``turn_share``, ``max_turn_rate`` and
``travel_m`` (dancers who turn and travel, :mod:`synth_data.turns`; default: neither);
``tempo-ramp`` ``depth``; ``unknown`` ``style``; ``bvh`` ``bvh`` (a file); ``*-music`` ``index``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synth_data import choreography, figures, music, turns
from synth_data.bodies import default_body_spec, draw_body_spec
from synth_data.bvh import load_bvh, resample
from synth_data.errors import InputError
from synth_data.humanoid import Humanoid
from synth_data.joint_maps import choose_joint_map
from synth_data.options import (
    held_out_stream,
    no_more_options,
    option_float,
    section_tempo,
    typical_tempo,
    world_of,
)
from synth_data.performance import Performance
from synth_data.retarget import retarget
from synth_data.skeleton import Skeleton
from synth_data.tempo import phase_to_time, tempo_curve, time_to_phase

#: The first beat falls within this interval (s) after the start of the audio.
FIRST_BEAT_S = (0.2, 0.6)


def _body(spec=None):
    return Skeleton(spec or default_body_spec(), source="dancer" if spec else "default body")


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


def dance(figure, body, tempo, *, n_frames, fps, first_beat_s, variability=1.0, rng=None,
          turning=None, turn_rng=None):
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
    turning : dict, optional
        A card's ``turns`` entry: the dancer turns and travels
        (:func:`synth_data.turns.turn_dance`, drawn from ``turn_rng``); None: neither.
    turn_rng : np.random.Generator, optional

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
    segments : list of (str, str, int, int)
        ``(figure, genre, start_frame, end_frame)`` of every complete repetition.
    schedule : list of (float, float, float)
        Only with ``turning``: the turns, ``(start_beat, end_beat, turns)``.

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
    if turning is None:
        return angles, segments
    angles, schedule = turns.turn_dance(body, angles, turning, beats=figure.beats,
                                        beat_phase=phase, times=times,
                                        bpm_max=float(tempo[:, 1].max()), rng=turn_rng)
    return angles, segments, schedule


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
        The world card (default: the paper's): figure, music, rig, dancer and, if it has
        a ``turns`` entry, how the dancer turns and travels (:mod:`synth_data.turns`; the
        dancer's root yaw limits are widened, the turns are drawn after every other draw).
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
    card = world_of(card)
    entry = card["genres"][genre]
    tempo_rng, music_rng, motion_rng = rng.spawn(3)
    spec = draw_body_spec(rng.spawn(1)[0]) if card["dancer"] == "family" else None
    turning, turn_rng = card.get("turns"), None
    if turning is not None:  # after every other draw: a take without turns is unchanged
        spec, turn_rng = turns.turning_body_spec(spec or default_body_spec()), rng.spawn(1)[0]
    body = _body(spec)
    figure = choreography.card_figure(genre, entry, body)
    spread = entry["tempo_spread"]
    bpm = entry["bpm"] * (1 + tempo_rng.uniform(-spread, spread)) if bpm is None else bpm
    duration = preset.n_frames / preset.fps
    first_beat = float(tempo_rng.uniform(*FIRST_BEAT_S))
    if tempo_kind is None:
        tempo_kind = "drift" if entry["drift"] > 0 else "constant"
    tempo = section_tempo(tempo_kind, bpm, duration, entry, tempo_rng)
    audio, beats = music.render(genre, tempo, duration_s=duration,
                                sample_rate=preset.sample_rate, first_beat_s=first_beat,
                                rng=music_rng, style=entry["style"],
                                realism=preset.music_realism)
    danced = dance(figure, body, tempo, n_frames=preset.n_frames, fps=preset.fps,
                   first_beat_s=first_beat, variability=variability, rng=motion_rng,
                   turning=turning, turn_rng=turn_rng)
    angles, segments = danced[:2]
    config = {"genre": genre, "bpm": float(bpm), "tempo_kind": tempo_kind,
              "variability": float(variability), "first_beat_s": first_beat,
              "repetitions": len(segments)}
    if turning is not None:
        config["turns"] = _turn_record(danced[2], tempo, first_beat, preset.fps)
    return Performance(
        scenario=scenario, audio=audio, sample_rate=preset.sample_rate, beats=beats,
        tempo=tempo, genres=[(0.0, duration, genre)], angles=angles, fps=preset.fps,
        segments=segments, keyposes={figure.name: figure.keypose_truth()},
        config=config, card=card, body_spec=spec, rig_options=card["rig"])


def _turn_record(schedule, tempo, first_beat_s, fps):
    """The turns of a take for ``world.json``: beats, frames and signed turns."""
    record = []
    for start, end, n_turns in schedule:
        frames = np.round(phase_to_time(tempo, np.array([start, end]),
                                        first_beat_s=first_beat_s) * fps).astype(int)
        record.append({"start_beat": start, "end_beat": end, "start_frame": int(frames[0]),
                       "end_frame": int(frames[1]), "turns": n_turns})
    return record


def _with_turn_options(card, options):
    """The card with the turns of options ``turn_share``, ``max_turn_rate``, ``travel_m``.

    Nobody turns or travels unless ``turn_share`` or ``travel_m`` is above 0; the
    settings not given are drawn from the card's seed (:func:`synth_data.turns.draw_settings`).
    """
    share = option_float(options, "turn_share", 0.0)
    rate = option_float(options, "max_turn_rate", None) if "max_turn_rate" in options else None
    travel = option_float(options, "travel_m", None) if "travel_m" in options else None
    card = world_of(card)
    if share == 0.0 and not travel:
        return card
    return turns.with_turns(card, turns.draw_settings(card, share, max_turn_rate=rate,
                                                      travel_m=travel))


def _dance_factory(genre, split):
    scenario = f"{genre}-{split}"

    def factory(preset, rng, *, card=None, **options):
        bpm = option_float(options, "bpm", None) if "bpm" in options else None
        variability = option_float(options, "variability", 1.0)
        tempo_kind = options.pop("tempo_kind", None)
        card = _with_turn_options(card, options)
        no_more_options(options, scenario)
        stream = held_out_stream(rng) if split == "test" else rng
        return performance(genre, preset, stream, scenario=scenario, card=card,
                           variability=variability, bpm=bpm,
                           tempo_kind=None if tempo_kind is None else str(tempo_kind))

    factory.__name__ = f"{genre}_{split}_take"
    factory.__doc__ = (f"{genre.capitalize()} {split} take: the {genre} figure repeated to "
                       f"{genre} music (options: card, bpm, variability, tempo_kind, turn_share, "
                       f"max_turn_rate, travel_m).")
    return factory


salsa_train_take = _dance_factory("salsa", "train")
salsa_test_take = _dance_factory("salsa", "test")
belly_train_take = _dance_factory("belly", "train")
belly_test_take = _dance_factory("belly", "test")


# ---------------------------------------------------------------- real motion
def bvh_take(preset, rng, *, card=None, **options):
    """A take driven by a motion-capture clip (option ``bvh=FILE``), to salsa music.

    The clip is resampled to the preset's fps, retargeted onto the default body with the
    joint map of option ``skeleton`` (``auto``, ``cmu``, ``bandai``, ``mixamo``) or
    ``joint_map`` (a TOML file; :mod:`synth_data.joint_maps`), checked
    (:func:`synth_data.retarget.retarget`), its feet planted, and cut or held at its last
    frame to the preset's length. The music is synthesised salsa at the typical tempo;
    the motion is not locked to it, so there are no figure segments (one ``bvh``
    segment spans the take) and no key-pose truth. The clip is its own world: a
    ``card`` is accepted and ignored.
    """
    path = options.pop("bvh", None)
    skeleton = options.pop("skeleton", "auto")
    joint_map = options.pop("joint_map", None)
    no_more_options(options, "bvh")
    if path is None:
        raise InputError("scenario 'bvh' needs a motion-capture file: --set bvh=FILE.bvh")
    spec = turns.turning_body_spec(default_body_spec())  # real dancers turn
    body = _body(spec)
    clip = load_bvh(path)
    fit = retarget(resample(clip, preset.fps), body,
                   joint_map=choose_joint_map(clip, skeleton=skeleton, joint_map=joint_map))
    angles = plant_feet(body, fit.angles)
    n = preset.n_frames
    angles = angles[np.minimum(np.arange(n), len(angles) - 1)]
    duration = n / preset.fps
    first = float(rng.uniform(*FIRST_BEAT_S))
    tempo = tempo_curve("constant", typical_tempo("salsa", rng, world_of(None)), duration)
    audio, beats = music.render("salsa", tempo, duration_s=duration,
                                sample_rate=preset.sample_rate, first_beat_s=first, rng=rng,
                                realism=preset.music_realism)
    return Performance(
        scenario="bvh", audio=audio, sample_rate=preset.sample_rate, beats=beats, tempo=tempo,
        genres=[(0.0, duration, "salsa")], angles=angles, fps=preset.fps,
        segments=[("bvh", "salsa", 0, n)], keyposes={}, body_spec=spec,
        config={"bvh": Path(path).name, "bvh_frames": clip.n_frames, "bvh_fps": clip.fps,
                "bvh_skeleton": fit.skeleton, "bvh_units": fit.units,
                "bvh_limb_error_deg": round(fit.median_error_deg, 3),
                "bvh_retarget": fit.summary()})
