"""Genre classifier: features, planted answers on the world's music, rejection, storage."""

import json

import numpy as np
import pytest

from dancebench.audio.genre import (
    FORMAT_VERSION,
    MIN_MARGIN,
    UNKNOWN,
    GenreClassifier,
    _background_loglik,
    _log_emissions,
    _rival,
    _transposed,
    _window_loglik,
    _window_occupancy,
    features,
)
from dancebench.errors import InputError, ModelError, NotFittedError, OutputError
from synth_data import music
from synth_data.tempo import tempo_curve

SR = 16000
#: Held-out tracks of a trained genre: at least this share of windows right.
MIN_ACCURACY = 0.9
#: Music of neither genre: at least this share of windows rejected.
MIN_REJECTED = 0.5
#: Vectorised forward pass against hmmlearn's score (nats per frame).
LOGLIK_TOL = 1e-6
#: Closed-form densities and occupancies against a direct computation.
EXACT_TOL = 1e-9


def _track(genre, seed, duration_s=8.0):
    bpm = music.GENRES[genre]["bpm"]
    return music.render(genre, tempo_curve("constant", bpm, duration_s),
                        duration_s=duration_s, rng=seed)[0]


@pytest.fixture(scope="module")
def classifier():
    tracks = [_track(g, s) for g in ("salsa", "belly") for s in (0, 1)]
    labels = [g for g in ("salsa", "belly") for _ in (0, 1)]
    return GenreClassifier(n_iter=8).fit(tracks, labels)


def test_features_are_39_per_10_ms():
    feats = features(_track("salsa", 0, 2.0))
    assert feats.shape == (201, 39)
    assert np.all(np.isfinite(feats))
    resampled = features(np.zeros(22050, dtype=np.float32) + 1e-3, sr=22050)
    assert resampled.shape == (101, 39)
    with pytest.raises(InputError, match="shorter than one 25 ms MFCC window"):
        features(np.zeros(100))


@pytest.mark.parametrize("genre", ["salsa", "belly"])
def test_held_out_seeds_are_classified(classifier, genre):
    windows = classifier.predict_windows(_track(genre, 7), SR)
    labels = [w[2] for w in windows]
    assert np.mean([g == genre for g in labels]) >= MIN_ACCURACY
    start, end, _, logliks = windows[0]
    assert start == 0.0 and end == pytest.approx(3.0) and set(logliks) == {"salsa", "belly"}


def _with_settings(classifier, **settings):
    other = GenreClassifier(n_iter=8, **settings)
    other.__dict__.update({k: v for k, v in classifier.__dict__.items() if k.endswith("_")})
    return other


def _rejected(classifier, clip):
    return np.mean([w[2] == UNKNOWN for w in classifier.predict_windows(clip, SR)])


@pytest.mark.parametrize("genre", ["rock", "waltz"])
def test_neither_genre_is_mostly_unknown(classifier, genre):
    assert _rejected(classifier, _track(genre, 7)) >= MIN_REJECTED
    off = _with_settings(classifier, reject_llr=-np.inf, reject_share=0.0,
                         reject_occupancy=np.inf)
    assert _rejected(off, _track(genre, 7)) == 0.0


@pytest.mark.parametrize(("genre", "settings"), [
    ("rock", {"reject_occupancy": np.inf}),  # drums and plucks: fits both genres alike
    ("waltz", {"reject_llr": -np.inf}),      # plucks only: salsa's states, not all of them
])
def test_each_statistic_catches_its_own_music(classifier, genre, settings):
    one_test = _with_settings(classifier, **settings)
    assert _rejected(one_test, _track(genre, 7)) >= MIN_REJECTED
    assert _rejected(one_test, _track("salsa", 7)) == 0.0


def test_margin_share_is_the_margin_over_the_typical_training_margin(classifier):
    stats = [classifier.rejection_statistics(_track("salsa", s)) for s in (0, 1)]
    own = np.concatenate([np.asarray(st["margin"])[np.asarray(st["genre"]) == "salsa"]
                          for st in stats])
    scale = classifier.margin_scale_["salsa"]
    assert scale == pytest.approx(max(np.median(own), MIN_MARGIN), rel=1e-9)
    salsa = np.asarray(stats[0]["genre"]) == "salsa"
    assert salsa.any()
    assert np.allclose(np.asarray(stats[0]["margin_share"])[salsa],
                       np.asarray(stats[0]["margin"])[salsa] / scale, rtol=1e-12)
    # a share above every window's rejects everything, whatever the other statistics say
    strict = _with_settings(classifier, reject_llr=-np.inf, reject_occupancy=np.inf,
                            reject_share=float(np.max(stats[0]["margin_share"])) + 1.0)
    assert _rejected(strict, _track("salsa", 0)) == 1.0


