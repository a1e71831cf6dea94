"""`load_audio`: every format users have, streamed WAVs, long files in blocks, every bad file.

The files are made in tmp: libsndfile writes FLAC, OGG, MP3 and AIFF; the ffmpeg binary of
imageio-ffmpeg makes m4a, video files and an MP3 without a Xing header.
"""

import struct
import subprocess

import imageio_ffmpeg
import numpy as np
import pytest
import soundfile as sf
import soxr

from dancebench.errors import InputError
from dancebench.io import load_audio
from dancebench.io.audio import BLOCK_FRAMES

FREQ_TOL_HZ = 2.0  # 1 s of audio: 1 Hz FFT bins, plus codec error
LENGTH_TOL = 0.03  # lossy codecs pad or trim up to a frame (1152 samples at 44.1 kHz)


def _stereo(seconds=1.0, sr=44100):
    t = np.arange(int(seconds * sr)) / sr
    tone = np.sin(2 * np.pi * 440 * t)
    return np.column_stack([0.5 * tone, 0.3 * tone]).astype(np.float32)


def _ffmpeg(*args):
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-v", "error", "-y", *args],
                   check=True)


def _assert_tone(y, sr, seconds=1.0):
    assert sr == 16000 and y.dtype == np.float32 and y.ndim == 1
    assert abs(len(y) / (seconds * sr) - 1) < LENGTH_TOL, len(y)
    freqs = np.fft.rfftfreq(len(y), 1 / sr)
    assert abs(freqs[np.argmax(np.abs(np.fft.rfft(y)))] - 440) <= FREQ_TOL_HZ


@pytest.mark.parametrize("name, fmt", [("a.flac", "FLAC"), ("a.ogg", "OGG"), ("a.mp3", "MP3"),
                                       ("a.aiff", "AIFF"), ("a.aif", "AIFF")])
def test_formats_libsndfile_reads(tmp_path, name, fmt):
    sf.write(tmp_path / name, _stereo(), 44100, format=fmt)
    _assert_tone(*load_audio(tmp_path / name))


def test_the_suffix_does_not_matter(tmp_path):
    sf.write(tmp_path / "a.flac", _stereo(), 44100)
    (tmp_path / "a.flac").rename(tmp_path / "misnamed.mp3")
    _assert_tone(*load_audio(tmp_path / "misnamed.mp3"))


@pytest.mark.parametrize("name, video", [("a.m4a", False), ("a.mp4", True), ("a.mkv", True)])
def test_m4a_and_video_files_through_ffmpeg(tmp_path, name, video):
    sf.write(tmp_path / "src.wav", _stereo(), 44100)
    picture = ["-f", "lavfi", "-i", "testsrc=size=64x48:rate=10", "-t", "1"] if video else []
    _ffmpeg(*picture, "-i", str(tmp_path / "src.wav"), "-c:a", "aac", "-shortest",
            str(tmp_path / name))
    _assert_tone(*load_audio(tmp_path / name))


def test_a_video_without_sound_is_refused(tmp_path):
    _ffmpeg("-f", "lavfi", "-i", "testsrc=size=64x48:rate=10", "-t", "1", str(tmp_path / "v.mp4"))
    with pytest.raises(InputError, match="v.mp4: no audio stream"):
        load_audio(tmp_path / "v.mp4")


@pytest.mark.parametrize("riff, data", [(0xFFFFFFFF, 0xFFFFFFFF), (0xFFFFFFFF, None), (0, 0)])
def test_streamed_wav_with_placeholder_lengths(tmp_path, riff, data):
    pcm = np.random.default_rng(0).integers(-16000, 16000, 8000).astype(np.int16)
    sf.write(tmp_path / "a.wav", pcm, 16000, subtype="PCM_16")
    raw = bytearray((tmp_path / "a.wav").read_bytes())
    raw[4:8] = struct.pack("<I", riff)
    if data is not None:
        at = raw.find(b"data")
        raw[at + 4:at + 8] = struct.pack("<I", data)
    (tmp_path / "s.wav").write_bytes(bytes(raw))
    y, _ = load_audio(tmp_path / "s.wav")
    assert np.array_equal(y, pcm / np.float32(32768))  # 16 kHz PCM: exact by either decoder


@pytest.mark.parametrize("fmt", ["flac", "mp3", "ogg"])
def test_files_ffmpeg_wrote_to_a_pipe(tmp_path, fmt):
    sf.write(tmp_path / "src.wav", _stereo(3.0), 44100)
    with open(tmp_path / f"s.{fmt}", "wb") as out:
        subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-v", "error", "-i",
                        str(tmp_path / "src.wav"), "-f", fmt, "-"], stdout=out, check=True)
    _assert_tone(*load_audio(tmp_path / f"s.{fmt}"), seconds=3.0)


