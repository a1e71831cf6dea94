"""Music synthesis at known beats: salsa, belly dance, rock and waltz, in NumPy/SciPy.

Every sound is synthesised (decaying sinusoids, filtered noise bursts, a plucked-string
tone) and scheduled on the *beat phase* of a tempo curve (:mod:`synth_data.tempo`):
a pattern position ``p`` (in beats within a cycle of ``c`` beats) sounds at
``phase_to_time(n * c + p)``, so rhythm follows a changing tempo exactly. Beat 0 sounds
at ``first_beat_s`` and is a downbeat.

Rhythms (positions in beats from the bar start):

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

Every genre sounds an instrument on every beat, so truth beats coincide with audio
onsets. Playing is humanised: each hit moves by Gaussian timing noise (a few ms; never
before t = 0), gains vary log-normally, and each seed picks the key, the optional
instruments, their levels and small timbre changes. A noise floor (40-50 dB below the
peak) is added and the result peak-normalised to ``PEAK``.

Output: ``audio`` (N,) float in [-1, 1] at ``sample_rate`` Hz (16 kHz by default),
``N = round(duration_s * sample_rate)``, and ``beats`` (B, 2) rows of
``(time_s, bar_position)`` from :func:`synth_data.tempo.beat_times`.

This module offers :data:`GENRES` (beats per bar and typical tempo per genre) and
:func:`render`.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfilt

from synth_data.errors import InputError
from synth_data.tempo import beat_times, phase_to_time, time_to_phase, validate_tempo

#: Beats per bar and the typical tempo (BPM) of each genre.
GENRES = {
    "salsa": {"beats_per_bar": 4, "bpm": 185.0},
    "belly": {"beats_per_bar": 4, "bpm": 134.0},
    "rock": {"beats_per_bar": 4, "bpm": 120.0},
    "waltz": {"beats_per_bar": 3, "bpm": 90.0},
}
#: Peak level of the rendered audio.
PEAK = 0.8
#: Range of the per-seed timing noise of the hits (s, standard deviation).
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


class _Mix:
    """A sample buffer plus the tempo map and the humanisation of one rendering."""

    def __init__(self, n_samples, sample_rate, tempo, first_beat_s, rng):
        self.audio = np.zeros(n_samples)
        self.sr = sample_rate
        self.tempo, self.first_beat_s, self.rng = tempo, first_beat_s, rng
        self.n_beats = time_to_phase(tempo, [n_samples / sample_rate],
                                     first_beat_s=first_beat_s)[0]
        self.timing_sd = rng.uniform(*TIMING_SD_RANGE_S)

    # -- time
    def t(self, duration_s):
        return np.arange(int(duration_s * self.sr)) / self.sr

    def positions(self, pattern, cycle_beats):
        """Beat phases of a pattern repeated every ``cycle_beats`` over the whole track."""
        pattern = np.asarray(pattern, dtype=float)
        cycles = np.arange(int(np.ceil(self.n_beats / cycle_beats)) + 1)
        phases = (cycles[:, None] * cycle_beats + pattern[None, :]).ravel()
        return phases[phases < self.n_beats]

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

    def pluck(self, note, duration_s, tau_s, n_partials=6, bright=0.6):
        """A plucked string: harmonics below 0.45 * sample rate, higher ones decaying faster."""
        f = _midi_hz(note)
        out = np.zeros(len(self.t(duration_s)))
        for k in range(1, n_partials + 1):
            if k * f < 0.45 * self.sr:  # no aliasing
                out += bright ** (k - 1) * self.tone(k * f, 1.0, duration_s, tau_s / k ** 0.5)
        return out

    # -- scheduling
    def play(self, phases, sound, gain, *, accent=None, level=None):
        """Add ``sound`` at the times of ``phases`` with humanised timing and gain.

        ``level`` is the instrument's level for this seed (drawn when omitted); ``accent``
        ``(every_beats, factor)`` scales hits on multiples of ``every_beats``.
        """
        phases = np.atleast_1d(phases)
        if len(phases) == 0:
            return
        level = self.level() if level is None else level
        times = phase_to_time(self.tempo, phases, first_beat_s=self.first_beat_s)
        times = np.maximum(times + self.timing_sd * self.rng.standard_normal(len(times)), 0.0)
        gains = level * gain * np.exp(HIT_GAIN_SD * self.rng.standard_normal(len(times)))
        if accent is not None:
            gains = gains * np.where(np.isclose(phases % accent[0], 0.0), accent[1], 1.0)
        n = len(self.audio)
        for start, g in zip(np.round(times * self.sr).astype(int), gains, strict=True):
            if start < n:
                seg = sound[:n - start]
                self.audio[start:start + len(seg)] += g * seg

    def play_notes(self, phases, notes, make_sound, gain):
        """Play pitched hits: ``notes[i]`` (MIDI) at ``phases[i]``, one sound per pitch."""
        phases, notes = np.asarray(phases), np.asarray(notes)
        level = self.level()
        for note in np.unique(notes):
            self.play(phases[notes == note], make_sound(note), gain, level=level)

    def level(self):
        """A per-seed instrument level, log-normal around 1."""
        return float(np.exp(LEVEL_SD * self.rng.standard_normal()))


# ---------------------------------------------------------------- genres
def _chord_root(phases, roots, bar_beats):
    """Root (MIDI) of the chord sounding at each phase, one chord per bar, cycling."""
    bars = np.floor(np.asarray(phases) / bar_beats).astype(int)
    return np.asarray(roots)[bars % len(roots)]


def _salsa(m, key, rng):
    roots = key + np.array([0, 5, 7, 5])               # I-IV-V-IV, one chord per bar
    bell = rng.uniform(0.9, 1.1)
    m.play(m.positions([0, 1.5, 3, 5, 6], 8), m.tone(2500 * bell, 1.0, 0.06, 0.02), 0.35)
    m.play(m.positions(np.arange(4), 4),
           m.tone([562 * bell, 845 * bell, 1690 * bell], [1.0, 0.6, 0.2], 0.2, 0.06), 0.45,
           accent=(4, 1.4))
    conga = rng.uniform(0.9, 1.15)
    m.play(m.positions([0, 0.5, 1.5, 2, 2.5], 4), m.tone(190 * conga, 1.0, 0.1, 0.04), 0.12)
    m.play(m.positions([1], 4), _layer(m.noise(0.08, 0.025, (600, 5000)),
                                      m.tone(400 * conga, 0.5, 0.08, 0.03)), 0.35)
    m.play(m.positions([3, 3.5], 4), m.tone(330 * conga, 1.0, 0.25, 0.12, sweep=0.15), 0.4)
    bass = m.positions([1.5, 3], 4)
    m.play_notes(bass, _chord_root(bass + 0.5, roots - 12, 4),
                 lambda n: m.pluck(n, 0.6, 0.3, bright=0.5), 0.5)
    montuno = m.positions([0, 1, 1.5, 2.5, 3, 3.5], 4)
    offsets = np.array([0, 4, 7, 12, 7, 4])[np.round(montuno * 2).astype(int) % 6]
    m.play_notes(montuno, _chord_root(montuno, roots + 12, 4) + offsets,
                 lambda n: m.pluck(n, 0.35, 0.25, n_partials=4, bright=0.4), 0.18)
    if rng.random() < 0.6:  # guiro scrape on every beat
        m.play(m.positions(np.arange(4), 4), m.noise(0.09, 0.04, (2000, 6000)), 0.08)
    if rng.random() < 0.5:  # timbale cascara
        m.play(m.positions([0, 1, 1.5, 2.5, 3], 4), m.tone(1200, 1.0, 0.05, 0.015), 0.12)


def _belly(m, key, rng):
    pitch = rng.uniform(0.9, 1.1)
    m.play(m.positions([0, 2], 4), m.tone(90 * pitch, 1.0, 0.4, 0.18, sweep=0.4), 0.7)
    m.play(m.positions([0.5, 1.5, 3], 4),
           _layer(m.noise(0.07, 0.02, (1500, 7000)), m.tone(700 * pitch, 0.4, 0.05, 0.015)),
           0.45)
    m.play(m.positions(np.arange(4), 4), m.noise(0.12, 0.05, (4000, 7800)), 0.35,
           accent=(4, 1.3))
    fills = m.positions([0.5, 1.5, 2.5, 3.5], 4)
    m.play(fills[rng.random(len(fills)) < 0.5], m.noise(0.06, 0.03, (4000, 7800)), 0.15)
    t = np.arange(len(m.audio)) / m.sr
    drone = sum(a * np.sin(2 * np.pi * k * _midi_hz(key - 12) * t)
                for k, a in ((1, 1.0), (2, 0.5), (3, 0.6), (4, 0.25), (6, 0.15)))
    m.audio += rng.uniform(0.03, 0.06) * drone * (1.0 + 0.2 * np.sin(2 * np.pi * 0.2 * t))
    hijaz = key + np.array([0, 1, 4, 5, 7, 8, 10, 12])
    phases = m.positions([0, 1, 2, 3], 4)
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
    m.play(m.positions(np.arange(8) / 2, 4), m.noise(0.05, 0.015, (6000, 7900)), 0.2,
           accent=(1, 1.5))
    roots = key + np.array([0, 5, 7, 5]) - 12
    eighths = m.positions(np.arange(8) / 2, 4)
    m.play_notes(eighths, _chord_root(eighths, roots, 4),
                 lambda n: m.pluck(n, 0.3, 0.15, bright=0.6), 0.3)
    bars = m.positions([0], 4)
    chord = _chord_root(bars, roots + 12, 4)
    m.play_notes(bars, chord, lambda n: _layer(*(m.pluck(n + i, 1.5, 0.6, n_partials=8,
                                                         bright=0.9) for i in (0, 7))), 0.2)


def _waltz(m, key, rng):
    roots = key + np.array([0, 7, 7, 0, 5, 0, 7, 0]) - 12
    ones = m.positions([0], 3)
    m.play_notes(ones, _chord_root(ones, roots, 3), lambda n: m.pluck(n, 0.8, 0.35), 0.6)
    pahs = m.positions([1, 2], 3)
    m.play_notes(pahs, _chord_root(pahs, roots, 3) + 12,
                 lambda n: _layer(*(m.pluck(n + i, 0.4, 0.18, n_partials=4) for i in (0, 4, 7))),
                 0.2)
    scale = key + 12 + np.array([0, 2, 4, 5, 7, 9, 11, 12])
    beats = m.positions([0, 1, 2], 3)
    keep = rng.random(len(beats)) < 0.6
    walk = np.clip(np.cumsum(rng.integers(-2, 3, len(beats))), -3, 4) + 3
    m.play_notes(beats[keep], scale[walk[keep] % len(scale)],
                 lambda n: m.pluck(n, 0.6, 0.3, n_partials=3, bright=0.3), 0.25)


_RENDERERS = {"salsa": _salsa, "belly": _belly, "rock": _rock, "waltz": _waltz}


def render(genre, tempo, *, duration_s, sample_rate=16000, first_beat_s=0.0, rng=None):
    """Synthesise music of a genre following a tempo curve.

    Parameters
    ----------
    genre : {"salsa", "belly", "rock", "waltz"}
    tempo : array_like [shape=(K, 2)]
        Tempo curve, rows of ``(time_s, bpm)`` within 40-300 BPM.
    duration_s : float
        Length of the audio (s), > 0.
    sample_rate : int
        Samples per second (Hz); the project uses 16 kHz.
    first_beat_s : float
        Time of the first beat, a downbeat (s).
    rng : None, int or np.random.Generator
        Source of the key, instrumentation, levels and humanisation.

    Returns
    -------
    audio : np.ndarray [shape=(N,)]
        Samples in [-1, 1], ``N = round(duration_s * sample_rate)``.
    beats : np.ndarray [shape=(B, 2)]
        Rows of ``(time_s, bar_position)`` of the beats within the audio.
    """
    if genre not in _RENDERERS:
        raise InputError(f"unknown music genre {genre!r}; known: {', '.join(sorted(GENRES))}")
    if not duration_s > 0 or not sample_rate >= 8000:
        raise InputError(f"music needs duration_s > 0 and sample_rate >= 8000 Hz, got "
                         f"{duration_s} s at {sample_rate} Hz")
    tempo = validate_tempo(tempo, name=f"{genre} music tempo")
    rng = np.random.default_rng(rng)
    sound_rng, noise_rng = rng.spawn(2)
    n = int(round(duration_s * sample_rate))
    mix = _Mix(n, int(sample_rate), tempo, float(first_beat_s), sound_rng)
    _RENDERERS[genre](mix, int(sound_rng.integers(55, 67)), sound_rng)
    audio = mix.audio
    peak = np.max(np.abs(audio)) or 1.0
    floor_db = noise_rng.uniform(*NOISE_FLOOR_DB)
    audio = PEAK * audio / peak + PEAK * 10 ** (-floor_db / 20) * noise_rng.standard_normal(n)
    beats = beat_times(tempo, duration_s=duration_s, first_beat_s=first_beat_s,
                       beats_per_bar=GENRES[genre]["beats_per_bar"])
    return np.clip(audio, -1.0, 1.0), beats
