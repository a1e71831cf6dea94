"""Fuzz the readers of every file a user hands in (issue 18, requirement 8).

Property: whatever a file holds, its reader either loads it or raises the package's
:class:`~dancebench.errors.InputError` naming the file -- never another exception, never
a hang. Inputs are random bytes and text, and valid files with random parts replaced by
random JSON/TOML values or removed (hypothesis). Named pipes, devices and oversized files
are refused before they are opened (requirement 4).
"""

import copy
import hashlib
import json
import os
import shutil
import signal
import tomllib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import dancebench
from dancebench.audio.genre import N_FEATURES, GenreClassifier
from dancebench.bench import baseline as bench_baseline
from dancebench.bench import gate
from dancebench.bench.config import load_bench_config
from dancebench.body import GROUPS, Body
from dancebench.capture.cameras import CameraGroup
from dancebench.capture.config import load_config
from dancebench.errors import InputError
from dancebench.files import check_input_file, read_json
from dancebench.io import check_take, load_take
from dancebench.motion.figures import FigureModel, load_figures, save_figures
from dancebench.motion.hmm import GroupHMM
from synth_data.bodies import default_body_spec
from synth_data.scenarios import generate

#: Examples per property: enough to reach nested fields, few enough for a fast suite.
EXAMPLES = 60
#: Seconds a reader may take on one input before it counts as a hang.
HANG_S = 20
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
CONFIGS = Path(dancebench.__file__).parent / "configs"

scalars = (st.none() | st.booleans() | st.integers(-2**70, 2**70)
           | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8))
json_values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=6), inner, max_size=4),
                           max_leaves=12)
toml_values = st.recursive(scalars.filter(lambda v: v is not None),
                           lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=6), inner, max_size=4),
                           max_leaves=12)


