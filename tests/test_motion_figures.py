import json

import numpy as np
import pytest
from motion_fixtures import default_body, make_take

from dancebench.body import Body
from dancebench.errors import InputError, ModelError, NotFittedError
from dancebench.motion.features import group_features, heading, torso_absolute, torso_features
from dancebench.motion.figures import fit_figures, load_figures, save_figures
from dancebench.motion.hmm import GroupHMM
from dancebench.motion.repetitions import merge_repetitions, repetitions
from dancebench.motion.timing import figure_timing
from synth_data.bodies import default_body_spec

#: Planted state means are recovered to this many noise standard deviations.
MEAN_TOL_SIGMA = 0.5
#: State middles land within this share of a key interval of the key poses.
KEY_TOL_BEATS = 0.3


@pytest.fixture(scope="module")
def body():
    return default_body()


@pytest.fixture(scope="module")
def take(body):
    return make_take(body, n_reps=4)


def test_torso_features_do_not_depend_on_where_the_dancer_stands(body):
    rng = np.random.default_rng(0)
    torso = np.column_stack([rng.normal(0, 0.05, (40, 2)), 0.95 + rng.normal(0, 0.01, 40),
                             rng.normal(0, 0.2, (40, 3))])
    moved = torso_absolute(torso_features(torso), (1.5, -0.7, 2.0))
    assert np.allclose(torso_features(moved), torso_features(torso), atol=1e-9)
    assert np.isclose(heading(moved[0, 3:]), 2.0, atol=1e-9)
    assert np.allclose(moved[0, :2], (1.5, -0.7), atol=1e-12)
    first = torso_features(torso)[0]
    assert np.allclose(first[:2], 0.0) and abs(heading(first[3:])) < 1e-9
    # inverse: features of a repetition replayed from its own origin give it back
    origin = (*torso[0, :2], float(heading(torso[0, 3:])))
    assert np.allclose(torso_absolute(torso_features(torso), origin), torso, atol=1e-9)


def test_planted_left_to_right_states_are_recovered():
    rng = np.random.default_rng(1)
    means = np.array([[0.0, 0.0], [1.0, -1.0], [0.0, 2.0]])
    sigma = 0.05
    seqs = []
    for _ in range(6):
        lengths = rng.integers(8, 14, 3)
        seqs.append(np.vstack([m + rng.normal(0, sigma, (n, 2))
                               for m, n in zip(means, lengths, strict=True)]))
    hmm = GroupHMM(3).fit(seqs)
    assert np.all(np.abs(hmm.means_ - means) < MEAN_TOL_SIGMA * sigma)
    assert np.allclose(np.tril(hmm.transmat_, -1), 0.0)  # left to right
    assert np.allclose(np.triu(hmm.transmat_, 2), 0.0)  # one step at a time
    assert hmm.startprob_[0] == 1.0
    assert np.allclose(np.diff(hmm.phases_), 1 / 3, atol=0.08)
    assert np.array_equal(hmm.decode(seqs[0])[[0, -1]], [0, 2])


def test_fit_is_deterministic(take, body):
    angles, segments, _ = take
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    seqs = [group_features(s, body, "upper") for s in reps["belly_hips"][1]]
    a, b = GroupHMM(5).fit(seqs), GroupHMM(5).fit(seqs)
    assert np.array_equal(a.means_, b.means_) and np.array_equal(a.covars_, b.covars_)


def _model(take, body, tmp_path):
    angles, segments, beats = take
    reps = merge_repetitions([(repetitions(angles, segments), "t")])
    states = {(f, g): 4 for f in reps for g in ("torso", "upper", "lower")}
    figs = fit_figures(reps, body, states, figure_timing(beats, segments, 30.0))
    save_figures(figs, body, tmp_path)
    return figs


def test_save_load_round_trip(take, body, tmp_path):
    figs = _model(take, body, tmp_path)
    loaded, layout = load_figures(tmp_path, body=body)
    assert [f.name for f in loaded] == ["salsa_basic", "belly_hips"]
    assert loaded[0].beats == 8 and loaded[1].beats == 3
    assert len(layout) == 22
    for a, b in zip(figs, loaded, strict=True):
        for g in ("torso", "upper", "lower"):
            assert np.array_equal(a.groups[g].means_, b.groups[g].means_)
            assert np.array_equal(a.groups[g].phases_, b.groups[g].phases_)
    np.load(tmp_path / "figures.npz", allow_pickle=False)  # plain arrays only


