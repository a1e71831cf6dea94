"""Arrangements: the world's styles as MIDI-like note lists on the beat phase of a tempo map.

An arrangement is what a band plays, written down before anything sounds: a
:data:`NOTE_DTYPE` array of notes, each with its onset (s), duration (s), pitch (MIDI
note number; for drums the General MIDI percussion key), velocity (1-127) and General
MIDI program (0-127, or :data:`DRUMS` for the percussion kit). The instruments
(:mod:`synth_data.instruments`) turn it into sound.

Notes are placed as the synthesised music places its hits (:class:`synth_data.mix.Mix`
carries a genre's native-meter pattern to the style's meter, swings the off-beat eighths
and plans the harmonic rhythm), then performed:

- *timing* -- each onset is displaced by independent Gaussian noise of the style's
  ``timing_sd_s`` (drawn per seed when the style leaves it open), as the studio level;
- *dynamics* -- velocity is the part's level (log-normal per seed) times a metrical
  accent (downbeat, other beats, off-beats; :data:`ACCENTS`), a log-normal per-note
  spread and a slow phrase swell of a depth drawn per seed (:data:`PHRASE_DEPTH`)
  (Friberg, Bresin and Sundberg 2006 list these as the main rules of expressive
  performance).

The styles (:data:`ARRANGERS`) are those of :mod:`synth_data.patterns` played by General
MIDI instruments: salsa (clave, cowbell, conga tumbao, timbales, bass tumbao, piano
montuno, brass), belly (darbuka doum and tek, riq, a string drone, oud-like guitar and
qanun-like dulcimer melody, strings), rock, waltz, techno, bossa, reggae and jazz; and
``rubato``, a piano piece with no steady pulse (onsets at intervals drawn from a
wandering, unmetred tempo), whose beats are empty. Every style with a pulse has an
*anchor* part that sounds every beat, in every meter; the other parts rest in whole
phrases of ``PHRASE_BARS`` bars now and then (entries, breaks, drop-outs: a form, not a
loop).

References
----------
A. Friberg, R. Bresin and J. Sundberg, "Overview of the KTH rule system for musical
performance", Advances in Cognitive Psychology 2(2-3), 2006.
"""

from __future__ import annotations

import numpy as np

from synth_data.mix import Mix
from synth_data.tempo import phase_to_time

#: One note of an arrangement.
NOTE_DTYPE = np.dtype([("onset_s", "f8"), ("duration_s", "f8"), ("pitch", "i2"),
                       ("velocity", "i2"), ("program", "i2")])
#: ``program`` of the General MIDI percussion kit (MIDI channel 10).
DRUMS = -1
#: Velocity factors of a note on the downbeat, on another beat and off the beat.
ACCENTS = (1.25, 1.1, 1.0)
#: Log-normal spread of each note's velocity and of a part's level per seed.
VELOCITY_SD = 0.12
LEVEL_SD = 0.15
#: Range of the phrase swell's depth (relative velocity) and its period (bars).
PHRASE_DEPTH = (0.0, 0.25)
PHRASE_BARS = 4
#: Range of the share of phrases in which a part that is not the anchor rests (the
#: arrangement's form: entries, breaks and drop-outs).
REST_SHARE = (0.0, 0.3)
#: Mean inter-onset interval range (s) of the rubato piece, and its spread (log-normal sd).
RUBATO_IOI_S = (0.35, 0.9)
RUBATO_IOI_SD = 0.6

# General MIDI percussion keys and programs used below.
KICK, SIDE_STICK, SNARE, CLAP, HAT, PEDAL_HAT, OPEN_HAT = 36, 37, 38, 39, 42, 44, 46
CRASH, RIDE, TAMBOURINE, COWBELL = 49, 51, 54, 56
CONGA_MUTE, CONGA_OPEN, CONGA_LOW, TIMBALE_HI, TIMBALE_LO = 62, 63, 64, 65, 66
SHAKER, CLAVES, DEEP_KICK = 70, 75, 35
PIANO, ORGAN, NYLON, DIST_GUITAR, MUTED_GUITAR = 0, 16, 24, 30, 28
UPRIGHT, FINGER_BASS, SYNTH_BASS = 32, 33, 38
STRINGS, PIZZICATO, BRASS, FLUTE, SAW, PAD, DULCIMER, SAX = 48, 45, 61, 73, 81, 89, 15, 65


