"""Sampled instruments: a note list rendered by FluidSynth with a General MIDI SoundFont.

An arrangement (:mod:`synth_data.arrangement`) is written as a Standard MIDI File (with
``mido``): one MIDI channel per General MIDI program (channel 10 for the percussion kit),
a fixed tempo of one beat per second so that a tick is ``1 / TICKS_PER_S`` s and onsets
keep sub-millisecond precision. The ``fluidsynth`` command renders it offline
(``-F``, faster than real time) at ``RENDER_RATE`` Hz, with FluidSynth's own reverb and
chorus off (the room comes after, :mod:`synth_data.master`) and 32-bit float output (no
dither), so the same notes give identical samples. FluidSynth schedules events on its
64-sample blocks, within 1.5 ms at 44.1 kHz.

The SoundFont is the first of :data:`SOUNDFONTS` that exists (Debian's
``fluid-soundfont-gm``, FluidR3_GM), or the file named by the environment variable
``DANCEBENCH_SOUNDFONT``.

Offers :func:`to_midi`, :func:`soundfont`, :func:`render` and :data:`RENDER_RATE`.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from synth_data.arrangement import DRUMS
from synth_data.errors import InputError, WorldError

#: Sample rate of the synthesiser (Hz); the master chain runs at it too.
RENDER_RATE = 44100
#: MIDI ticks per second (the file's tempo is one beat per second).
TICKS_PER_S = 10000
#: Where the General MIDI SoundFont is looked for.
SOUNDFONTS = ("/usr/share/sounds/sf2/FluidR3_GM.sf2", "/usr/share/sounds/sf2/default-GM.sf2")
#: FluidSynth's master gain (its default, 0.2, leaves a full band near -20 dBFS).
GAIN = 0.5
#: Seconds rendered after the last note ends (release tails), cut afterwards.
TAIL_S = 1.0
PERCUSSION_CHANNEL = 9


class MissingSynthError(WorldError):
    """The ``fluidsynth`` command or the General MIDI SoundFont is not installed."""


def soundfont():
    """Path of the General MIDI SoundFont (``DANCEBENCH_SOUNDFONT`` or :data:`SOUNDFONTS`).

    Raises
    ------
    MissingSynthError
        The file named by ``DANCEBENCH_SOUNDFONT`` does not exist, or (unset) none of
        :data:`SOUNDFONTS` does.
    """
    named = os.environ.get("DANCEBENCH_SOUNDFONT")
    if named:
        if not Path(named).is_file():
            raise MissingSynthError(f"DANCEBENCH_SOUNDFONT={named}: no such SoundFont file")
        return named
    for path in SOUNDFONTS:
        if Path(path).is_file():
            return path
    raise MissingSynthError(f"no General MIDI SoundFont at {' or '.join(SOUNDFONTS)}; install "
                            "Debian's fluid-soundfont-gm (scripts/setup.sh) or set "
                            "DANCEBENCH_SOUNDFONT")


def _channels(programs):
    """MIDI channel of each program: 9 for drums, the others in order, skipping 9."""
    melodic = [p for p in sorted(set(programs)) if p != DRUMS]
    free = [c for c in range(16) if c != PERCUSSION_CHANNEL]
    if len(melodic) > len(free):
        raise InputError(f"an arrangement uses {len(melodic)} programs; a MIDI file holds "
                         f"{len(free)} besides the percussion channel")
    return {DRUMS: PERCUSSION_CHANNEL, **dict(zip(melodic, free, strict=False))}


def to_midi(notes):
    """A ``mido.MidiFile`` playing ``notes`` (:data:`~synth_data.arrangement.NOTE_DTYPE`)."""
    import mido

    channel = _channels(notes["program"].tolist())
    track = mido.MidiTrack([mido.MetaMessage("set_tempo", tempo=1_000_000, time=0)])
    for program, ch in channel.items():
        if program != DRUMS:
            track.append(mido.Message("program_change", channel=ch, program=int(program)))
    on = np.round(notes["onset_s"] * TICKS_PER_S).astype(np.int64)
    off = np.round((notes["onset_s"] + notes["duration_s"]) * TICKS_PER_S).astype(np.int64)
    # note-offs before note-ons at the same tick, so a repeated pitch is struck again
    events = sorted([(int(t), 0, i) for i, t in enumerate(off)]
                    + [(int(t), 1, i) for i, t in enumerate(on)])
    last = 0
    for tick, kind, i in events:
        note = notes[i]
        ch = channel[int(note["program"])]
        velocity = int(note["velocity"]) if kind else 0
        track.append(mido.Message("note_on" if kind else "note_off", channel=ch,
                                  note=int(note["pitch"]), velocity=velocity,
                                  time=tick - last))
        last = tick
    midi = mido.MidiFile(ticks_per_beat=TICKS_PER_S)
    midi.tracks.append(track)
    return midi


def render(notes, duration_s):
    """Render a note list with FluidSynth: mono float samples at :data:`RENDER_RATE`.

    Parameters
    ----------
    notes : np.ndarray [dtype=NOTE_DTYPE]
    duration_s : float
        Length of the output (s); sound past it is cut, silence pads it.

    Returns
    -------
    audio : np.ndarray [shape=(round(duration_s * RENDER_RATE),)]
        The mean of FluidSynth's two channels.

    Raises
    ------
    MissingSynthError
        ``fluidsynth`` or the SoundFont is not installed.
    WorldError
        FluidSynth failed; its message is quoted.
    """
    import soundfile as sf

    exe = shutil.which("fluidsynth")
    if exe is None:
        raise MissingSynthError("the fluidsynth command is not installed; install Debian's "
                                "fluidsynth (scripts/setup.sh)")
    font = soundfont()
    n = int(round(duration_s * RENDER_RATE))
    with tempfile.TemporaryDirectory(prefix="dancebench-fluid-") as tmp:
        mid, wav = Path(tmp) / "notes.mid", Path(tmp) / "notes.wav"
        midi = to_midi(notes)
        midi.tracks[0].append(_end_of_track(notes, duration_s))
        midi.save(mid)
        cmd = [exe, "-n", "-i", "-q", "-R", "0", "-C", "0", "-g", str(GAIN), "-o",
               "synth.cpu-cores=1", "-r", str(RENDER_RATE), "-O", "float", "-T", "wav",
               "-F", str(wav), font, str(mid)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0 or not wav.is_file():
            raise WorldError(f"fluidsynth failed on {len(notes)} notes (exit "
                             f"{done.returncode}): {done.stderr.strip()[-500:]}")
        audio, _ = sf.read(wav, dtype="float64", always_2d=True)
    audio = audio.mean(axis=1)[:n]
    return np.pad(audio, (0, n - len(audio)))


def _end_of_track(notes, duration_s):
    import mido

    ends = notes["onset_s"] + notes["duration_s"]
    last = float(ends.max()) if len(notes) else 0.0
    return mido.MetaMessage("end_of_track", time=int(round(
        max(duration_s - last, 0.0) * TICKS_PER_S)))
