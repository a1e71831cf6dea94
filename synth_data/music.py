"""Music synthesis at known beats, from a family of styles, in NumPy/SciPy.

Every sound is synthesised (decaying sinusoids, filtered noise bursts, plucked-string,
sawtooth and organ tones) and scheduled on the *beat phase* of a tempo curve
(:mod:`synth_data.tempo`): a pattern position ``p`` (in beats within a cycle of ``c``
beats) sounds at ``phase_to_time(n * c + p)``, so rhythm follows a changing tempo
exactly. Beat 0 sounds at ``first_beat_s`` and is a downbeat.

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
  off-beats, layered hand clap on 2 and 4, a sawtooth bass on the off-beat sixteenths
  and minor sawtooth stabs, in a low register.
- **bossa** (4/4, around 120 BPM): bossa nova clave as a cross-stick click over two bars
  (0, 1.5, 3 | 5, 6.5), a shaker on every eighth, a soft surdo-like bass on 1 and 3
  with its pickups, nylon-guitar seventh chords on the syncopations over ii-V-I-I.
- **reggae** (4/4, around 76 BPM): one drop (kick and rim shot on 3 only), closed
  hi-hat eighths, organ skank chords on 2 and 4 with a bubble on the off-beats, a deep
  sine bass line.
- **jazz** (4/4 swung, around 160 BPM): ride cymbal "ding, ding-a" of inharmonic
  partials, hi-hat foot on 2 and 4, a walking bass on every beat with a chromatic
  approach to the next root, rootless piano voicings on the swung off-beats over
  ii-V-I-VI.

Every genre sounds an instrument on every beat, so truth beats coincide with audio
onsets.

Styles. A *style* (:func:`render` ``style``; drawn by :func:`draw_style`) sets

- ``meter`` -- one of :data:`METERS`: 2/4, 3/4 and 4/4 are simple meters (2, 3 and 4
  beats of two eighths); in 6/8 the beat is the dotted quarter, two beats per bar, each
  of three eighths (a compound meter). Bar positions of the beats count 1 ..
  beats per bar. A genre's patterns are written in its native meter and carried to
  another meter bar by bar: target beat ``j`` of a bar of ``b`` beats plays the
  native beat ``j`` for ``j < b - 1`` (at most the native bar's last but one) and the
  native last beat on the last beat (so backbeats and anticipations survive), and in a
  compound meter the off-beat eighth of a beat (0.5) falls on its last eighth (2/3).
  Accents are counted in bars of the target meter (downbeats stronger).
- ``chord_every`` -- beats between chord changes, 1, 2, 4 or 8, or ``"irregular"``
  (each chord lasts a number of beats drawn from :data:`IRREGULAR_CHORD_BEATS`). The
  genres' own default is once per bar (belly: a drone that does not change).
- ``swing`` -- the share of an eighth by which off-beat eighths are delayed: the beat
  phase is warped piecewise linearly so that the mid-point of each beat moves from 0.5
  to ``0.5 (1 + swing)`` (a swing ratio of ``(1 + swing) / (1 - swing)``, 2:1 at
  ``swing = 1/3``, the triplet feel; Friberg and Sundström 2002). In 6/8 the warp acts
  on each eighth (its off-beat sixteenth is delayed). Beats never move.
- ``timing_sd_s`` -- expressive timing: every note is displaced by independent Gaussian
  noise of this standard deviation (not accumulating; the beat grid stays). The genres'
  default draws it per seed from ``TIMING_SD_RANGE_S`` (tight, machine-like playing).

``style=None`` (the ``paper`` card) is the genre's own default, :func:`default_style`.
Playing is humanised: gains vary log-normally, and each seed picks the key, the optional
instruments, their levels and small timbre changes. A noise floor (40-50 dB below the
peak) is added and the result peak-normalised to ``PEAK``.

Output: ``audio`` (N,) float in [-1, 1] at ``sample_rate`` Hz (16 kHz by default),
``N = round(duration_s * sample_rate)``, and ``beats`` (B, 2) rows of
``(time_s, bar_position)`` from :func:`synth_data.tempo.beat_times` on the grid of the
tempo curve and the meter.

This module offers :data:`GENRES` (native meter, beats per bar and typical tempo per
genre), :data:`UNKNOWN_STYLES`, the family of styles (:data:`METERS`,
:data:`CHORD_EVERY`, :data:`SWING_RANGE`, :data:`TIMING_SD_FAMILY_S`),
:func:`default_style`, :func:`draw_style` and :func:`render`.

References
----------
A. Friberg and A. Sundström, "Swing ratios and ensemble timing in jazz performance:
evidence for a common rhythmic pattern", Music Perception 19(3), 2002.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfilt

from synth_data.errors import InputError
from synth_data.tempo import beat_times, phase_to_time, time_to_phase, validate_tempo

#: Beats per bar and eighths per beat of each meter (6/8: two dotted-quarter beats of three
#: eighths each).
METERS = {"2/4": (2, 2), "3/4": (3, 2), "4/4": (4, 2), "6/8": (2, 3)}
#: Native meter, its beats per bar and the typical tempo (BPM) of each genre, and the
#: genre's own swing where it has one.
GENRES = {
    "salsa": {"meter": "4/4", "beats_per_bar": 4, "bpm": 185.0},
    "belly": {"meter": "4/4", "beats_per_bar": 4, "bpm": 134.0},
    "rock": {"meter": "4/4", "beats_per_bar": 4, "bpm": 120.0},
    "waltz": {"meter": "3/4", "beats_per_bar": 3, "bpm": 90.0},
    "techno": {"meter": "4/4", "beats_per_bar": 4, "bpm": 128.0},
    "bossa": {"meter": "4/4", "beats_per_bar": 4, "bpm": 120.0},
    "reggae": {"meter": "4/4", "beats_per_bar": 4, "bpm": 76.0},
    "jazz": {"meter": "4/4", "beats_per_bar": 4, "bpm": 160.0, "swing": 0.33},
}
#: Styles that no rule of the system was designed against (unknown music).
UNKNOWN_STYLES = ("techno", "bossa", "reggae", "jazz")

# The family of styles (what :func:`draw_style` draws from and :func:`render` accepts).
#: Beats between chord changes.
CHORD_EVERY = (1, 2, 4, 8, "irregular")
#: Chord durations (beats) of an ``"irregular"`` harmonic rhythm, drawn uniformly per chord.
IRREGULAR_CHORD_BEATS = (1, 2, 3, 4, 6)
#: Swing: share of an eighth by which off-beat eighths are delayed.
SWING_RANGE = (0.0, 0.33)
#: Share of drawn styles played straight (swing 0).
STRAIGHT_SHARE = 0.25
#: Expressive timing drawn for a style (s, standard deviation per note); a style may set
#: anything from 0 to the upper end.
TIMING_SD_FAMILY_S = (0.005, 0.02)
#: Keys of a style dict.
STYLE_KEYS = ("meter", "chord_every", "swing", "timing_sd_s")

#: Peak level of the rendered audio.
PEAK = 0.8
#: Range of the per-seed timing noise of the hits of a genre's default style (s, sd).
TIMING_SD_RANGE_S = (0.002, 0.006)
#: Log-normal spread of an instrument's level per seed, and of each hit's gain.
LEVEL_SD = 0.2
HIT_GAIN_SD = 0.15
#: Noise floor range (dB below the peak).
NOISE_FLOOR_DB = (40.0, 50.0)


def _layer(*sounds):
    """Sum of sounds of different lengths, zero-padded to the longest."""
    out = np.zeros(max(len(s) for s in sounds))
    for s in sounds:
        out[:len(s)] += s
    return out


def _midi_hz(note):
    return 440.0 * 2.0 ** ((np.asarray(note, dtype=float) - 69.0) / 12.0)


def _check_genre(genre):
    if genre not in GENRES:
        raise InputError(f"unknown music genre {genre!r}; known: {', '.join(sorted(GENRES))}")
    return genre


# ---------------------------------------------------------------- styles
def default_style(genre):
    """The genre's own style: its native meter, harmony once per bar, its swing.

    Parameters
    ----------
    genre : str
        One of :data:`GENRES`.

    Returns
    -------
    style : dict
        ``meter``, ``chord_every`` (None: the genre's own harmonic rhythm, once per bar or
        a drone), ``swing`` and ``timing_sd_s`` (None: drawn per seed from
        ``TIMING_SD_RANGE_S``).
    """
    spec = GENRES[_check_genre(genre)]
    return {"meter": spec["meter"], "chord_every": None, "swing": spec.get("swing", 0.0),
            "timing_sd_s": None}


def draw_style(genre, rng):
    """Draw a style from the family.

    The family is the same for every genre and wider than any genre's habits: the meter
    is uniform over :data:`METERS`, ``chord_every`` uniform over :data:`CHORD_EVERY`,
    the swing 0 with probability ``STRAIGHT_SHARE`` and otherwise uniform in
    ``SWING_RANGE``, and ``timing_sd_s`` uniform in ``TIMING_SD_FAMILY_S``.

    Parameters
    ----------
    genre : str
        One of :data:`GENRES` (checked; the family does not depend on it).
    rng : None, int or np.random.Generator

    Returns
    -------
    style : dict
        ``meter`` (str), ``chord_every`` (int or ``"irregular"``), ``swing`` and
        ``timing_sd_s`` (float), plain Python values (JSON-ready).
    """
    _check_genre(genre)
    rng = np.random.default_rng(rng)
    meter = tuple(METERS)[int(rng.integers(len(METERS)))]
    chord_every = CHORD_EVERY[int(rng.integers(len(CHORD_EVERY)))]
    swing = 0.0 if rng.random() < STRAIGHT_SHARE else float(rng.uniform(*SWING_RANGE))
    timing = float(rng.uniform(*TIMING_SD_FAMILY_S))
    return {"meter": meter, "chord_every": chord_every, "swing": swing, "timing_sd_s": timing}


def _style(genre, style):
    """The full, checked style of a rendering: ``style`` over the genre's defaults."""
    full = default_style(genre)
    if style is None:
        return full
    if not isinstance(style, dict):
        raise InputError(f"music style: expected a dict with keys {', '.join(STYLE_KEYS)}, "
                         f"got {style!r}")
    extra = sorted(set(style) - set(STYLE_KEYS))
    if extra:
        raise InputError(f"music style: unknown keys {extra}; known: {', '.join(STYLE_KEYS)}")
    full.update({k: v for k, v in style.items() if v is not None})
    if full["meter"] not in METERS:
        raise InputError(f"music style: meter {full['meter']!r} not one of "
                         f"{', '.join(METERS)}")
    every = full["chord_every"]
    if isinstance(every, int | float) and not isinstance(every, bool) and every in CHORD_EVERY:
        full["chord_every"] = int(every)
    elif every is not None and every != "irregular":
        raise InputError(f"music style: chord_every {every!r} not one of "
                         f"{', '.join(map(str, CHORD_EVERY))} (beats between chord changes)")
    for key, (lo, hi) in (("swing", SWING_RANGE), ("timing_sd_s", (0.0, TIMING_SD_FAMILY_S[1]))):
        value = full[key]
        if value is None and key == "timing_sd_s":
            continue
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise InputError(f"music style: {key} {value!r} is not a number") from None
        if not lo <= value <= hi:
            raise InputError(f"music style: {key} {value:g} outside {lo:g}-{hi:g}"
                             + (" s" if key == "timing_sd_s" else " (share of an eighth)"))
        full[key] = value
    return full