class Score:
    """Notes of one arrangement: a :class:`~synth_data.mix.Mix` for placement, a note list.

    Parameters
    ----------
    mix : synth_data.mix.Mix
        Tempo map, style (meter, swing, harmony, timing noise) and the random source.
    """

    def __init__(self, mix):
        self.m = mix
        self.rng = mix.rng
        self.depth = float(self.rng.uniform(*PHRASE_DEPTH))
        self.swell = float(self.rng.uniform(0, 2 * np.pi))
        self.rest_share = float(self.rng.uniform(*REST_SHARE))
        self.parts = []

    def add(self, phases, pitch, velocity, program, *, length=0.5, level=None, anchor=False):
        """Play ``pitch`` (scalar or per phase) at the grid ``phases``, ``length`` beats long.

        Onsets are swung, then displaced by the timing noise; velocity (``velocity`` of
        1 = 127) gets the part's level, the metrical accent, the phrase swell and the
        per-note spread. A part that is not the style's ``anchor`` (the one sounding
        every beat) rests in whole phrases (:meth:`resting`).
        """
        phases = np.atleast_1d(np.asarray(phases, dtype=float))
        pitch = np.broadcast_to(pitch, phases.shape)
        if not anchor:
            playing = ~self.resting(phases)
            phases, pitch = phases[playing], pitch[playing]
        if len(phases) == 0:
            return
        m = self.m
        swung = m.swung(phases)
        on = phase_to_time(m.tempo, swung, first_beat_s=m.first_beat_s)
        off = phase_to_time(m.tempo, swung + length, first_beat_s=m.first_beat_s)
        on = np.maximum(on + m.timing_sd * self.rng.standard_normal(len(on)), 0.0)
        level = float(np.exp(LEVEL_SD * self.rng.standard_normal())) if level is None else level
        beat = np.isclose(phases, np.round(phases))
        accent = np.where(beat & np.isclose(phases % m.bar, 0.0), ACCENTS[0],
                          np.where(beat, ACCENTS[1], ACCENTS[2]))
        swell = 1.0 + self.depth * np.sin(2 * np.pi * phases / (PHRASE_BARS * m.bar) + self.swell)
        spread = np.exp(VELOCITY_SD * self.rng.standard_normal(len(on)))
        notes = np.zeros(len(on), NOTE_DTYPE)
        notes["onset_s"] = on
        notes["duration_s"] = np.maximum(off - on, 0.02)
        notes["pitch"] = np.clip(pitch, 0, 127)
        notes["velocity"] = np.clip(np.round(127 * velocity * level * accent * swell * spread),
                                    1, 127)
        notes["program"] = program
        self.parts.append(notes)

    def resting(self, phases):
        """Whether a part rests at each phase, drawn per part and phrase.

        A part rests in a phrase of ``PHRASE_BARS`` bars with probability ``rest_share``
        (drawn per track in ``REST_SHARE``).
        """
        phrase = np.floor(np.asarray(phases) / (PHRASE_BARS * self.m.bar)).astype(int)
        n = int(phrase.max()) + 1 if len(phrase) else 0
        rests = self.rng.random(n) < self.rest_share
        return rests[phrase] if n else np.zeros(0, bool)

    def drums(self, phases, key, velocity, **kw):
        """Percussion ``key`` of the General MIDI kit at ``phases``."""
        self.add(phases, key, velocity, DRUMS, length=kw.pop("length", 0.25), **kw)

    def chords(self, phases, roots, intervals, velocity, program, **kw):
        """A chord on each phase: the root sounding there plus ``intervals`` (semitones).

        The chord's notes rest together (one draw of :meth:`resting` for the chord).
        """
        phases = np.atleast_1d(np.asarray(phases, dtype=float))
        phases = phases[~self.resting(phases)]
        root = self.m.chord(phases, roots)
        for i in intervals:
            self.add(phases, root + i, velocity, program, anchor=True, **kw)

    def notes(self, duration_s):
        """All notes starting before ``duration_s``, in onset order."""
        every = np.concatenate(self.parts) if self.parts else np.zeros(0, NOTE_DTYPE)
        every = every[every["onset_s"] < duration_s]
        return every[np.argsort(every["onset_s"], kind="stable")]