def test_rival_is_the_best_other_genre_or_the_background():
    scores = np.array([[1.0, 5.0, 3.0, -9.0], [7.0, 2.0, 4.0, -9.0]])
    assert np.array_equal(_rival(scores, np.array([1, 0])), [3.0, 4.0])
    halves = np.stack([scores, scores + 1.0], axis=1)
    assert np.array_equal(_rival(halves, np.array([1, 0])), [[3.0, 4.0], [4.0, 5.0]])
    assert np.array_equal(_rival(np.array([[1.0, -9.0]]), np.array([0])), [-9.0])


def test_background_and_occupancy_known_answers(classifier):
    feats = np.zeros((2, 39))
    feats[1, 0] = 2.0
    expected = -0.5 * 39 * np.log(2 * np.pi) - np.array([0.0, 2.0])
    assert np.allclose(_background_loglik(feats), expected, atol=EXACT_TOL)
    model = classifier.models_["salsa"]
    clip = (features(_track("salsa", 3, 2.0)) - classifier.mean_) / classifier.scale_
    log_b = _log_emissions(model, clip)
    post = np.exp(log_b - log_b.max(axis=1, keepdims=True))
    post /= post.sum(axis=1, keepdims=True)
    occupancy = _window_occupancy(model, clip, np.array([0, 40]), [(0, 100), (10, 60)])
    assert occupancy.shape == (2, 2, model.n_components)
    assert np.allclose(occupancy.sum(axis=2), 1.0, atol=EXACT_TOL)
    assert np.allclose(occupancy[1, 1], post[50:100].mean(axis=0), atol=EXACT_TOL)
    reference, mean, scale = classifier.occupancy_["salsa"]
    assert reference is not model
    assert mean.shape == scale.shape == (reference.n_components,) and np.all(scale > 0)
    assert mean.sum() == pytest.approx(1.0, abs=EXACT_TOL)


def test_transposition_scales_pitch_and_tempo():
    t = np.arange(SR) / SR
    up = _transposed(np.sin(2 * np.pi * 440.0 * t), SR, 12.0)
    assert len(up) == SR // 2
    spectrum = np.abs(np.fft.rfft(up * np.hanning(len(up))))
    assert np.argmax(spectrum) * SR / len(up) == pytest.approx(880.0, abs=2.0)


def test_held_out_music_in_another_key_is_recognised(classifier):
    # belly music 3 semitones below its training clips: the models of the clips alone
    # reject it (its melody and drone sit where no training clip had them); models that
    # also learnt from the clips 2 semitones up and down recognise it
    lower = _transposed(_track("belly", 7), SR, -3.0)
    windows = classifier.predict_windows(lower, SR)
    assert np.mean([w[2] == "belly" for w in windows]) >= MIN_ACCURACY
    tracks = [_track(g, s) for g in ("salsa", "belly") for s in (0, 1)]
    alone = GenreClassifier(n_iter=8, transpose_semitones=()).fit(
        tracks, ["salsa", "salsa", "belly", "belly"])
    assert np.mean([w[2] == "belly" for w in alone.predict_windows(lower, SR)]) < 0.5
    # the occupancy test keeps the models of the clips alone
    for g in ("salsa", "belly"):
        assert alone.occupancy_[g][0] is alone.models_[g]
        assert np.array_equal(classifier.occupancy_[g][0].means_, alone.models_[g].means_)