# ---------------------------------------------------------------- the mix
class _Mix:
    """A sample buffer plus the tempo map, the style and the humanisation of one rendering.

    ``score`` logs every scheduled part as ``(part, grid phases, onset times, note)``.
    """

    def __init__(self, n_samples, sample_rate, tempo, first_beat_s, rng, *, style, native,
                 plan_rng=None):
        self.audio = np.zeros(n_samples)
        self.sr = sample_rate
        self.tempo, self.first_beat_s, self.rng = tempo, first_beat_s, rng
        self.n_beats = time_to_phase(tempo, [n_samples / sample_rate],
                                     first_beat_s=first_beat_s)[0]
        self.timing_sd = rng.uniform(*TIMING_SD_RANGE_S)
        if style["timing_sd_s"] is not None:
            self.timing_sd = style["timing_sd_s"]
        self.bar, self.sub = METERS[style["meter"]]
        self.native_bar, self.native_sub = METERS[native]
        self.swing = style["swing"]
        self.chord_every = style["chord_every"]
        self.changes = None
        if self.chord_every == "irregular":
            beats = plan_rng.choice(IRREGULAR_CHORD_BEATS, size=int(self.n_beats) + 2)
            self.changes = np.concatenate([[0], np.cumsum(beats)]).astype(float)
        self.score = []

    # -- time
    def t(self, duration_s):
        return np.arange(int(duration_s * self.sr)) / self.sr

    def _repeat(self, pattern, cycle_beats):
        """Beat phases of a pattern repeated every ``cycle_beats`` over the whole track."""
        cycles = np.arange(int(np.ceil(self.n_beats / cycle_beats)) + 1)
        phases = (cycles[:, None] * cycle_beats + pattern[None, :]).ravel()
        return phases[phases < self.n_beats]

    def positions(self, pattern, cycle_beats):
        """Phases of a pattern of the genre's native meter, carried to the style's meter.

        ``cycle_beats`` is a whole number of native bars. In the native meter the pattern
        is repeated as it is; otherwise each native bar becomes a bar of the style's
        meter by the beat and eighth mapping of the module docstring.
        """
        pattern = np.asarray(pattern, dtype=float)
        if (self.bar, self.sub) == (self.native_bar, self.native_sub):
            return self._repeat(pattern, cycle_beats)
        nb, bt = self.native_bar, self.bar
        bar = np.floor(pattern / nb)
        beat = np.floor(pattern - bar * nb)
        frac = pattern - bar * nb - beat
        mid_from, mid_to = 1.0 - 1.0 / self.native_sub, 1.0 - 1.0 / self.sub
        frac = np.where(frac < mid_from, frac * mid_to / mid_from,
                        mid_to + (frac - mid_from) * (1.0 - mid_to) / (1.0 - mid_from))
        source = [nb - 1 if j == bt - 1 else min(j, nb - 2) for j in range(bt)]
        carried = np.sort(np.concatenate(
            [bar[beat == s] * bt + j + frac[beat == s] for j, s in enumerate(source)]))
        return self._repeat(carried, int(round(cycle_beats / nb)) * bt)

    def every_bar(self, pattern):
        """Phases of a pattern written in the style's own meter, repeated every bar."""
        return self._repeat(np.asarray(pattern, dtype=float), self.bar)

    def beat_grid(self):
        """Every beat."""
        return self.every_bar(np.arange(self.bar))

    def eighth_grid(self):
        """Every eighth (two per beat in simple meters, three in 6/8)."""
        return self.every_bar(np.arange(self.bar * self.sub) / self.sub)

    def swung(self, phases):
        """Grid phases warped by the swing (beats stay; off-beat eighths are delayed)."""
        if self.swing == 0:
            return phases
        unit = 1.0 if self.sub == 2 else 1.0 / self.sub
        q = phases / unit
        n = np.floor(q)
        f = q - n
        s = self.swing
        f = np.where(f < 0.5, f * (1 + s), 0.5 * (1 + s) + (f - 0.5) * (1 - s))
        return (n + f) * unit

    # -- harmony
    def chord_index(self, phases):
        """Index of the chord sounding at each phase (0 from the first beat)."""
        phases = np.asarray(phases)
        if self.changes is not None:
            return np.searchsorted(self.changes, phases, side="right") - 1
        every = self.bar if self.chord_every is None else self.chord_every
        return np.floor(phases / every).astype(int)

    def chord(self, phases, roots):
        """Root (MIDI) of the chord sounding at each phase, cycling through ``roots``."""
        return np.asarray(roots)[self.chord_index(phases) % len(roots)]

    def chord_onsets(self):
        """Phases at which the chord changes (every bar in the genre's own style)."""
        if self.changes is not None:
            return self.changes[self.changes < self.n_beats]
        if self.chord_every is None:
            return self.positions([0], self.native_bar)
        return self._repeat(np.zeros(1), self.chord_every)

    # -- sounds
    def envelope(self, duration_s, tau_s, attack_s=0.001):
        t = self.t(duration_s)
        return np.minimum(t / attack_s, 1.0) * np.exp(-t / tau_s)

    def tone(self, freqs, amps, duration_s, tau_s, *, sweep=0.0, sweep_tau_s=0.02):
        """Decaying partials; ``sweep`` > 0 starts each partial that much higher (relative)."""
        t = self.t(duration_s)
        out = np.zeros_like(t)
        for f, a in zip(np.atleast_1d(freqs), np.atleast_1d(amps), strict=True):
            inst = f * (1.0 + sweep * np.exp(-t / sweep_tau_s))
            out += a * np.sin(2 * np.pi * np.cumsum(inst) / self.sr)
        return out * self.envelope(duration_s, tau_s)

    def noise(self, duration_s, tau_s, band_hz):
        lo, hi = band_hz
        nyq = self.sr / 2
        sos = butter(2, [lo / nyq, min(hi, 0.95 * nyq) / nyq], btype="band", output="sos")
        return sosfilt(sos, self.rng.standard_normal(len(self.t(duration_s)))) * \
            self.envelope(duration_s, tau_s)

    def pluck(self, note, duration_s, tau_s, n_partials=6, bright=0.6, stretch=0.0):
        """A plucked or struck string: harmonics below 0.45 * sample rate, higher ones faster.

        ``stretch`` > 0 raises partial k by ``sqrt(1 + stretch k^2)`` (a stiff string, as a
        piano's).
        """
        f = _midi_hz(note)
        out = np.zeros(len(self.t(duration_s)))
        for k in range(1, n_partials + 1):
            fk = k * f * np.sqrt(1.0 + stretch * k * k) if stretch else k * f
            if fk < 0.45 * self.sr:  # no aliasing
                out += bright ** (k - 1) * self.tone(fk, 1.0, duration_s, tau_s / k ** 0.5)
        return out

    def saw(self, note, duration_s, tau_s, n_partials=16):
        """A sawtooth (partial k at amplitude 1/k), band-limited below 0.45 * sample rate."""
        f = float(_midi_hz(note))
        ks = np.arange(1, n_partials + 1)
        ks = ks[ks * f < 0.45 * self.sr]
        return self.tone(ks * f, 1.0 / ks, duration_s, tau_s)

    def organ(self, note, duration_s, tau_s):
        """A drawbar organ: sine partials 1, 2, 3, 4, 6, 8 of the note, sustained."""
        f = float(_midi_hz(note))
        ks = np.array([1, 2, 3, 4, 6, 8])
        amps = np.array([1.0, 0.8, 0.6, 0.5, 0.35, 0.3])
        keep = ks * f < 0.45 * self.sr
        return self.tone(ks[keep] * f, amps[keep], duration_s, tau_s, sweep=0.0)

    def metal(self, base_hz, duration_s, tau_s):
        """A cymbal: inharmonic partials of ``base_hz`` over high-passed noise."""
        f = base_hz * np.array([1.0, 1.342, 1.726, 2.254, 2.618, 3.13])
        f = f[f < 0.45 * self.sr]
        return _layer(self.tone(f, 0.7 ** np.arange(len(f)), duration_s, tau_s),
                      0.6 * self.noise(duration_s, tau_s / 2, (4000, 7800)))

    def clap(self):
        """A hand clap: three band-passed noise bursts about 8 ms apart."""
        bursts = [np.concatenate([np.zeros(int(d * self.sr)), self.noise(0.12, tau, (900, 2600))])
                  for d, tau in ((0.0, 0.006), (0.008, 0.006), (0.017, 0.04))]
        return _layer(*bursts)

    # -- scheduling
    def play(self, phases, sound, gain, *, accent=None, level=None, part=None, note=None):
        """Add ``sound`` at the times of ``phases`` with swing, humanised timing and gain.

        ``level`` is the instrument's level for this seed (drawn when omitted); ``accent``
        ``(every_beats, factor)`` scales hits on multiples of ``every_beats``; ``part``
        (and ``note``) name the hits in ``score``.
        """
        phases = np.atleast_1d(phases)
        if len(phases) == 0:
            return
        level = self.level() if level is None else level
        times = phase_to_time(self.tempo, self.swung(phases), first_beat_s=self.first_beat_s)
        times = np.maximum(times + self.timing_sd * self.rng.standard_normal(len(times)), 0.0)
        gains = level * gain * np.exp(HIT_GAIN_SD * self.rng.standard_normal(len(times)))
        if accent is not None:
            gains = gains * np.where(np.isclose(phases % accent[0], 0.0), accent[1], 1.0)
        if part is not None:
            self.score.append((part, phases, times, note))
        n = len(self.audio)
        for start, g in zip(np.round(times * self.sr).astype(int), gains, strict=True):
            if start < n:
                seg = sound[:n - start]
                self.audio[start:start + len(seg)] += g * seg

    def play_notes(self, phases, notes, make_sound, gain, *, part=None):
        """Play pitched hits: ``notes[i]`` (MIDI) at ``phases[i]``, one sound per pitch."""
        phases, notes = np.asarray(phases), np.asarray(notes)
        level = self.level()
        for note in np.unique(notes):
            self.play(phases[notes == note], make_sound(note), gain, level=level, part=part,
                      note=int(note))

    def level(self):
        """A per-seed instrument level, log-normal around 1."""
        return float(np.exp(LEVEL_SD * self.rng.standard_normal()))

    def notes(self, part):
        """``(phases, onset times, notes)`` of a logged part, in phase order."""
        hits = [(p, t, np.full(len(p), np.nan if n is None else n)) for name, p, t, n
                in self.score if name == part]
        if not hits:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        phases, times, notes = (np.concatenate(x) for x in zip(*hits, strict=True))
        order = np.argsort(phases, kind="stable")
        return phases[order], times[order], notes[order]


