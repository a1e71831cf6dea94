"""A take with only what a real recording has runs through every system command."""

import json
import shutil

import numpy as np
import pytest

from dancebench.cli import main
from synth_data.scenarios import generate

pytestmark = pytest.mark.smoke

#: take.json of a real recording (docs/take-format.md): nothing of how a world made it.
RECORDING_FIELDS = ("schema", "kind", "fps", "sample_rate", "n_frames", "n_samples", "size",
                    "cameras", "videos", "files")
#: Two repetitions of an 8-beat salsa figure need about 6 s; 3 cameras of 160x120 show the
#: markers well enough to track.
TINY = dict(preset="smoke", workers=1, progress=False, duration_s=6.0, width=160, height=120,
            n_cameras=3)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    take = generate("salsa-train", seed=3, out=tmp_path_factory.mktemp("real") / "take", **TINY)
    shutil.rmtree(take / "truth")
    meta = json.loads((take / "take.json").read_text())
    (take / "take.json").write_text(json.dumps({k: meta[k] for k in RECORDING_FIELDS
                                                if k in meta}))
    return take


def test_system_commands_run_without_truth(recording, tmp_path, capsys):
    cap, audio, model, dance = (tmp_path / d for d in ("capture", "audio", "model", "dance"))
    wav = str(recording / "audio.wav")
    assert main(["capture", str(recording), "--out", str(cap), "--quiet"]) == 0
    n_frames = json.loads((recording / "take.json").read_text())["n_frames"]
    assert np.load(cap / "angles.npy").shape == (n_frames, 22)
    assert main(["train", "--take", str(recording), "--capture", str(cap), "--out", str(model),
                 "--max-states", "5", "--quiet"]) == 0
    assert "salsa" in json.loads((model / "model.json").read_text())["figures"]
    assert main(["analyze-audio", wav, "--out", str(audio), "--model", str(model / "genre")]) == 0
    assert (audio / "beats.csv").read_text().startswith("time_s")
    assert (audio / "genre.csv").read_text().startswith("start_s,end_s,genre")
    assert main(["synthesize", wav, "--model", str(model), "--out", str(dance), "--no-video",
                 "--quiet"]) == 0
    assert np.load(dance / "motion.npy").shape[1] == 22
    capsys.readouterr()
    assert main(["score", "capture", str(recording), str(cap)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "truth: missing" in err and "simulated" in err
