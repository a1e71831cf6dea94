"""The mixing desk of the synthesised music: voices scheduled on the beat phase of a tempo map.

A :class:`Mix` holds one rendering's sample buffer, its tempo curve
(:mod:`synth_data.tempo`), its style (meter, swing, harmonic rhythm, expressive timing;
:mod:`synth_data.music`) and its humanisation. It carries a genre's patterns, written in
the genre's native meter, to the style's meter (:meth:`Mix.positions`), swings them,
and synthesises the voices the patterns play (decaying sinusoids, filtered noise
bursts, plucked strings, sawtooth and organ tones, a flute, a clap), each hit with a
log-normal gain and Gaussian timing noise.

Offers :class:`Mix`, :data:`METERS`, :data:`IRREGULAR_CHORD_BEATS`, :func:`layer` and
:func:`midi_hz`.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfilt

from synth_data.tempo import phase_to_time, time_to_phase

#: Beats per bar and eighths per beat of each meter (6/8: two dotted-quarter beats of three
#: eighths each).
METERS = {"2/4": (2, 2), "3/4": (3, 2), "4/4": (4, 2), "6/8": (2, 3)}
#: Chord durations (beats) of an ``"irregular"`` harmonic rhythm, drawn uniformly per chord.
IRREGULAR_CHORD_BEATS = (1, 2, 3, 4, 6)
#: Range of the per-seed timing noise of the hits of a genre's default style (s, sd).
TIMING_SD_RANGE_S = (0.002, 0.006)
#: Log-normal spread of an instrument's level per seed, and of each hit's gain.
LEVEL_SD = 0.2
HIT_GAIN_SD = 0.15


def layer(*sounds):
    """Sum of sounds of different lengths, zero-padded to the longest."""
    out = np.zeros(max(len(s) for s in sounds))
    for s in sounds:
        out[:len(s)] += s
    return out


def midi_hz(note):
    """Frequency (Hz) of MIDI note numbers (A4 = 69 = 440 Hz).

    Examples
    --------
    >>> float(midi_hz(69)), float(midi_hz(81))
    (440.0, 880.0)
    """
    return 440.0 * 2.0 ** ((np.asarray(note, dtype=float) - 69.0) / 12.0)


class Mix:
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
        """Sample times (s) of a sound lasting ``duration_s``."""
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
        """A linear attack of ``attack_s`` and an exponential decay of time constant ``tau_s``."""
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
        """A decaying burst of noise band-passed to ``band_hz`` (second-order Butterworth)."""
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
        f = midi_hz(note)
        out = np.zeros(len(self.t(duration_s)))
        for k in range(1, n_partials + 1):
            fk = k * f * np.sqrt(1.0 + stretch * k * k) if stretch else k * f
            if fk < 0.45 * self.sr:  # no aliasing
                out += bright ** (k - 1) * self.tone(fk, 1.0, duration_s, tau_s / k ** 0.5)
        return out

    def saw(self, note, duration_s, tau_s, n_partials=16):
        """A sawtooth (partial k at amplitude 1/k), band-limited below 0.45 * sample rate."""
        f = float(midi_hz(note))
        ks = np.arange(1, n_partials + 1)
        ks = ks[ks * f < 0.45 * self.sr]
        return self.tone(ks * f, 1.0 / ks, duration_s, tau_s)

    def organ(self, note, duration_s, tau_s):
        """A drawbar organ: sine partials 1, 2, 3, 4, 6, 8 of the note, sustained."""
        f = float(midi_hz(note))
        ks = np.array([1, 2, 3, 4, 6, 8])
        amps = np.array([1.0, 0.8, 0.6, 0.5, 0.35, 0.3])
        keep = ks * f < 0.45 * self.sr
        return self.tone(ks[keep] * f, amps[keep], duration_s, tau_s, sweep=0.0)

    def metal(self, base_hz, duration_s, tau_s):
        """A cymbal: inharmonic partials of ``base_hz`` over high-passed noise."""
        f = base_hz * np.array([1.0, 1.342, 1.726, 2.254, 2.618, 3.13])
        f = f[f < 0.45 * self.sr]
        return layer(self.tone(f, 0.7 ** np.arange(len(f)), duration_s, tau_s),
                      0.6 * self.noise(duration_s, tau_s / 2, (4000, 7800)))

    def flute(self, note, duration_s):
        """A flute: a breathy, sustained sine with weak harmonics and a 5 Hz vibrato."""
        t = self.t(duration_s)
        f = float(midi_hz(note)) * (1.0 + 0.006 * np.sin(2 * np.pi * 5.0 * t))
        cycles = np.cumsum(f) / self.sr
        body = sum(a * np.sin(2 * np.pi * k * cycles) for k, a in ((1, 1.0), (2, 0.2), (3, 0.06)))
        swell = np.minimum(t / 0.06, 1.0) * np.clip((duration_s - t) / 0.1, 0.0, 1.0)
        return swell * (body + 0.05 * self.noise(duration_s, duration_s, (1000, 4000)))

    def clap(self):
        """A hand clap: three band-passed noise bursts about 8 ms apart."""
        bursts = [np.concatenate([np.zeros(int(d * self.sr)), self.noise(0.12, tau, (900, 2600))])
                  for d, tau in ((0.0, 0.006), (0.008, 0.006), (0.017, 0.04))]
        return layer(*bursts)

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

    def play_notes(self, phases, notes, make_sound, gain, *, accent=None, part=None):
        """Play pitched hits: ``notes[i]`` (MIDI) at ``phases[i]``, one sound per pitch."""
        phases, notes = np.asarray(phases), np.asarray(notes)
        level = self.level()
        for note in np.unique(notes):
            self.play(phases[notes == note], make_sound(note), gain, accent=accent, level=level,
                      part=part, note=int(note))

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
