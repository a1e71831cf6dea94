"""Spectra computed a block of frames at a time give the numbers of one whole transform.

The onset envelope, the bass chroma and the pulse evidence bound their memory on long
files by working through blocks (issue 14); the block size must not change a result.
"""

import numpy as np
import pytest

from dancebench.audio import harmony, onsets, pulse
from synth_data import music
from synth_data.tempo import tempo_curve


@pytest.fixture(scope="module")
def salsa():
    return music.render("salsa", tempo_curve("constant", 185.0, 12.0), duration_s=12.0,
                        rng=3)[0].astype(np.float32)


def _in_blocks(monkeypatch, module, name, compute, small):
    """``compute()`` with the module's block size ``name`` unbounded, then ``small``."""
    monkeypatch.setattr(module, name, 10**9)
    whole = compute()
    monkeypatch.setattr(module, name, small)
    return whole, compute()


def test_onset_envelope_is_the_same_in_any_block_size(monkeypatch, salsa):
    whole, blocks = _in_blocks(monkeypatch, onsets, "BLOCK_FRAMES",
                               lambda: onsets.spectral_flux(salsa, 16000)[0], small=37)
    assert np.array_equal(blocks, whole)


def test_bass_chroma_is_the_same_in_any_block_size(monkeypatch, salsa):
    whole, blocks = _in_blocks(monkeypatch, harmony, "BLOCK_FRAMES",
                               lambda: harmony.bass_chroma(salsa, 16000)[0], small=7)
    assert np.array_equal(blocks, whole)


def test_pulse_evidence_is_the_same_in_any_batch_size(monkeypatch, salsa):
    envelope, rate = onsets.spectral_flux(salsa, 16000)
    whole, blocks = _in_blocks(monkeypatch, pulse, "STRETCH_BATCH",
                               lambda: pulse.pulse_evidence(envelope, rate), small=5)
    assert whole > 5.0  # music: the comparison is not between two zeros
    assert blocks == whole