def test_tampered_model_is_refused(take, body, tmp_path):
    _model(take, body, tmp_path)
    data = bytearray((tmp_path / "figures.npz").read_bytes())
    data[-100] ^= 1
    (tmp_path / "figures.npz").write_bytes(bytes(data))
    with pytest.raises(ModelError, match="figures.npz: missing or its sha256 differs"):
        load_figures(tmp_path)


def test_model_of_another_body_layout_is_refused(take, body, tmp_path):
    _model(take, body, tmp_path)
    spec = default_body_spec()
    spec["dofs"][6]["group"], spec["dofs"][14]["group"] = "lower", "upper"
    with pytest.raises(ModelError, match="differs from other.json; retrain"):
        load_figures(tmp_path, body=Body(spec, source="other.json"))
    doc = json.loads((tmp_path / "figures.json").read_text())
    doc["schema"] = 99
    (tmp_path / "figures.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="schema 99, expected 3"):
        load_figures(tmp_path)
    with pytest.raises(ModelError, match="not found; is .* a model"):
        load_figures(tmp_path / "nowhere")


def test_bad_segments_are_named(take):
    angles = take[0]
    with pytest.raises(InputError, match="seg.csv: segment 'a' \\[10, 5000\\) is outside"):
        repetitions(angles, [("a", "salsa", 10, 5000)], source="seg.csv")
    with pytest.raises(InputError, match="starting at frame 15 overlaps the previous one"):
        repetitions(angles, [("a", "salsa", 0, 20), ("a", "salsa", 15, 40)], source="seg.csv")
    with pytest.raises(InputError, match="labelled both 'salsa' and 'belly'"):
        repetitions(angles, [("a", "salsa", 0, 20), ("a", "belly", 20, 40)])
    one = repetitions(angles, [("a", "salsa", 0, 20)], source="seg.csv")
    with pytest.raises(InputError, match="seg.csv: figure 'a' has 1 repetition; an HMM needs"):
        merge_repetitions([(one, "seg.csv")])


def test_group_hmm_errors():
    with pytest.raises(NotFittedError, match="not fitted"):
        GroupHMM(3).decode(np.zeros((5, 2)))
    with pytest.raises(InputError, match="repetitions of \\[2\\] frames are shorter than 3"):
        GroupHMM(3).fit([np.zeros((2, 2)), np.zeros((5, 2))])
    with pytest.raises(InputError, match="at least 2"):
        GroupHMM(1).fit([np.zeros((5, 2))])


def test_states_hold_the_key_poses_of_a_dancer_who_holds_them(body):
    """Repetitions start mid-hold; the clock offset puts each state's middle on a key pose."""
    from synth_data.scenarios import get, get_preset

    preset = get_preset("smoke").replace(duration_s=12.0)
    perf = get("belly-train").factory(preset, np.random.default_rng(0))
    noisy = perf.angles + np.random.default_rng(1).normal(0.0, 0.01, perf.angles.shape)
    reps = merge_repetitions([(repetitions(noisy, perf.segments), "belly")])
    (truth,) = perf.keyposes.values()
    counts = {(name, g): truth[g] for name in reps for g in ("torso", "upper", "lower")}
    timing = {name: type("T", (), {"beats": truth["beats"], "bpm": 134.0})() for name in reps}
    (fig,) = fit_figures(reps, body, counts, timing)
    for group in ("torso", "upper", "lower"):
        hmm, k = fig.groups[group], truth[group]
        assert abs(abs(hmm.offset_) - 0.5 / k) < 0.05  # mid-move, half a key interval off
        centres = fig.beats * (hmm.offset_ + (hmm.phases_[:-1] + hmm.phases_[1:]) / 2)
        spacing = fig.beats / k  # key poses at 0, spacing, 2 * spacing, ...
        off_key = np.abs((centres / spacing + 0.5) % 1 - 0.5) * spacing
        assert np.max(off_key) < KEY_TOL_BEATS * spacing