@st.composite
def mutated(draw, doc, values):
    """``doc`` with one to three random parts replaced by ``values`` or removed."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        parent, key, node = None, None, doc
        while isinstance(node, dict | list) and node and draw(st.integers(0, 3)) > 0:
            keys = list(node) if isinstance(node, dict) else list(range(len(node)))
            parent, key = node, draw(st.sampled_from(keys))
            node = node[key]
        if parent is None:
            if isinstance(doc, dict):
                doc[draw(st.text(max_size=6))] = draw(values)
            continue
        if draw(st.booleans()) and isinstance(parent, dict):
            del parent[key]
        else:
            parent[key] = draw(values)
    return doc


@contextmanager
def no_hang(seconds=HANG_S):
    """Fail (instead of blocking the suite) when the body runs longer than ``seconds``."""
    def hang(signum, frame):
        raise AssertionError(f"reader still running after {seconds} s (a hang?)")

    old = signal.signal(signal.SIGALRM, hang)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def loads_or_refuses(read, path, named=None):
    """Call ``read(path)``: it loads, or raises InputError naming ``named`` (the file)."""
    named = str(named or path)
    with no_hang():
        try:
            read(path)
        except InputError as err:
            assert named in str(err), f"error does not name {named}: {err}"
            return err
    return None


def _write_json(path, doc):
    path.write_text(json.dumps(doc))


def _write_toml(path, doc):
    try:
        path.write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError):  # not representable in TOML: write it as JSON instead
        path.write_text(json.dumps(doc, default=str))


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def take(tmp_path_factory):
    return generate("random", preset="smoke", seed=4, out=tmp_path_factory.mktemp("fz") / "t",
                    workers=1, progress=False, duration_s=0.2, width=64, height=48,
                    n_cameras=2)


@pytest.fixture(scope="module")
def work(take, tmp_path_factory):
    """A copy of the take whose files the tests overwrite, one file per property."""
    return shutil.copytree(take, tmp_path_factory.mktemp("fz") / "work")


def _figure_model(body, rng):
    groups = {}
    for g in GROUPS:
        d = 6 if g == "torso" else len(body.group_indices(g))
        hmm = GroupHMM(2)
        hmm._set_fitted(np.array([1.0, 0.0]), np.array([[0.9, 0.1], [0.0, 1.0]]),
                        rng.normal(size=(2, d)), np.stack([np.eye(d)] * 2))
        hmm.phases_, hmm.offset_, hmm.hold_share_ = np.array([0.0, 0.5, 1.0]), 0.0, 0.5
        groups[g] = hmm
    return FigureModel("basic", "salsa", groups, 8, 185.0, np.zeros(6), 3)


@pytest.fixture(scope="module")
def figures_model(tmp_path_factory):
    body = Body(default_body_spec())
    folder = tmp_path_factory.mktemp("fz") / "figures"
    save_figures([_figure_model(body, np.random.default_rng(0))], body, folder)
    return folder


# ---------------------------------------------------------------------- take.json
def test_the_fixtures_load(take, figures_model, genre_model):
    assert load_take(take, verify=True).n_frames == 6
    assert len(load_figures(figures_model)[0]) == 1
    assert GenreClassifier.load(genre_model).genres_ == ["belly", "salsa"]


@FUZZ
@given(data=st.data())
def test_fuzz_take_json(work, take, data):
    doc = json.loads((take / "take.json").read_text())
    target = work / "take.json"
    if data.draw(st.booleans()):
        target.write_bytes(data.draw(st.binary(max_size=200)))
    else:
        _write_json(target, data.draw(mutated(doc, json_values)))
    err = loads_or_refuses(lambda p: load_take(p, verify=True), work, named=work)
    if err is None:  # it loads only if what it says still holds
        assert load_take(work).n_frames == doc["n_frames"]
    # the checker never raises, and finds a problem exactly when the reader refuses
    with no_hang():
        problems = [c.message for c in check_take(work) if c.status == "problem"]
    assert (err is None) == (not problems) and (err is None or str(err) in problems)


@FUZZ
@given(text=st.text(max_size=120) | st.binary(max_size=120).map(lambda b: b.decode("latin-1")),
       header=st.booleans())
def test_fuzz_segments_csv(work, take, text, header):
    shutil.copy(take / "take.json", work / "take.json")
    (work / "segments.csv").write_bytes(
        (("figure,genre,start_frame,end_frame\n" if header else "") + text).encode(
            "utf-8", errors="surrogatepass"))
    err = loads_or_refuses(load_take, work, named=work / "segments.csv")
    if err is None:
        assert all(0 <= a < b <= 6 for _, _, a, b in load_take(work).segments)


# ---------------------------------------------------------------------- body.json
@FUZZ
@given(data=st.data())
def test_fuzz_body_json(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("body") / "body.json"
    if data.draw(st.integers(0, 4)) == 0:
        path.write_bytes(data.draw(st.binary(max_size=200)))
    else:
        _write_json(path, data.draw(mutated(default_body_spec(), json_values)))
    loads_or_refuses(Body.load, path)


# ---------------------------------------------------------------------- cameras.toml
@FUZZ
@given(data=st.data())
def test_fuzz_cameras_toml(take, tmp_path_factory, data):
    path = tmp_path_factory.mktemp("cams") / "cameras.toml"
    if data.draw(st.integers(0, 4)) == 0:
        path.write_text(data.draw(st.text(max_size=200)))
    else:
        doc = tomllib.loads((take / "cameras.toml").read_text())
        _write_toml(path, data.draw(mutated(doc, toml_values)))
    loads_or_refuses(CameraGroup.load, path)


# ---------------------------------------------------------------------- configs
def _all_tables_config():
    doc = {}
    for p in sorted(CONFIGS.glob("bench-*.toml")):
        for key, value in tomllib.loads(p.read_text()).items():
            doc.setdefault(key, {}) if isinstance(value, dict) else None
            if isinstance(value, dict):
                doc[key].update(value)
            else:
                doc[key] = value
    return doc


@FUZZ
@given(data=st.data())
def test_fuzz_bench_config(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("cfg") / "bench.toml"
    if data.draw(st.integers(0, 4)) == 0:
        path.write_text(data.draw(st.text(max_size=200)))
    else:
        _write_toml(path, data.draw(mutated(_all_tables_config(), toml_values)))
    loads_or_refuses(load_bench_config, path)


@FUZZ
@given(data=st.data())
def test_fuzz_capture_config(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("cfg") / "capture.toml"
    doc = tomllib.loads((CONFIGS / "capture-default.toml").read_text())
    if data.draw(st.integers(0, 4)) == 0:
        path.write_text(data.draw(st.text(max_size=200)))
    else:
        _write_toml(path, data.draw(mutated(doc, toml_values)))
    loads_or_refuses(load_config, path)


@pytest.mark.parametrize("table, key, value, message", [
    ("audio", "n_states", "six", "n_states = 'six', expected an integer >= 1"),
    ("world", "n_cameras", 4.5, "n_cameras = 4.5, expected an integer >= 1 and <= 12"),
    ("motion", "saturation_fraction", 7, "saturation_fraction = 7, expected 0 < x < 1"),
    ("audio", "window_s", 0, r"window_s = 0, expected a finite number > 0 \(s\)"),
    ("audio", "n_states", -1, "n_states = -1, expected an integer >= 1"),
    ("world", "noise_sigma", float("inf"), "noise_sigma = inf, expected a finite number"),
])
def test_bench_config_values_are_checked_when_read(tmp_path, table, key, value, message):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps({table: {key: value}}))
    with pytest.raises(InputError, match=f"bad.toml \\[{table}\\]: {message}"):
        load_bench_config(path)


# ---------------------------------------------------------------------- models
@pytest.fixture(scope="module")
def genre_model(tmp_path_factory):
    """A stored genre classifier with planted (not fitted) parameters: fitting is slow."""
    model = GenreClassifier(n_states=2, transpose_semitones=[])
    model.genres_, model.models_, model.occupancy_ = ["belly", "salsa"], {}, {}
    model.margin_scale_ = {"belly": 1.0, "salsa": 1.0}
    model.occupancy_copies_ = {g: (np.zeros(2), np.ones(2)) for g in model.genres_}
    model.mean_, model.scale_ = np.zeros(N_FEATURES), np.ones(N_FEATURES)
    for index, genre in enumerate(model.genres_):
        hmm = model._new_model(index)
        hmm.n_features, hmm.startprob_ = N_FEATURES, np.array([1.0, 0.0])
        hmm.transmat_ = np.array([[0.5, 0.5], [0.0, 1.0]])
        hmm.means_, hmm.covars_ = np.zeros((2, N_FEATURES)), np.ones((2, N_FEATURES))
        model.models_[genre], model.occupancy_[genre] = hmm, (hmm, np.zeros(2), np.ones(2))
    folder = tmp_path_factory.mktemp("fz") / "genre"
    model.save(folder)
    return folder


def _damage_npz(data, npz):
    """Cut ``npz`` at a random byte and append random bytes; returns the new sha256."""
    blob = npz.read_bytes()
    blob = blob[:data.draw(st.integers(0, len(blob)))] + data.draw(st.binary(max_size=64))
    npz.write_bytes(blob)
    return hashlib.sha256(blob).hexdigest()


NO_SHRINK = settings(FUZZ, phases=[Phase.explicit, Phase.reuse, Phase.generate])


@NO_SHRINK
@given(data=st.data())
def test_fuzz_figures_model(figures_model, tmp_path_factory, data):
    folder = shutil.copytree(figures_model, tmp_path_factory.mktemp("model") / "m")
    meta = folder / "figures.json"
    if data.draw(st.booleans()):
        _write_json(meta, data.draw(mutated(json.loads(meta.read_text()), json_values)))
    else:  # damaged arrays, with the hash made to match so that they are read
        doc = json.loads(meta.read_text())
        doc["arrays"]["sha256"] = _damage_npz(data, folder / "figures.npz")
        _write_json(meta, doc)
    loads_or_refuses(load_figures, folder)


@NO_SHRINK
@given(data=st.data())
def test_fuzz_genre_model(genre_model, tmp_path_factory, data):
    folder = shutil.copytree(genre_model, tmp_path_factory.mktemp("model") / "g")
    meta = folder / "genre.json"
    if data.draw(st.booleans()):
        _write_json(meta, data.draw(mutated(json.loads(meta.read_text()), json_values)))
    else:
        _damage_npz(data, folder / "genre.npz")
    loads_or_refuses(GenreClassifier.load, folder)


# ---------------------------------------------------------------------- metrics, baseline
RUN = {"schema": 2, "preset": "smoke", "card": "family", "config": "reference",
       "seeds": [10000, 10001],
       "metrics": {"tracking.salsa-test.apf.mpjpe_mm": 4.0, "beats.mixed.ours.f_measure": 0.9},
       "worlds": {"10000": {"tracking.salsa-test.apf.mpjpe_mm": 3.0,
                            "beats.mixed.ours.f_measure": 0.95},
                  "10001": {"tracking.salsa-test.apf.mpjpe_mm": 5.0,
                            "beats.mixed.ours.f_measure": 0.85}},
       "paper": {"tracking.salsa-test.apf.mpjpe_mm": 4.5}}
BASELINE = {"schema": 2, "preset": "smoke", "card": "family", "config": "reference",
            "seeds": [10000, 10001], "made_from": "m.json", "k": 3, "rules": [],
            "gates": {"tracking.salsa-test.apf.mpjpe_mm": {
                "direction": "lower", "n": 2, "mean": 4.0, "worst": 5.0, "spread": 1.4,
                "margin": 0.2, "mean_threshold": 7.0, "worst_threshold": 5.5,
                "worlds": ["10000", "10001"]}}}


def test_the_gate_fixtures_load(tmp_path):
    _write_json(tmp_path / "m.json", RUN)
    _write_json(tmp_path / "b.json", BASELINE)
    assert gate.load_run(tmp_path / "m.json")["seeds"] == [10000, 10001]
    assert bench_baseline.load_baseline(tmp_path / "b.json")["gates"]


@FUZZ
@given(data=st.data(), which=st.sampled_from(["run", "baseline"]))
def test_fuzz_metrics_and_baseline(tmp_path_factory, data, which):
    path = tmp_path_factory.mktemp("gate") / f"{which}.json"
    doc, read = (RUN, gate.load_run) if which == "run" else (BASELINE, bench_baseline.load_baseline)
    if data.draw(st.integers(0, 4)) == 0:
        path.write_bytes(data.draw(st.binary(max_size=200)))
    else:
        _write_json(path, data.draw(mutated(doc, json_values)))
    loads_or_refuses(read, path)


# ---------------------------------------------------------------------- not regular files
READERS = {"take.json": lambda p: load_take(p.parent, allow_outside=True),
           "body.json": Body.load,
           "cameras.toml": CameraGroup.load,
           "bench.toml": load_bench_config,
           "capture.toml": load_config,
           "metrics.json": gate.load_run,
           "baseline.json": bench_baseline.load_baseline}


@pytest.mark.parametrize("name", sorted(READERS))
@pytest.mark.parametrize("kind", ["fifo", "device", "directory"])
def test_only_regular_files_are_opened(tmp_path, name, kind):
    path = tmp_path / name
    if kind == "fifo":
        os.mkfifo(path)  # opening it for reading would block until a writer comes
    elif kind == "device":
        path.symlink_to("/dev/zero")  # reading it would never end
    else:
        path.mkdir()
    err = loads_or_refuses(READERS[name], path, named=path)
    assert err is not None and "expected the" in str(err) and "regular file" in str(err)


def test_an_oversized_file_is_refused_before_reading(tmp_path):
    path = tmp_path / "body.json"
    with open(path, "wb") as f:
        f.truncate(65 * 2**20)  # sparse: large on paper, nothing on disk
    with pytest.raises(InputError, match=r"body.json: 68157440 bytes, more than the 67108864"):
        Body.load(path)
    with pytest.raises(InputError, match="more than the 10 a test file may have"):
        check_input_file(path, "test file", max_bytes=10)
    (tmp_path / "take.json").write_text(" " * (2**20 + 1))
    with pytest.raises(InputError, match="take.json: 1048577 bytes, more than"):
        load_take(tmp_path)


def test_deep_nesting_and_huge_integers_are_input_errors(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("[" * 100000)
    with pytest.raises(InputError, match="nested too deeply"):
        read_json(path)
    path.write_text("1" * 5000)
    with pytest.raises(InputError, match="not valid JSON"):
        read_json(path)
