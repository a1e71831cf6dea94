"""The genres' patterns: what each instrument of a genre plays, and where in the bar.

Genres (native meter and typical tempo in :data:`GENRES`; positions in beats from the bar
start of the native meter):

- **salsa** (4/4, around 185 BPM): son clave 3-2 over two bars (0, 1.5, 3 | 5, 6);
  cowbell (campana) on every beat, accented on 1; conga tumbao (heel/toe, slap on 2,
  open tones on 4 and 4-and); anticipated bass tumbao (2-and, 4) over I-IV-V-IV;
  piano montuno on the syncopated eighths; optional guiro and timbale cascara.
- **belly** (4/4 maqsum, around 134 BPM): darbuka doum on 1 and 3, tek on 1-and, 2-and,
  4; riq jingles on every beat with offbeat fills; a tonic-fifth drone; an oud-like
  melody in maqam hijaz; optional frame drum.
- **rock** (4/4): kick on 1 and 3, snare backbeat on 2 and 4, eighth hi-hats, eighth
  bass on the root, power chords.
- **waltz** (3/4): bass on 1, chords on 2 and 3 ("oom-pah-pah"), a melody on the beats.

and the styles no rule of the system was designed against, :data:`UNKNOWN_STYLES`:

- **techno** (4/4, around 128 BPM): four-on-the-floor sub kick, open hi-hat on the
  off-beats, layered hand clap on 2 and 4, a sawtooth bass on each off-beat eighth and
  the sixteenth after it, minor sawtooth stabs, an optional sixteenth shaker.
- **bossa** (4/4, around 120 BPM): bossa nova clave as a cross-stick click over two bars
  (0, 1.5, 3 | 5, 6.5), a soft shaker on every eighth, the guitar's thumb on every beat
  (root, then fifth), nylon-guitar seventh chords on the syncopations over ii-V-I-I,
  and a breathy flute holding chord tones for half a bar each.
- **reggae** (4/4, around 76 BPM): one drop (kick and rim shot on 3 only; on beat 2 in
  the other meters), closed hi-hat eighths, organ skank chords on 2 and 4 with a bubble
  on the off-beats, a deep sine bass line.
- **jazz** (4/4 swung, around 160 BPM): ride cymbal "ding, ding-a" of inharmonic
  partials, hi-hat foot on 2 and 4, a walking bass on every beat with a chromatic
  approach to the next root, rootless piano voicings on the swung off-beats over
  ii-V-I-VI.

Every genre sounds an instrument on every beat, in every meter, so truth beats coincide
with audio onsets.

Each pattern function plays one genre into a :class:`~synth_data.mix.Mix` in a key (a
MIDI note) from its random source; :data:`RENDERERS` maps genre names to them.
"""

from __future__ import annotations

import numpy as np

from synth_data.mix import layer, midi_hz
from synth_data.tempo import time_to_phase


def _salsa(m, key, rng):
    roots = key + np.array([0, 5, 7, 5])               # I-IV-V-IV
    bell = rng.uniform(0.9, 1.1)
    m.play(m.positions([0, 1.5, 3, 5, 6], 8), m.tone(2500 * bell, 1.0, 0.06, 0.02), 0.35)
    m.play(m.beat_grid(),
           m.tone([562 * bell, 845 * bell, 1690 * bell], [1.0, 0.6, 0.2], 0.2, 0.06), 0.45,
           accent=(m.bar, 1.4))
    conga = rng.uniform(0.9, 1.15)
    m.play(m.positions([0, 0.5, 1.5, 2, 2.5], 4), m.tone(190 * conga, 1.0, 0.1, 0.04), 0.12)
    m.play(m.positions([1], 4), layer(m.noise(0.08, 0.025, (600, 5000)),
                                      m.tone(400 * conga, 0.5, 0.08, 0.03)), 0.35)
    m.play(m.positions([3, 3.5], 4), m.tone(330 * conga, 1.0, 0.25, 0.12, sweep=0.15), 0.4)
    bass = m.positions([1.5, 3], 4)
    m.play_notes(bass, m.chord(bass + 0.5, roots - 12),
                 lambda n: m.pluck(n, 0.6, 0.3, bright=0.5), 0.5, part="bass")
    montuno = m.positions([0, 1, 1.5, 2.5, 3, 3.5], 4)
    offsets = np.array([0, 4, 7, 12, 7, 4])[np.round(montuno * 2).astype(int) % 6]
    m.play_notes(montuno, m.chord(montuno, roots + 12) + offsets,
                 lambda n: m.pluck(n, 0.35, 0.25, n_partials=4, bright=0.4), 0.18)
    if rng.random() < 0.6:  # guiro scrape on every beat
        m.play(m.beat_grid(), m.noise(0.09, 0.04, (2000, 6000)), 0.08)
    if rng.random() < 0.5:  # timbale cascara
        m.play(m.positions([0, 1, 1.5, 2.5, 3], 4), m.tone(1200, 1.0, 0.05, 0.015), 0.12)