def test_occupancy_profile_of_the_copies_covers_other_keys(classifier):
    # belly music 3 semitones below its training clips visits the occupancy model's
    # states in other proportions than the clips do, less so than the clips and their
    # copies 2 semitones up and down do
    stats = classifier.rejection_statistics(_transposed(_track("belly", 7), SR, -3.0), SR)
    belly = np.asarray(stats["genre"]) == "belly"
    assert belly.mean() >= MIN_ACCURACY
    z, z_copies = (np.asarray(stats[k])[belly] for k in ("occupancy_z", "occupancy_copies_z"))
    assert np.median(z_copies) < np.median(z)
    for g in ("salsa", "belly"):
        model, mean, scale = classifier.occupancy_[g]
        copies_mean, copies_scale = classifier.occupancy_copies_[g]
        assert copies_mean.shape == copies_scale.shape == mean.shape
        assert copies_mean.sum() == pytest.approx(1.0, abs=EXACT_TOL)
        assert not np.allclose(copies_scale, scale)


def test_occupancy_rejects_only_off_both_profiles(classifier):
    clip = _track("waltz", 7)
    stats = classifier.rejection_statistics(clip, SR)
    z, z_copies = np.asarray(stats["occupancy_z"]), np.asarray(stats["occupancy_copies_z"])
    for a, b in ((np.median(z), np.median(z_copies)), (0.0, np.inf), (0.0, 0.0)):
        only = _with_settings(classifier, reject_llr=-np.inf, reject_share=0.0,
                              reject_occupancy=float(a), reject_occupancy_copies=float(b))
        labels = np.array([w[2] for w in only.predict_windows(clip, SR)])
        assert np.array_equal(labels == UNKNOWN, (z > a) & (z_copies > b))
    # without copies the two profiles are one
    tracks = [_track(g, s, 4.0) for g in ("salsa", "belly") for s in (0, 1)]
    alone = GenreClassifier(n_iter=3, transpose_semitones=()).fit(
        tracks, ["salsa", "salsa", "belly", "belly"])
    stats = alone.rejection_statistics(_track("belly", 7, 4.0), SR)
    assert np.array_equal(stats["occupancy_z"], stats["occupancy_copies_z"])


def test_window_loglik_equals_hmmlearn(classifier):
    feats = (features(_track("belly", 3, 4.0)) - classifier.mean_) / classifier.scale_
    model = classifier.models_["belly"]
    fast = _window_loglik(model, feats, np.array([0, 50]), 300)
    assert fast[0] == pytest.approx(model.score(feats[:300]) / 300, abs=LOGLIK_TOL)
    assert fast[1] == pytest.approx(model.score(feats[50:350]) / 300, abs=LOGLIK_TOL)


def test_smoothing_and_short_clip(classifier):
    clip = _track("salsa", 5, 6.0)
    smooth = GenreClassifier(smoothing=3)
    smooth.__dict__.update({k: v for k, v in classifier.__dict__.items() if k.endswith("_")})
    raw = classifier.score_windows(clip)[1]
    averaged = smooth.score_windows(clip)[1]
    assert averaged.shape == raw.shape
    assert averaged[3] == pytest.approx(raw[2:5].mean(axis=0))
    one = classifier.predict_windows(_track("salsa", 5, 1.0), SR)
    assert len(one) == 1 and one[0][1] == pytest.approx(1.0)


