"""Storage of a fitted genre classifier: ``genre.json`` and ``genre.npz``, never a pickle.

:func:`save` writes the folder by the output-folder contract
(:class:`dancebench.outdir.OutputDir`); :func:`load` checks both files before reading
them (:func:`dancebench.files.check_input_file`) and every value after, and turns any
damaged model into :class:`~dancebench.errors.ModelError` naming the file.

Layout
------
:meth:`GenreClassifier.save` writes ``DIR/genre.json`` (settings, genres, format
version) and ``DIR/genre.npz`` (feature ``mean`` and ``scale`` (39,); per model
``{g}.startprob`` (S,), ``{g}.transmat`` (S, S), ``{g}.means`` and ``{g}.covars``
(S, 39), the occupancy model's the same under ``{g}.occupancy.*``,
``{g}.occupancy_mean`` and ``{g}.occupancy_scale`` (S,), the same over the clips and
their copies as ``{g}.occupancy_copies_mean`` and ``{g}.occupancy_copies_scale`` (S,),
and ``{g}.margin_scale`` ()), never a pickle; format version 5 (4 had no copies'
occupancy profile; 3 no margin scale; 2 no occupancy model; 1 a pooled background
HMM). :meth:`GenreClassifier.load` checks both files before reading
them and every value after, and turns any damaged model into
:class:`~dancebench.errors.ModelError` naming the file.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from dancebench.audio.genre_features import N_FEATURES
from dancebench.audio.genre_rejection import MIN_MARGIN, UNKNOWN
from dancebench.errors import InputError, ModelError
from dancebench.files import (
    MODEL_HINT,
    check_input_file,
    read_json,
    refuse_links_outside,
    short_repr,
)
from dancebench.outdir import OutputDir

FORMAT_VERSION = 5
#: Largest ``genre.npz`` :func:`load` reads (bytes): a few genres of a few states are
#: kilobytes.
MAX_MODEL_BYTES = 64 * 2**20
#: Largest whole-number setting a stored model may carry (states, iterations, windows).
MAX_STORED_INT = 10_000
SETTINGS = ("n_states", "n_iter", "window_s", "hop_s", "smoothing", "reject_llr",
            "reject_share", "reject_occupancy", "reject_occupancy_copies", "reject_smoothing",
            "transpose_semitones", "seed")


def save(classifier, directory, *, force=False):
    """Write the fitted classifier to ``directory`` (:class:`~dancebench.outdir.OutputDir`).

    Parameters
    ----------
    classifier : GenreClassifier
        Fitted.
    directory : str or Path
        Target folder; receives ``genre.json`` and ``genre.npz``.
    force : bool
        Replace an existing non-empty folder (one dancebench made) whole.
    """
    classifier._check_fitted()
    target = OutputDir(directory, force=force, what="genre model")
    arrays = {"mean": classifier.mean_, "scale": classifier.scale_}
    for g, m in classifier.models_.items():
        reference, mean, scale = classifier.occupancy_[g]
        for prefix, model in ((g, m), (f"{g}.occupancy", reference)):
            arrays.update({f"{prefix}.startprob": model.startprob_,
                           f"{prefix}.transmat": model.transmat_,
                           f"{prefix}.means": model.means_,
                           f"{prefix}.covars": model.covars_.diagonal(axis1=1, axis2=2)})
        copies_mean, copies_scale = classifier.occupancy_copies_[g]
        arrays.update({f"{g}.occupancy_mean": mean, f"{g}.occupancy_scale": scale,
                       f"{g}.occupancy_copies_mean": copies_mean,
                       f"{g}.occupancy_copies_scale": copies_scale,
                       f"{g}.margin_scale": np.array(classifier.margin_scale_[g])})
    meta = {"format_version": FORMAT_VERSION, "kind": "dancebench.audio.genre",
            "genres": classifier.genres_, "settings": {k: getattr(classifier, k) for k in SETTINGS}}
    with target as tmp:
        np.savez(tmp / "genre.npz", **arrays)
        (tmp / "genre.json").write_text(json.dumps(meta, indent=2))


def _stored_model(classifier, arrays, prefix, index):
    """The HMM saved under ``prefix`` in ``arrays``, checked by hmmlearn."""
    m = classifier._new_model(index)
    m.n_features = N_FEATURES
    n = int(classifier.n_states)
    shapes = {"startprob": (n,), "transmat": (n, n), "means": (n, N_FEATURES),
              "covars": (n, N_FEATURES)}
    for name, shape in shapes.items():
        a = arrays[f"{prefix}.{name}"]
        if a.shape != shape or a.dtype.kind != "f" or not np.all(np.isfinite(a)):
            raise ValueError(f"{prefix}.{name}: {a.dtype} array of shape {a.shape}, "
                             f"expected finite floats of shape {shape}")
    if not np.all(arrays[f"{prefix}.covars"] > 0):
        raise ValueError(f"{prefix}.covars: variances must be positive")
    m.startprob_ = arrays[f"{prefix}.startprob"]
    m.transmat_ = arrays[f"{prefix}.transmat"]
    m.means_ = arrays[f"{prefix}.means"]
    m.covars_ = arrays[f"{prefix}.covars"]
    m._check()
    return m


def load(cls, directory):
    """Read a classifier written by :func:`save`.

    Both files are checked (:func:`dancebench.files.check_input_file`: regular
    files of sensible size) before they are read; the settings are checked as
    :meth:`GenreClassifier.fit` checks them, every array for its shape and finite values, every
    HMM by hmmlearn.

    Parameters
    ----------
    cls : type
        The classifier class to build (:class:`~dancebench.audio.genre.GenreClassifier`).
    directory : str or Path
        Folder holding ``genre.json`` and ``genre.npz``.

    Returns
    -------
    GenreClassifier
        Fitted, ready for its ``predict_windows``.

    Raises
    ------
    ModelError
        If a file is missing, damaged, from another format version, or inconsistent;
        the message names the file.
    """
    directory = Path(directory)
    meta_path, npz_path = directory / "genre.json", directory / "genre.npz"
    refuse_links_outside(directory, "model", MODEL_HINT, error=ModelError)
    try:
        meta = read_json(meta_path, "genre model (genre.json)")
        check_input_file(npz_path, "genre model arrays (genre.npz)",
                         max_bytes=MAX_MODEL_BYTES)
    except InputError as err:
        raise ModelError(f"{directory}: cannot read a genre model ({err}); expected "
                         "genre.json and genre.npz written by GenreClassifier.save"
                         ) from None
    if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
        version = meta.get("format_version") if isinstance(meta, dict) else None
        raise ModelError(f"{meta_path}: format version {short_repr(version)}, expected "
                         f"{FORMAT_VERSION}")
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error
            ) as err:
        raise ModelError(f"{npz_path}: cannot read the genre model arrays "
                         f"({short_repr(err, 120)}); expected an npz written by "
                         "GenreClassifier.save") from None
    try:
        classifier = _from_stored(cls, meta, arrays)
    except (InputError, KeyError, TypeError, ValueError, OverflowError,
            AttributeError) as err:
        raise ModelError(f"{directory}: genre model (genre.json, genre.npz) is incomplete "
                         f"or inconsistent ({short_repr(err, 160)}); was it written by "
                         "GenreClassifier.save?") from None
    return classifier


def _from_stored(cls, meta, arrays):
    """The classifier of a parsed ``genre.json`` and its arrays, every part checked."""
    settings, genres = meta["settings"], meta["genres"]
    if not isinstance(settings, dict) or set(settings) != set(SETTINGS):
        raise ValueError(f"settings must name exactly {', '.join(SETTINGS)}")
    if (not isinstance(genres, list) or not genres or len(set(genres)) != len(genres)
            or not all(isinstance(g, str) and g and g != UNKNOWN for g in genres)):
        raise ValueError(f"genres must be distinct names other than {UNKNOWN!r}, got "
                         f"{short_repr(genres)}")
    classifier = cls(**settings)
    _check_stored_settings(classifier)
    classifier.genres_ = list(genres)
    classifier.mean_, classifier.scale_ = arrays["mean"], arrays["scale"]
    if classifier.mean_.shape != (N_FEATURES,) or classifier.scale_.shape != (N_FEATURES,):
        raise ValueError(f"feature statistics of shape {classifier.mean_.shape}, expected "
                         f"({N_FEATURES},)")
    if not (np.all(np.isfinite(classifier.mean_)) and np.all(classifier.scale_ > 0)
            and np.all(np.isfinite(classifier.scale_))):
        raise ValueError("feature statistics must be finite with positive scales")
    models, classifier.occupancy_, classifier.margin_scale_ = {}, {}, {}
    classifier.occupancy_copies_ = {}
    for index, g in enumerate(classifier.genres_):
        m, reference = (_stored_model(classifier, arrays, prefix, index)
                        for prefix in (g, f"{g}.occupancy"))
        models[g] = m
        profiles = [(arrays[f"{g}.{name}_mean"], arrays[f"{g}.{name}_scale"])
                    for name in ("occupancy", "occupancy_copies")]
        if not all(a.shape == (reference.n_components,) and a.dtype.kind == "f"
                   and np.all(np.isfinite(a)) for p in profiles for a in p) \
                or not all(np.all(scale > 0) for _, scale in profiles):
            raise ValueError(f"{g}: occupancy arrays do not match its "
                             f"{reference.n_components} states")
        classifier.occupancy_[g] = (reference, *profiles[0])
        classifier.occupancy_copies_[g] = profiles[1]
        scale = arrays[f"{g}.margin_scale"]
        if scale.shape != () or scale.dtype.kind != "f" or not scale >= MIN_MARGIN \
                or not np.isfinite(scale):
            raise ValueError(f"{g}.margin_scale must be a finite float >= {MIN_MARGIN}")
        classifier.margin_scale_[g] = float(scale)
    classifier.models_ = models
    return classifier


def _check_stored_settings(classifier):
    """The classifier's own setting checks plus the types a stored file may have got wrong."""
    for name in ("n_states", "n_iter", "smoothing", "reject_smoothing", "seed"):
        value, top = getattr(classifier, name), 2**32 - 1 if name == "seed" else MAX_STORED_INT
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= top:
            raise ValueError(f"setting {name} must be a whole number in 0-{top}, got "
                             f"{short_repr(value)}")
    for name in ("window_s", "hop_s", "reject_llr", "reject_share", "reject_occupancy",
                 "reject_occupancy_copies"):
        value = getattr(classifier, name)
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or np.isnan(value):
            raise ValueError(f"setting {name} must be a number, got {short_repr(value)}")
    if not (np.isfinite(classifier.window_s) and np.isfinite(classifier.hop_s)):
        raise ValueError("settings window_s and hop_s must be finite")
    shifts = classifier.transpose_semitones
    if not isinstance(shifts, list) or not all(
            isinstance(k, int | float) and not isinstance(k, bool) for k in shifts):
        raise ValueError(f"setting transpose_semitones must be a list of numbers, got "
                         f"{short_repr(shifts)}")
    classifier._check_settings()