# ---------------------------------------------------------------- genres
def _salsa(m, key, rng):
    roots = key + np.array([0, 5, 7, 5])               # I-IV-V-IV
    bell = rng.uniform(0.9, 1.1)
    m.play(m.positions([0, 1.5, 3, 5, 6], 8), m.tone(2500 * bell, 1.0, 0.06, 0.02), 0.35)
    m.play(m.beat_grid(),
           m.tone([562 * bell, 845 * bell, 1690 * bell], [1.0, 0.6, 0.2], 0.2, 0.06), 0.45,
           accent=(m.bar, 1.4))
    conga = rng.uniform(0.9, 1.15)
    m.play(m.positions([0, 0.5, 1.5, 2, 2.5], 4), m.tone(190 * conga, 1.0, 0.1, 0.04), 0.12)
    m.play(m.positions([1], 4), _layer(m.noise(0.08, 0.025, (600, 5000)),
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
           _layer(m.noise(0.07, 0.02, (1500, 7000)), m.tone(700 * pitch, 0.4, 0.05, 0.015)),
           0.45)
    m.play(m.beat_grid(), m.noise(0.12, 0.05, (4000, 7800)), 0.35, accent=(m.bar, 1.3))
    fills = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    m.play(fills[rng.random(len(fills)) < 0.5], m.noise(0.06, 0.03, (4000, 7800)), 0.15)
    t = np.arange(len(m.audio)) / m.sr
    if m.chord_every is not None:  # the drone moves to the fourth and fifth at the changes
        phase = time_to_phase(m.tempo, t, first_beat_s=m.first_beat_s)
        cycles = np.cumsum(_midi_hz(m.chord(phase, key - 12 + np.array([0, 5, 0, 7])))) / m.sr

    def angle(k):  # of partial k of the drone, on the tonic in the genre's own style
        if m.chord_every is None:
            return 2 * np.pi * k * _midi_hz(key - 12) * t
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
    m.play(m.positions([1, 3], 4), _layer(m.noise(0.2, 0.07, (800, 6000)),
                                          m.tone(190, 0.6, 0.12, 0.05)), 0.6)
    m.play(m.eighth_grid(), m.noise(0.05, 0.015, (6000, 7900)), 0.2, accent=(1, 1.5))
    roots = key + np.array([0, 5, 7, 5]) - 12
    eighths = m.eighth_grid()
    m.play_notes(eighths, m.chord(eighths, roots),
                 lambda n: m.pluck(n, 0.3, 0.15, bright=0.6), 0.3, part="bass")
    changes = m.chord_onsets()
    chord = m.chord(changes, roots + 12)
    m.play_notes(changes, chord, lambda n: _layer(*(m.pluck(n + i, 1.5, 0.6, n_partials=8,
                                                            bright=0.9) for i in (0, 7))), 0.2)


def _waltz(m, key, rng):
    roots = key + np.array([0, 7, 7, 0, 5, 0, 7, 0]) - 12
    ones = m.positions([0], 3)
    m.play_notes(ones, m.chord(ones, roots), lambda n: m.pluck(n, 0.8, 0.35), 0.6,
                 part="bass")
    pahs = m.positions([1, 2], 3)
    m.play_notes(pahs, m.chord(pahs, roots) + 12,
                 lambda n: _layer(*(m.pluck(n + i, 0.4, 0.18, n_partials=4) for i in (0, 4, 7))),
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
    click = _layer(m.tone([1700, 2600], [1.0, 0.5], 0.04, 0.008),
                   m.noise(0.02, 0.004, (2000, 6000)))
    m.play(m.positions([0, 1.5, 3, 5, 6.5], 8), click, 0.35)
    m.play(m.eighth_grid(), m.noise(0.07, 0.025, (3500, 7800)), 0.12, accent=(1, 1.8))
    bass = m.positions([0, 1.5, 2, 3.5], 4)
    fifth = np.where(np.floor(bass % m.bar) < m.bar / 2, 0, 7)
    m.play_notes(bass, m.chord(bass, roots - 12) + fifth,
                 lambda n: m.tone(_midi_hz(n) * np.array([1.0, 2.0]), [1.0, 0.3], 0.6, 0.3),
                 0.55, part="bass")
    guitar, notes = _voiced(m, m.positions([0, 1.5, 2.5, 3], 4), roots, sevenths, 12)
    m.play_notes(guitar, notes, lambda n: m.pluck(n, 0.6, 0.35, n_partials=4, bright=0.35),
                 0.12)


def _reggae(m, key, rng):
    roots = key - 12 + np.array([0, 5, 0, 7])          # i-iv-i-v
    drop = m.every_bar([m.bar // 2])                     # the one drop: 3 in 4/4
    m.play(drop, m.tone(55, 1.0, 0.4, 0.18, sweep=1.0, sweep_tau_s=0.02), 0.8)
    m.play(drop, _layer(m.tone(1500, 0.6, 0.05, 0.01), m.noise(0.06, 0.015, (1500, 5000))),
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
                 lambda n: m.tone(_midi_hz(n) * np.array([1.0, 2.0, 3.0]), [1.0, 0.3, 0.1],
                                  0.5, 0.3), 0.6, part="bass")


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
                 part="bass")
    comp = m.positions([1.5, 3.5], 4)
    comp = comp[rng.random(len(comp)) < 0.7]
    comp, notes = _voiced(m, comp, roots, rootless, 0)
    m.play_notes(comp, notes, lambda n: m.pluck(n, 0.5, 0.3, n_partials=8, bright=0.5,
                                                stretch=4e-4), 0.08)


_RENDERERS = {"salsa": _salsa, "belly": _belly, "rock": _rock, "waltz": _waltz,
              "techno": _techno, "bossa": _bossa, "reggae": _reggae, "jazz": _jazz}


def _perform(genre, tempo, n_samples, sample_rate, first_beat_s, rng, style):
    """The mix of one rendering before normalisation (``style`` checked and complete)."""
    plan_rng = rng.spawn(1)[0] if style["chord_every"] == "irregular" else None
    mix = _Mix(n_samples, sample_rate, tempo, first_beat_s, rng, style=style,
               native=GENRES[genre]["meter"], plan_rng=plan_rng)
    _RENDERERS[genre](mix, int(rng.integers(55, 67)), rng)
    return mix


def render(genre, tempo, *, duration_s, sample_rate=16000, first_beat_s=0.0, rng=None,
           style=None):
    """Synthesise music of a genre and style following a tempo curve.

    Parameters
    ----------
    genre : str
        One of :data:`GENRES`.
    tempo : array_like [shape=(K, 2)]
        Tempo curve, rows of ``(time_s, bpm)`` within ``synth_data.tempo.BPM_RANGE``;
        the BPM count beats of the meter (dotted quarters in 6/8).
    duration_s : float
        Length of the audio (s), > 0.
    sample_rate : int
        Samples per second (Hz); the project uses 16 kHz.
    first_beat_s : float
        Time of the first beat, a downbeat (s).
    rng : None, int or np.random.Generator
        Source of the key, instrumentation, levels and humanisation.
    style : dict, optional
        ``meter``, ``chord_every``, ``swing``, ``timing_sd_s`` (module docstring); keys
        left out or None take the genre's defaults (:func:`default_style`), and None
        renders the genre's own style.

    Returns
    -------
    audio : np.ndarray [shape=(N,)]
        Samples in [-1, 1], ``N = round(duration_s * sample_rate)``.
    beats : np.ndarray [shape=(B, 2)]
        Rows of ``(time_s, bar_position)`` of the beats within the audio, bar positions
        1 .. beats per bar of the meter.

    Raises
    ------
    InputError
        If the genre is unknown, a style key or value is out of its range, or the
        duration, sample rate or tempo are invalid.
    """
    _check_genre(genre)
    if not duration_s > 0 or not sample_rate >= 8000:
        raise InputError(f"music needs duration_s > 0 and sample_rate >= 8000 Hz, got "
                         f"{duration_s} s at {sample_rate} Hz")
    tempo = validate_tempo(tempo, name=f"{genre} music tempo")
    style = _style(genre, style)
    rng = np.random.default_rng(rng)
    sound_rng, noise_rng = rng.spawn(2)
    n = int(round(duration_s * sample_rate))
    audio = _perform(genre, tempo, n, int(sample_rate), float(first_beat_s), sound_rng,
                     style).audio
    peak = np.max(np.abs(audio)) or 1.0
    floor_db = noise_rng.uniform(*NOISE_FLOOR_DB)
    audio = PEAK * audio / peak + PEAK * 10 ** (-floor_db / 20) * noise_rng.standard_normal(n)
    beats = beat_times(tempo, duration_s=duration_s, first_beat_s=first_beat_s,
                       beats_per_bar=METERS[style["meter"]][0])
    return np.clip(audio, -1.0, 1.0), beats