def _belly(m, key, rng):
    pitch = rng.uniform(0.9, 1.1)
    m.play(m.positions([0, 2], 4), m.tone(90 * pitch, 1.0, 0.4, 0.18, sweep=0.4), 0.7)
    m.play(m.positions([0.5, 1.5, 3], 4),
           layer(m.noise(0.07, 0.02, (1500, 7000)), m.tone(700 * pitch, 0.4, 0.05, 0.015)),
           0.45)
    m.play(m.beat_grid(), m.noise(0.12, 0.05, (4000, 7800)), 0.35, accent=(m.bar, 1.3))
    fills = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    m.play(fills[rng.random(len(fills)) < 0.5], m.noise(0.06, 0.03, (4000, 7800)), 0.15)
    t = np.arange(len(m.audio)) / m.sr
    if m.chord_every is not None:  # the drone moves to the fourth and fifth at the changes
        phase = time_to_phase(m.tempo, t, first_beat_s=m.first_beat_s)
        cycles = np.cumsum(midi_hz(m.chord(phase, key - 12 + np.array([0, 5, 0, 7])))) / m.sr

    def angle(k):  # of partial k of the drone, on the tonic in the genre's own style
        if m.chord_every is None:
            return 2 * np.pi * k * midi_hz(key - 12) * t
        return 2 * np.pi * k * cycles

    drone = sum(a * np.sin(angle(k))
                for k, a in ((1, 1.0), (2, 0.5), (3, 0.6), (4, 0.25), (6, 0.15)))
    m.audio += rng.uniform(0.03, 0.06) * drone * (1.0 + 0.2 * np.sin(2 * np.pi * 0.2 * t))
    hijaz = key + np.array([0, 1, 4, 5, 7, 8, 10, 12])
    phases = m.beat_grid()
    walk = np.clip(np.cumsum(rng.integers(-1, 2, len(phases))), -3, 4) + 3
    keep = rng.random(len(phases)) < 0.7
    m.play_notes(phases[keep], hijaz[walk[keep] % len(hijaz)],
                 lambda n: m.pluck(n, 0.5, 0.2, n_partials=5, bright=0.7), 0.22)
    if rng.random() < 0.5:  # frame drum on 1
        m.play(m.positions([0], 4), m.tone(70, 1.0, 0.5, 0.25), 0.3)


def _rock(m, key, rng):
    m.play(m.positions([0, 2] + ([2.5] if rng.random() < 0.5 else []), 4),
           m.tone(60, 1.0, 0.3, 0.12, sweep=1.5, sweep_tau_s=0.03), 0.8)
    m.play(m.positions([1, 3], 4), layer(m.noise(0.2, 0.07, (800, 6000)),
                                          m.tone(190, 0.6, 0.12, 0.05)), 0.6)
    m.play(m.eighth_grid(), m.noise(0.05, 0.015, (6000, 7900)), 0.2, accent=(1, 1.5))
    roots = key + np.array([0, 5, 7, 5]) - 12
    eighths = m.eighth_grid()
    m.play_notes(eighths, m.chord(eighths, roots),
                 lambda n: m.pluck(n, 0.3, 0.15, bright=0.6), 0.3, part="bass")
    changes = m.chord_onsets()
    chord = m.chord(changes, roots + 12)
    m.play_notes(changes, chord, lambda n: layer(*(m.pluck(n + i, 1.5, 0.6, n_partials=8,
                                                            bright=0.9) for i in (0, 7))), 0.2)