# ---------------------------------------------------------------- styles
def _salsa(s, key, rng):
    m = s.m
    roots = key + np.array([0, 5, 7, 5])
    s.drums(m.positions([0, 1.5, 3, 5, 6], 8), CLAVES, 0.7)
    s.drums(m.beat_grid(), COWBELL, 0.6, anchor=True)
    s.drums(m.positions([0, 0.5, 1.5, 2, 2.5], 4), CONGA_MUTE, 0.35)
    s.drums(m.positions([1], 4), CONGA_MUTE, 0.75)
    s.drums(m.positions([3, 3.5], 4), CONGA_OPEN, 0.7)
    s.drums(m.positions([0, 1, 1.5, 2.5, 3], 4), TIMBALE_HI, 0.4)
    if rng.random() < 0.5:
        s.drums(m.positions([3.5], 8), TIMBALE_LO, 0.7)
    bass = m.positions([1.5, 3], 4)
    s.add(bass, m.chord(bass + 0.5, roots - 24), 0.8, UPRIGHT, length=1.4)
    montuno = m.positions([0, 1, 1.5, 2.5, 3, 3.5], 4)
    offsets = np.array([0, 4, 7, 12, 7, 4])[np.round(montuno * 2).astype(int) % 6]
    for octave in (0, 12):
        s.add(montuno, m.chord(montuno, roots) + offsets + octave, 0.5, PIANO, length=0.4)
    brass = m.positions([0.5, 1.5, 2, 3.5], 8)
    s.chords(brass, roots + 12, (0, 4, 7), 0.5, BRASS, length=0.3)


def _belly(s, key, rng):
    m = s.m
    s.drums(m.positions([0, 2], 4), CONGA_LOW, 0.85)
    s.drums(m.positions([0, 2], 4), DEEP_KICK, 0.5)
    s.drums(m.positions([0.5, 1.5, 3], 4), CONGA_MUTE, 0.7)
    s.drums(m.beat_grid(), TAMBOURINE, 0.5, anchor=True)
    fills = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    s.drums(fills[rng.random(len(fills)) < 0.5], TAMBOURINE, 0.25)
    changes = m.chord_onsets() if m.chord_every is not None else m.positions([0], 16)
    drone = m.chord(changes, key - 12 + np.array([0, 5, 0, 7])) if m.chord_every else \
        np.full(len(changes), key - 12)
    long = (m.chord_every or 16) if m.chord_every != "irregular" else 4
    for interval in (0, 7):
        s.add(changes, drone + interval, 0.4, STRINGS, length=long)
    hijaz = key + np.array([0, 1, 4, 5, 7, 8, 10, 12])
    phases = m.beat_grid()
    walk = np.clip(np.cumsum(rng.integers(-1, 2, len(phases))), -3, 4) + 3
    keep = rng.random(len(phases)) < 0.7
    melody = hijaz[walk % len(hijaz)]
    s.add(phases[keep], melody[keep], 0.6, NYLON, length=0.9)
    runs = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    if len(runs):
        near = np.clip(np.searchsorted(phases, runs), 0, len(phases) - 1)
        s.add(runs, melody[near] + 12, 0.4, DULCIMER, length=0.4)


def _rock(s, key, rng):
    m = s.m
    s.drums(m.positions([0, 2] + ([2.5] if rng.random() < 0.5 else []), 4), KICK, 0.9)
    s.drums(m.positions([1, 3], 4), SNARE, 0.85)
    s.drums(m.eighth_grid(), HAT, 0.45, anchor=True)
    s.drums(m.every_bar([0])[::4], CRASH, 0.6)
    roots = key + np.array([0, 5, 7, 5]) - 12
    eighths = m.eighth_grid()
    s.add(eighths, m.chord(eighths, roots - 12), 0.7, FINGER_BASS, length=0.45)
    changes = m.chord_onsets()
    s.chords(changes, roots, (0, 7, 12), 0.55, DIST_GUITAR, length=1.8)