def test_mp3_without_a_xing_header_is_read_to_its_end(tmp_path):
    sf.write(tmp_path / "src.wav", _stereo(3.0), 44100)
    _ffmpeg("-i", str(tmp_path / "src.wav"), "-c:a", "libmp3lame", "-q:a", "4",
            "-write_xing", "0", str(tmp_path / "vbr.mp3"))
    _assert_tone(*load_audio(tmp_path / "vbr.mp3"), seconds=3.0)


def test_blocks_give_the_one_shot_mixdown_and_resampling(tmp_path):
    stereo = np.random.default_rng(1).uniform(-0.5, 0.5, (3 * BLOCK_FRAMES + 123, 2))
    sf.write(tmp_path / "a.wav", stereo.astype(np.float32), 44100, subtype="FLOAT")
    y, _ = load_audio(tmp_path / "a.wav")
    whole = soxr.resample(stereo.astype(np.float32).mean(axis=1), 44100, 16000, quality="HQ")
    assert np.array_equal(y, whole)
    y, _ = load_audio(tmp_path / "a.wav", sr=44100)
    assert np.array_equal(y, stereo.astype(np.float32).mean(axis=1))


@pytest.mark.parametrize("name, fmt, message", [
    ("cut.wav", "WAV", "WAV header states .* bytes, the file has .*truncated"),
    ("cut.aiff", "AIFF", "AIFF header states .* bytes, the file has .*truncated"),
    ("cut.flac", "FLAC", "cannot decode audio after .* truncated or corrupt"),
    ("cut.mp3", "MP3", "its header states 132300 frames, only .* decode .*truncated"),
])
def test_truncated_files_are_refused(tmp_path, name, fmt, message):
    sf.write(tmp_path / "whole", _stereo(3.0), 44100, format=fmt)
    data = (tmp_path / "whole").read_bytes()
    (tmp_path / name).write_bytes(data[:len(data) // 2])
    with pytest.raises(InputError, match=f"{name}: {message}"):
        load_audio(tmp_path / name)


def test_a_truncated_m4a_is_refused_with_what_ffmpeg_says(tmp_path):
    sf.write(tmp_path / "src.wav", _stereo(3.0), 44100)
    _ffmpeg("-i", str(tmp_path / "src.wav"), "-c:a", "aac", "-movflags", "+faststart",
            str(tmp_path / "whole.m4a"))
    data = (tmp_path / "whole.m4a").read_bytes()
    (tmp_path / "cut.m4a").write_bytes(data[:len(data) // 2])
    with pytest.raises(InputError, match=r"cut.m4a: cannot decode audio after .* s, ffmpeg "
                                         r"reports .*partial file"):
        load_audio(tmp_path / "cut.m4a")


def test_without_ffmpeg_the_error_says_so(tmp_path, monkeypatch):
    def missing():
        raise RuntimeError("No ffmpeg exe could be found")

    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", missing)
    (tmp_path / "a.m4a").write_bytes(b"\0\0\0\x18ftypM4A " + bytes(100))
    with pytest.raises(InputError, match="a.m4a: libsndfile cannot read it .* and no ffmpeg "
                                         "was found"):
        load_audio(tmp_path / "a.m4a")


def test_empty_file_and_bad_rate(tmp_path):
    (tmp_path / "empty.wav").write_bytes(b"")
    with pytest.raises(InputError, match=r"empty.wav: cannot decode audio, the file is empty"):
        load_audio(tmp_path / "empty.wav")
    with pytest.raises(InputError, match="sample rate must be a positive integer in Hz, got "
                                         "16000.0"):
        load_audio(tmp_path / "empty.wav", sr=16000.0)


def test_a_text_file_renamed_wav_is_not_audio(tmp_path):
    (tmp_path / "notes.wav").write_text("tempo 120, salsa\nsecond line ü\n" * 40)
    with pytest.raises(InputError, match=r"notes.wav: not audio, the file holds text \(it "
                                         r"begins 'tempo 120, salsa"):
        load_audio(tmp_path / "notes.wav")


def test_bytes_no_decoder_knows_are_refused_with_both_reasons(tmp_path):
    (tmp_path / "junk.ogg").write_bytes(bytes(np.random.default_rng(2).integers(0, 256, 5000,
                                                                                dtype=np.uint8)))
    with pytest.raises(InputError, match=r"junk.ogg: cannot decode audio \(libsndfile: .*; "
                                         r"ffmpeg: .*\); expected a sound file"):
        load_audio(tmp_path / "junk.ogg")


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_nan_or_infinite_samples_say_where(tmp_path, value):
    audio = np.full(16000, 0.1, dtype=np.float32)
    audio[1000:1010] = value
    sf.write(tmp_path / "bad.wav", audio, 16000, subtype="FLOAT")
    with pytest.raises(InputError, match=r"bad.wav: 10 NaN or infinite samples .*first at "
                                         r"0.062 s"):
        load_audio(tmp_path / "bad.wav")