def _waltz(m, key, rng):
    roots = key + np.array([0, 7, 7, 0, 5, 0, 7, 0]) - 12
    ones = m.positions([0], 3)
    m.play_notes(ones, m.chord(ones, roots), lambda n: m.pluck(n, 0.8, 0.35), 0.6,
                 part="bass")
    pahs = m.positions([1, 2], 3)
    m.play_notes(pahs, m.chord(pahs, roots) + 12,
                 lambda n: layer(*(m.pluck(n + i, 0.4, 0.18, n_partials=4) for i in (0, 4, 7))),
                 0.2)
    scale = key + 12 + np.array([0, 2, 4, 5, 7, 9, 11, 12])
    beats = m.beat_grid()
    keep = rng.random(len(beats)) < 0.6
    walk = np.clip(np.cumsum(rng.integers(-2, 3, len(beats))), -3, 4) + 3
    m.play_notes(beats[keep], scale[walk[keep] % len(scale)],
                 lambda n: m.pluck(n, 0.6, 0.3, n_partials=3, bright=0.3), 0.25)


def _voiced(m, phases, roots, voicings, register):
    """Phases repeated per chord tone and the tones (MIDI) of each phase's chord.

    ``voicings[i]`` are the intervals above ``roots[i] + register``.
    """
    idx = m.chord_index(phases) % len(roots)
    notes = (np.asarray(roots)[idx] + register)[:, None] + np.asarray(voicings)[idx]
    return np.repeat(phases, notes.shape[1]), notes.ravel()


def _techno(m, key, rng):
    roots = key - 12 + np.array([0, 0, -4, -2])        # i-i-bVI-bVII, minor
    m.play(m.beat_grid(), m.tone(52, 1.0, 0.35, 0.16, sweep=2.5, sweep_tau_s=0.012), 0.9,
           accent=(m.bar, 1.25))
    m.play(m.positions([0.5, 1.5, 2.5, 3.5], 4), m.noise(0.16, 0.06, (6500, 7900)), 0.25)
    m.play(m.positions([1, 3], 4), m.clap(), 0.4)
    bass = m.positions(np.sort(np.r_[np.arange(4) + 0.5, np.arange(4) + 0.75]), 4)
    m.play_notes(bass, m.chord(bass, roots - 12),
                 lambda n: m.saw(n, 0.18, 0.07, n_partials=16), 0.3, part="bass")
    stabs, notes = _voiced(m, m.positions([0.75, 2.5], 4), roots, [[0, 3, 7]] * 4, 12)
    m.play_notes(stabs, notes, lambda n: m.saw(n, 0.25, 0.08, n_partials=10), 0.1)
    if rng.random() < 0.5:  # sixteenth shaker
        m.play(m.positions(np.arange(16) / 4, 4), m.noise(0.03, 0.008, (5000, 7900)), 0.06,
               accent=(1, 1.5))


def _bossa(m, key, rng):
    roots = key - 12 + np.array([2, 7, 0, 0])          # ii-V-I-I
    sevenths = [[0, 3, 7, 10], [0, 4, 7, 10], [0, 4, 7, 11], [0, 4, 7, 11]]
    click = layer(m.tone([1700, 2600], [1.0, 0.5], 0.04, 0.008),
                   m.noise(0.02, 0.004, (2000, 6000)))
    m.play(m.positions([0, 1.5, 3, 5, 6.5], 8), click, 0.3)
    m.play(m.eighth_grid(), m.noise(0.07, 0.025, (2500, 6000)), 0.04, accent=(1, 1.8))
    thumb = m.beat_grid()                               # guitar thumb: root, then fifth
    fifth = np.where(np.floor(thumb % m.bar) < m.bar / 2, 0, 7)
    m.play_notes(thumb, m.chord(thumb, roots - 12) + fifth,
                 lambda n: m.tone(midi_hz(n) * np.array([1.0, 2.0]), [1.0, 0.3], 0.6, 0.3),
                 0.55, accent=(m.bar, 1.3), part="bass")
    guitar, notes = _voiced(m, m.positions([0, 1.5, 2.5, 3], 4), roots, sevenths, 12)
    m.play_notes(guitar, notes, lambda n: m.pluck(n, 0.6, 0.35, n_partials=4, bright=0.35),
                 0.1)
    breath = 1.9 * 60.0 / m.tempo[:, 1].mean()           # a flute note lasts about 2 beats
    tune = m.positions([0, 2], 4)
    tones = np.asarray(sevenths)[m.chord_index(tune) % len(roots), rng.integers(1, 4, len(tune))]
    m.play_notes(tune, m.chord(tune, roots + 24) + tones, lambda n: m.flute(n, breath), 0.3)