def _waltz(s, key, rng):
    m = s.m
    roots = key + np.array([0, 7, 5, 7]) - 12
    ones = m.positions([0], 3)
    s.add(ones, m.chord(ones, roots - 12), 0.8, UPRIGHT, length=0.9)
    pahs = m.positions([1, 2], 3)
    s.chords(pahs, roots + 12, (0, 4, 7), 0.45, PIZZICATO, length=0.5)
    s.drums(m.beat_grid(), TAMBOURINE, 0.2)
    phases = m.beat_grid()
    walk = np.clip(np.cumsum(rng.integers(-2, 3, len(phases))), -4, 7)
    major = key + 12 + np.array([0, 2, 4, 5, 7, 9, 11])
    tune = major[walk % 7] + 12 * (walk // 7)
    s.add(phases, tune, 0.55, FLUTE, length=0.95, anchor=True)


def _techno(s, key, rng):
    m = s.m
    s.drums(m.beat_grid(), KICK, 1.0, anchor=True)
    s.drums(m.positions([0.5, 1.5, 2.5, 3.5], 4), OPEN_HAT, 0.5)
    s.drums(m.positions([1, 3], 4), CLAP, 0.6)
    bass = m.positions([0.5, 0.75, 1.5, 1.75, 2.5, 2.75, 3.5, 3.75], 4)
    roots = key + np.array([0, 0, 3, 5]) - 24
    s.add(bass, m.chord(bass, roots), 0.7, SYNTH_BASS, length=0.2)
    s.chords(m.chord_onsets(), roots + 24, (0, 3, 7), 0.4, SAW, length=0.3)
    if rng.random() < 0.5:
        s.drums(m.every_bar(np.arange(m.bar * 4) / 4), SHAKER, 0.25)


def _bossa(s, key, rng):
    m = s.m
    s.drums(m.positions([0, 1.5, 3, 5, 6.5], 8), SIDE_STICK, 0.6)
    s.drums(m.eighth_grid(), SHAKER, 0.3)
    s.drums(m.positions([0, 1.5, 2, 3.5], 4), DEEP_KICK, 0.4)
    roots = key + np.array([2, 7, 0, 0])
    beats = m.beat_grid()
    thumb = m.chord(beats, roots - 24) + np.where(np.round(beats) % 2 == 1, 7, 0)
    s.add(beats, thumb, 0.6, NYLON, length=0.9, anchor=True)
    comp = m.positions([0, 1.5, 3, 4.5, 6], 8)
    s.chords(comp, roots, (0, 3, 7, 10), 0.4, NYLON, length=0.6)
    halves = m.every_bar([0, m.bar / 2])
    s.add(halves, m.chord(halves, roots + 12) + 7, 0.4, FLUTE, length=m.bar / 2)


def _reggae(s, key, rng):
    m = s.m
    drop = [2] if m.bar >= 3 else [1]
    s.drums(m.every_bar(drop), KICK, 0.85)
    s.drums(m.every_bar(drop), SIDE_STICK, 0.7)
    s.drums(m.eighth_grid(), HAT, 0.4, anchor=True)
    roots = key + np.array([0, 5, 7, 5]) - 12
    skank = m.positions([1, 3], 4)
    s.chords(skank, roots + 12, (0, 4, 7), 0.55, MUTED_GUITAR, length=0.3)
    bubble = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    s.chords(bubble, roots, (0, 7), 0.3, ORGAN, length=0.25)
    line = m.positions([0, 0.5, 2, 2.5, 3], 4)
    s.add(line, m.chord(line, roots - 12) + rng.choice([0, 7, 12], len(line)), 0.8,
          FINGER_BASS, length=0.45)


def _jazz(s, key, rng):
    m = s.m
    s.drums(m.positions([0, 1, 1.5, 2, 3, 3.5], 4), RIDE, 0.55)
    s.drums(m.positions([1, 3], 4), PEDAL_HAT, 0.45)
    roots = key + np.array([2, 7, 0, 9]) - 12
    beats = m.beat_grid()
    walk = m.chord(beats, roots - 12) + rng.choice([0, 3, 4, 7], len(beats))
    nxt = m.chord(beats + 1, roots - 12)
    last = np.isclose((beats + 1) % m.bar, 0)
    walk = np.where(last, nxt + rng.choice([-1, 1], len(beats)), walk)
    s.add(beats, walk, 0.75, UPRIGHT, length=0.95, anchor=True)
    comp = m.positions([1.5, 3.5], 4)
    comp = comp[rng.random(len(comp)) < 0.8]
    s.chords(comp, roots + 12, (4, 10, 14), 0.4, PIANO, length=0.4)
    if rng.random() < 0.6:
        tune = m.positions([0, 0.5, 1.5, 2, 3], 4)
        scale = key + 12 + np.array([0, 2, 3, 5, 7, 9, 10])
        s.add(tune, scale[rng.integers(0, 7, len(tune))], 0.5, SAX, length=0.45)


def rubato(duration_s, key, rng):
    """A piano piece with no steady pulse: notes at drawn, unmetred intervals.

    Inter-onset intervals are log-normal (spread ``RUBATO_IOI_SD``) around a mean that
    wanders over ``RUBATO_IOI_S`` as a random walk of the log-interval, so neither a
    beat period nor a phase persists; each onset is a chord tone or an arpeggio of two
    to four notes over a held bass.
    """
    notes, t, log_mean = [], float(rng.uniform(0.1, 0.5)), np.log(rng.uniform(*RUBATO_IOI_S))
    lo, hi = np.log(RUBATO_IOI_S)
    scale = key + np.array([0, 2, 3, 5, 7, 8, 11, 12, 14, 15])
    while t < duration_s:
        chord = np.sort(rng.choice(scale, int(rng.integers(2, 5)), replace=False))
        spread = rng.uniform(0.0, 0.12)
        for j, pitch in enumerate(chord):
            vel = int(np.clip(127 * rng.uniform(0.3, 0.8), 1, 127))
            notes.append((t + j * spread, rng.uniform(0.4, 2.0), pitch, vel, PIANO))
        if rng.random() < 0.3:
            notes.append((t, rng.uniform(1.5, 4.0), chord[0] - 24, 70, PIANO))
        log_mean = float(np.clip(log_mean + 0.3 * rng.standard_normal(), lo, hi))
        t += float(np.exp(log_mean + RUBATO_IOI_SD * rng.standard_normal()))
    out = np.array(notes, NOTE_DTYPE) if notes else np.zeros(0, NOTE_DTYPE)
    return out[out["onset_s"] < duration_s]


#: Arrangers of the styles with a pulse (``rubato`` is :func:`rubato`).
ARRANGERS = {"salsa": _salsa, "belly": _belly, "rock": _rock, "waltz": _waltz,
             "techno": _techno, "bossa": _bossa, "reggae": _reggae, "jazz": _jazz}
#: Every style that can be arranged.
STYLES = (*ARRANGERS, "rubato")


def arrange(genre, tempo, *, duration_s, first_beat_s, rng, style, native):
    """The note list of one track of a genre and style.

    Parameters
    ----------
    genre : str
        One of :data:`STYLES`.
    tempo : np.ndarray [shape=(K, 2)]
        Checked tempo curve (ignored by ``rubato``).
    duration_s, first_beat_s : float
    rng : np.random.Generator
    style : dict
        Complete, checked style (:func:`synth_data.music.default_style`).
    native : str
        The genre's native meter.

    Returns
    -------
    notes : np.ndarray [dtype=NOTE_DTYPE]
        In onset order, all starting before ``duration_s``.
    """
    key = int(rng.integers(55, 67))
    if genre == "rubato":
        return rubato(duration_s, key, rng)
    plan_rng = rng.spawn(1)[0] if style["chord_every"] == "irregular" else None
    mix = Mix(int(round(duration_s * 1000)), 1000, tempo, first_beat_s, rng, style=style,
              native=native, plan_rng=plan_rng)
    score = Score(mix)
    ARRANGERS[genre](score, key, rng)
    return score.notes(duration_s)