def test_save_load_round_trip(classifier, tmp_path):
    classifier.save(tmp_path / "genre")
    with pytest.raises(OutputError, match="not empty; pass --force"):
        classifier.save(tmp_path / "genre")
    classifier.save(tmp_path / "genre", force=True)  # replacing works
    loaded = GenreClassifier.load(tmp_path / "genre")
    clip = _track("belly", 9, 4.0)
    assert loaded.predict_windows(clip, SR) == classifier.predict_windows(clip, SR)
    assert sorted(p.name for p in (tmp_path / "genre").iterdir()) == [
        ".dancebench", "genre.json", "genre.npz"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_fit_is_deterministic():
    tracks = [_track("salsa", 0, 4.0), _track("belly", 0, 4.0)]
    a = GenreClassifier(n_states=3, n_iter=3, seed=5).fit(tracks, ["salsa", "belly"])
    b = GenreClassifier(n_states=3, n_iter=3, seed=5).fit(tracks, ["salsa", "belly"])
    assert np.array_equal(a.models_["salsa"].means_, b.models_["salsa"].means_)


def test_bad_use_raises(classifier, tmp_path):
    with pytest.raises(NotFittedError, match="not fitted"):
        GenreClassifier().predict_windows(np.zeros(SR))
    with pytest.raises(InputError, match="one genre label per track"):
        GenreClassifier().fit([np.zeros(SR)], ["a", "b"])
    with pytest.raises(InputError, match="reserved name"):
        GenreClassifier().fit([np.zeros(SR)], ["unknown"])
    with pytest.raises(InputError, match="too few"):
        GenreClassifier(n_states=50).fit([_track("salsa", 0, 0.5)], ["salsa"])
    with pytest.raises(InputError, match="window_s and hop_s"):
        GenreClassifier(hop_s=0).fit([np.zeros(SR)], ["a"])
    with pytest.raises(InputError, match="reject_smoothing >= 1"):
        GenreClassifier(reject_smoothing=0).fit([np.zeros(SR)], ["a"])
    with pytest.raises(InputError, match="transpose_semitones must be"):
        GenreClassifier(transpose_semitones=(0.0, 2.0)).fit([np.zeros(SR)], ["a"])
    with pytest.raises(ModelError, match="genre.json.*not found"):
        GenreClassifier.load(tmp_path / "missing")
    classifier.save(tmp_path / "m")
    meta = json.loads((tmp_path / "m" / "genre.json").read_text())
    meta["format_version"] = 99
    (tmp_path / "m" / "genre.json").write_text(json.dumps(meta))
    with pytest.raises(ModelError, match="format version 99"):
        GenreClassifier.load(tmp_path / "m")
    meta["format_version"] = FORMAT_VERSION
    meta["genres"] = ["salsa", "tango"]
    (tmp_path / "m" / "genre.json").write_text(json.dumps(meta))
    with pytest.raises(ModelError, match="incomplete or inconsistent"):
        GenreClassifier.load(tmp_path / "m")
    classifier.save(tmp_path / "m", force=True)
    with np.load(tmp_path / "m" / "genre.npz") as data:
        arrays = {k: data[k] for k in data.files}
    for name in ("occupancy_scale", "occupancy_copies_mean"):
        damaged = dict(arrays, **{f"belly.{name}": arrays[f"belly.{name}"][:-1]})
        np.savez(tmp_path / "m" / "genre.npz", **damaged)
        with pytest.raises(ModelError, match="occupancy arrays do not match"):
            GenreClassifier.load(tmp_path / "m")


@pytest.mark.parametrize("damage", ["truncated npz", "garbage npz", "npz is a folder",
                                    "json is a list", "unknown setting", "bad setting type",
                                    "nan mean", "wrong transmat shape"])
def test_damaged_models_raise_model_error_naming_the_file(classifier, tmp_path, damage):
    folder = tmp_path / "m"
    classifier.save(folder)
    meta_path, npz = folder / "genre.json", folder / "genre.npz"
    meta = json.loads(meta_path.read_text())
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    if damage == "truncated npz":
        npz.write_bytes(npz.read_bytes()[:len(npz.read_bytes()) // 2])
    elif damage == "garbage npz":
        npz.write_bytes(b"PK\x03\x04" + b"\x00" * 40)
    elif damage == "npz is a folder":
        npz.unlink()
        npz.mkdir()
    elif damage == "json is a list":
        meta_path.write_text("[1, 2]")
    elif damage in ("unknown setting", "bad setting type"):
        meta["settings"].update({"colour": 1} if damage == "unknown setting"
                                else {"n_states": "six"})
        meta_path.write_text(json.dumps(meta))
    else:
        if damage == "nan mean":
            arrays["mean"][3] = np.nan
        else:
            arrays["salsa.transmat"] = arrays["salsa.transmat"][:, :-1]
        np.savez(npz, **arrays)
    with pytest.raises(ModelError) as caught:
        GenreClassifier.load(folder)
    assert str(folder) in str(caught.value)


def test_windows_straddling_a_change_follow_their_centre(classifier):
    # salsa then belly: every window is labelled by the music at its centre, even the
    # ones whose centre is within half a second of the change
    change = 6.0
    clip = np.concatenate([_track("salsa", 8, change), _track("belly", 9, 6.0)])
    windows = classifier.predict_windows(clip, SR)
    centres = np.array([(w[0] + w[1]) / 2 for w in windows])
    labels = [w[2] for w in windows]
    near = np.abs(centres - change) <= 1.0
    assert near.sum() >= 3
    assert all(g == ("salsa" if c < change else "belly")
               for c, g in zip(centres, labels, strict=True) if abs(c - change) > 0.05)