def _reggae(m, key, rng):
    roots = key - 12 + np.array([0, 5, 0, 7])          # i-iv-i-v
    drop = m.every_bar([m.bar // 2])                     # the one drop: 3 in 4/4
    m.play(drop, m.tone(55, 1.0, 0.4, 0.18, sweep=1.0, sweep_tau_s=0.02), 0.8)
    m.play(drop, layer(m.tone(1500, 0.6, 0.05, 0.01), m.noise(0.06, 0.015, (1500, 5000))),
           0.45)
    m.play(m.eighth_grid(), m.noise(0.035, 0.01, (6000, 7900)), 0.15, accent=(1, 1.6))
    skank, notes = _voiced(m, m.positions([1, 3], 4), roots, [[0, 3, 7]] * 4, 12)
    m.play_notes(skank, notes, lambda n: m.organ(n, 0.15, 0.05), 0.12)
    bubble = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    m.play_notes(bubble, m.chord(bubble, roots), lambda n: m.organ(n, 0.1, 0.04), 0.08)
    line = m.positions([0, 1.5, 2.5, 3, 3.5], 4)
    steps = rng.choice([0, 3, 5, 7, 10, 12], len(line))
    m.play_notes(line, m.chord(line, roots - 12) + np.where(np.isclose(line % m.bar, 0), 0,
                                                            steps),
                 lambda n: m.tone(midi_hz(n) * np.array([1.0, 2.0, 3.0]), [1.0, 0.3, 0.1],
                                  0.5, 0.3), 0.6, accent=(m.bar, 1.3), part="bass")


def _jazz(m, key, rng):
    roots = key - 12 + np.array([2, 7, 0, 9])          # ii-V-I-VI
    rootless = [[3, 7, 10, 14], [4, 10, 14, 16], [4, 7, 11, 14], [4, 10, 13, 19]]
    m.play(m.positions([0, 1, 1.5, 2, 3, 3.5], 4), m.metal(rng.uniform(1300, 1600), 0.6, 0.25),
           0.25, accent=(1, 1.4))
    m.play(m.positions([1, 3], 4), m.noise(0.04, 0.01, (2500, 7000)), 0.2)
    walk = m.beat_grid()
    here, after = m.chord_index(walk), m.chord_index(walk + 1)
    notes = m.chord(walk, roots - 12) + rng.choice([3, 4, 5, 7, 9, 10], len(walk))
    approach = m.chord(walk + 1, roots - 12) + rng.choice([-1, 1], len(walk))
    notes = np.where(after != here, approach, notes)
    notes = np.where(here != m.chord_index(walk - 1), m.chord(walk, roots - 12), notes)
    m.play_notes(walk, notes, lambda n: m.pluck(n, 0.5, 0.3, n_partials=5, bright=0.45), 0.6,
                 accent=(m.bar, 1.25), part="bass")
    comp = m.positions([1.5, 3.5], 4)
    comp = comp[rng.random(len(comp)) < 0.7]
    comp, notes = _voiced(m, comp, roots, rootless, 0)
    m.play_notes(comp, notes, lambda n: m.pluck(n, 0.5, 0.3, n_partials=8, bright=0.5,
                                                stretch=4e-4), 0.08)


RENDERERS = {"salsa": _salsa, "belly": _belly, "rock": _rock, "waltz": _waltz,
              "techno": _techno, "bossa": _bossa, "reggae": _reggae, "jazz": _jazz}
