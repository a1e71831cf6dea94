"""Music synthesis at known beats, from a family of styles, in NumPy/SciPy.

Every sound is synthesised (decaying sinusoids, filtered noise bursts, plucked-string,
sawtooth and organ tones) and scheduled on the *beat phase* of a tempo curve
(:mod:`synth_data.tempo`): a pattern position ``p`` (in beats within a cycle of ``c``
beats) sounds at ``phase_to_time(n * c + p)``, so rhythm follows a changing tempo
exactly. Beat 0 sounds at ``first_beat_s`` and is a downbeat.

Styles. A *style* (:func:`render` ``style``; drawn by :func:`draw_style`) sets

- ``meter`` -- one of :data:`METERS`: 2/4, 3/4 and 4/4 are simple meters (2, 3 and 4
  beats of two eighths); in 6/8 the beat is the dotted quarter, two beats per bar, each
  of three eighths (a compound meter). Bar positions of the beats count 1 ..
  beats per bar. A genre's patterns are written in its native meter and carried to
  another meter bar by bar: target beat ``j`` of a bar of ``b`` beats plays the
  native beat ``j`` for ``j < b - 1`` (at most the native bar's last but one) and the
  native last beat on the last beat (so backbeats and anticipations survive), and in a
  compound meter the off-beat eighth of a beat (0.5) falls on its last eighth (2/3),
  positions in between piecewise linearly (0.25 on 1/3, 0.75 on 5/6).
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

Realism (:func:`render` ``realism``, :data:`REALISMS`). All of the above is the
``studio`` level. At ``lab`` and ``field`` the same styles are arranged as General MIDI
note lists (:mod:`synth_data.arrangement`), played by FluidSynth on sampled instruments
(:mod:`synth_data.instruments`) and mastered in a room (:mod:`synth_data.master`); they
add :data:`RUBATO`, a piece with no steady pulse and no beats (its style is ignored).

The genres' patterns are in :mod:`synth_data.patterns`, the voices in
:mod:`synth_data.mix`. This module offers :data:`GENRES` (native meter, beats per bar
and typical tempo per genre), :data:`UNKNOWN_STYLES`, the family of styles
(:data:`METERS`, :data:`CHORD_EVERY`, :data:`SWING_RANGE`, :data:`TIMING_SD_FAMILY_S`),
:func:`default_style`, :func:`draw_style` and :func:`render`.

References
----------
A. Friberg and A. Sundström, "Swing ratios and ensemble timing in jazz performance:
evidence for a common rhythmic pattern", Music Perception 19(3), 2002.
"""

from __future__ import annotations

import numbers

import numpy as np

from synth_data import arrangement
from synth_data.errors import InputError
from synth_data.mix import METERS, Mix
from synth_data.patterns import RENDERERS
from synth_data.tempo import beat_times, validate_tempo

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
#: Swing: share of an eighth by which off-beat eighths are delayed.
SWING_RANGE = (0.0, 0.33)
#: Share of drawn styles played straight (swing 0).
STRAIGHT_SHARE = 0.25
#: Expressive timing drawn for a style (s, standard deviation per note); a style may set
#: anything from 0 to the upper end.
TIMING_SD_FAMILY_S = (0.005, 0.02)
#: Keys of a style dict.
STYLE_KEYS = ("meter", "chord_every", "swing", "timing_sd_s")

#: How the music is made: ``studio`` synthesises it (this module), ``lab`` and ``field``
#: play an arrangement on sampled instruments in a room (:func:`recorded`).
REALISMS = ("studio", "lab", "field")
#: A style with no steady pulse, rendered only at the recorded-sounding levels.
RUBATO = "rubato"

#: Peak level of the rendered audio.
PEAK = 0.8
#: Noise floor range (dB below the peak).
NOISE_FLOOR_DB = (40.0, 50.0)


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
    if isinstance(every, numbers.Real) and not isinstance(every, bool) and every in CHORD_EVERY:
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


def _perform(genre, tempo, n_samples, sample_rate, first_beat_s, rng, style):
    """The mix of one rendering before normalisation (``style`` checked and complete)."""
    plan_rng = rng.spawn(1)[0] if style["chord_every"] == "irregular" else None
    mix = Mix(n_samples, sample_rate, tempo, first_beat_s, rng, style=style,
               native=GENRES[genre]["meter"], plan_rng=plan_rng)
    RENDERERS[genre](mix, int(rng.integers(55, 67)), rng)
    return mix


def render(genre, tempo, *, duration_s, sample_rate=16000, first_beat_s=0.0, rng=None,
           style=None, realism="studio"):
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
    realism : str
        One of :data:`REALISMS`: ``studio`` (synthesised, the default) or the
        recorded-sounding ``lab`` and ``field`` (:func:`recorded`), which also play
        :data:`RUBATO`.

    Returns
    -------
    audio : np.ndarray [shape=(N,)]
        Samples in [-1, 1], ``N = round(duration_s * sample_rate)``.
    beats : np.ndarray [shape=(B, 2)]
        Rows of ``(time_s, bar_position)`` of the beats within the audio, bar positions
        1 .. beats per bar of the meter; none for :data:`RUBATO`.

    Raises
    ------
    InputError
        If the genre or realism is unknown, a style key or value is out of its range, or
        the duration, sample rate or tempo are invalid.
    """
    if realism not in REALISMS:
        raise InputError(f"music realism {realism!r} not one of {', '.join(REALISMS)}")
    if not (genre == RUBATO and realism != "studio"):
        _check_genre(genre)
    if not duration_s > 0 or not sample_rate >= 8000:
        raise InputError(f"music needs duration_s > 0 and sample_rate >= 8000 Hz, got "
                         f"{duration_s} s at {sample_rate} Hz")
    tempo = validate_tempo(tempo, name=f"{genre} music tempo")
    style = _style("salsa" if genre == RUBATO else genre, style)  # rubato: checked, unused
    rng = np.random.default_rng(rng)
    if realism != "studio":
        return recorded(genre, tempo, duration_s=duration_s, sample_rate=int(sample_rate),
                        first_beat_s=float(first_beat_s), rng=rng, style=style,
                        realism=realism)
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


def recorded(genre, tempo, *, duration_s, sample_rate, first_beat_s, rng, style, realism):
    """Recorded-sounding music: an arrangement on sampled instruments, in a room.

    The genre's arrangement (:func:`synth_data.arrangement.arrange`, the style's meter,
    swing, harmony and expressive timing and dynamics) is rendered by FluidSynth
    (:func:`synth_data.instruments.render`) and passed through the room and master
    chain of the realism level (:func:`synth_data.master.master`). Arguments are those
    of :func:`render`, checked. The beats are the tempo curve's, as at ``studio``; the
    notes on them carry the timing noise, the beats do not.
    """
    from synth_data import instruments, master

    score_rng, master_rng = rng.spawn(2)
    native = GENRES[genre]["meter"] if genre in GENRES else "4/4"
    notes = arrangement.arrange(genre, tempo, duration_s=duration_s, first_beat_s=first_beat_s,
                                rng=score_rng, style=style, native=native)
    dry = instruments.render(notes, duration_s)
    audio = master.master(dry, instruments.RENDER_RATE, realism, master_rng,
                          sample_rate=sample_rate, peak=PEAK)
    n = int(round(duration_s * sample_rate))
    audio = np.pad(audio[:n], (0, max(n - len(audio), 0)))
    if genre == RUBATO:
        return audio, np.zeros((0, 2))
    beats = beat_times(tempo, duration_s=duration_s, first_beat_s=first_beat_s,
                       beats_per_bar=METERS[style["meter"]][0])
    return audio, beats
