"""Music tracks of the world: the paper's test tracks and the genre training music.

Tracks (music only) for the synthesis demonstrations:

- :func:`mixed_track` -- salsa, then belly, then salsa, with the genre intervals;
- :func:`tempo_ramp_track` -- salsa slowed down, then sped up (``slow-fast`` curve);
- :func:`unknown_track` -- music of neither training genre (genre ``none``): the card's
  unknown style, one no rule was designed against (card ``paper``: rock or waltz), or
  (option ``style=rubato``, at ``lab`` or ``field`` music realism) a piece with no pulse.

And music to train the genre models on (a labelled music collection, as the paper's
genre HMMs had): :func:`salsa_music_track` and :func:`belly_music_track`, one genre at
its typical tempo, option ``index`` (0, 1, ...) picking one of a seed's independent
tracks; their streams are derived with ``MUSIC_KEY``, so they never repeat the music of
a take or of a test track of any seed.
"""

from __future__ import annotations

import numpy as np

from synth_data import family, music
from synth_data.errors import InputError
from synth_data.options import (
    held_out_stream,
    no_more_options,
    option_float,
    section_tempo,
    typical_tempo,
    world_of,
)
from synth_data.performance import Track
from synth_data.tempo import phase_to_time, tempo_curve, time_to_phase

#: The first beat falls within this interval (s) after the start of the audio.
FIRST_BEAT_S = (0.2, 0.6)
#: Spawn key of the genre training music (``*-music``) streams.
MUSIC_KEY = 7927
#: Nominal tempo of a ``rubato`` section (its notes ignore the tempo curve).
RUBATO_BPM = 100.0
#: Genres of the ``unknown`` track of the paper's card.
UNKNOWN_GENRES = ("rock", "waltz")


def sections(parts, preset, rng, scenario, card):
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
        curve = section_tempo(kind, bpm, want, entry, part_rng)
        if i < len(parts) - 1:  # end on the beat after the wanted length
            n = np.ceil(time_to_phase(curve, [want], first_beat_s=first)[0])
            want = float(phase_to_time(curve, [n], first_beat_s=first)[0])
        samples = int(round((start + want) * preset.sample_rate)) - \
            int(round(start * preset.sample_rate))
        a, b = music.render(genre, curve, duration_s=samples / preset.sample_rate,
                            sample_rate=preset.sample_rate, first_beat_s=first, rng=part_rng,
                            style=entry["style"], realism=preset.music_realism)
        audio.append(a)
        beats.append(b[b[:, 0] < want - 1e-9] + [start, 0.0])  # the next section's first beat
        tempo.append(curve + [start, 0.0])
        genres.append((start, start + want, genre))
        start += want
    return Track(scenario=scenario, audio=np.concatenate(audio)[:int(round(
        total * preset.sample_rate))], sample_rate=preset.sample_rate,
        beats=np.concatenate(beats), tempo=np.concatenate(tempo), genres=genres,
        config={"sections": [list(p) for p in parts]}, card=card)


def mixed_track(preset, rng, *, card=None, **options):
    """Salsa, then belly dance, then salsa (each about a third); genre intervals in truth."""
    no_more_options(options, "mixed")
    card = world_of(card)
    parts = [(g, "constant", typical_tempo(g, rng, card), 1 / 3)
             for g in ("salsa", "belly", "salsa")]
    return sections(parts, preset, rng, "mixed", card)


def tempo_ramp_track(preset, rng, *, card=None, **options):
    """Salsa slowed down, then sped up (option ``depth``, default 0.25 of the tempo)."""
    depth = option_float(options, "depth", 0.25)
    no_more_options(options, "tempo-ramp")
    card = world_of(card)
    total = preset.n_frames / preset.fps
    bpm = typical_tempo("salsa", rng, card)
    first = float(rng.uniform(*FIRST_BEAT_S))
    curve = tempo_curve("slow-fast", bpm, total, depth=depth)
    audio, beats = music.render("salsa", curve, duration_s=total,
                                sample_rate=preset.sample_rate, first_beat_s=first, rng=rng,
                                style=card["genres"]["salsa"]["style"],
                                realism=preset.music_realism)
    return Track(scenario="tempo-ramp", audio=audio, sample_rate=preset.sample_rate,
                 beats=beats, tempo=curve, genres=[(0.0, total, "salsa")],
                 config={"bpm": float(bpm), "depth": depth, "first_beat_s": first}, card=card)


def unknown_track(preset, rng, *, card=None, **options):
    """Music of neither training genre (genre ``none``): the card's unknown style.

    Option ``style`` picks one of the paper's (rock, waltz) or of the styles no rule
    saw (:data:`synth_data.music.UNKNOWN_STYLES`), or, at a recorded-sounding
    ``music_realism``, ``rubato`` (no steady pulse: no truth beats). Without it the
    paper's card draws rock or waltz from ``rng``. The tempo is the card's unknown
    tempo, or (paper) the style's typical tempo within the paper's spread.
    """
    card = world_of(card)
    known = UNKNOWN_GENRES + tuple(music.UNKNOWN_STYLES)
    if preset.music_realism != "studio":
        known += (music.RUBATO,)
    style = options.pop("style", None) or card["unknown"]["style"] or \
        UNKNOWN_GENRES[int(rng.integers(len(UNKNOWN_GENRES)))]
    no_more_options(options, "unknown")
    if style not in known:
        raise InputError(f"unknown: style {style!r} not one of {known}")
    if card["unknown"]["bpm"] is not None:
        bpm = card["unknown"]["bpm"]
    elif style == music.RUBATO:  # unmetred: the curve only sets the section's length
        bpm = RUBATO_BPM
    else:
        bpm = music.GENRES[style]["bpm"] * (1 + rng.uniform(-family.TEMPO_SPREAD,
                                                             family.TEMPO_SPREAD))
    track = sections([(style, "constant", bpm, 1.0)], preset, rng, "unknown", card)
    track.genres = [(a, b, "none") for a, b, _ in track.genres]
    track.config["style"] = style
    return track


def _music_factory(genre):
    scenario = f"{genre}-music"

    def factory(preset, rng, *, card=None, **options):
        index = option_float(options, "index", 0)
        no_more_options(options, scenario)
        if index < 0 or index != int(index):
            raise InputError(f"{scenario}: option index={index:g} must be a whole number >= 0")
        card = world_of(card)
        stream = held_out_stream(rng, MUSIC_KEY, int(index))
        parts = [(genre, "constant", typical_tempo(genre, stream, card), 1.0)]
        track = sections(parts, preset, stream, scenario, card)
        track.config["index"] = int(index)
        return track

    factory.__name__ = f"{genre}_music_track"
    factory.__doc__ = (f"{genre.capitalize()} music alone, at the card's typical tempo and in "
                       f"its style, to train the genre models on (options: card, index).")
    return factory


salsa_music_track = _music_factory("salsa")
belly_music_track = _music_factory("belly")
