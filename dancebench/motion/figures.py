"""Dance-figure models: three left-to-right Gaussian HMMs per figure (Ofli et al., ICASSP 2008).

A figure is learnt from the captured angles of its labelled repetitions
(:mod:`dancebench.motion.repetitions`): each body group's observations
(:mod:`dancebench.motion.features`) get their own left-to-right HMM
(:class:`~dancebench.motion.hmm.GroupHMM`).

Where the HMM's clock starts. A segment starts on the figure's first beat, where a
dancer is usually *holding* a pose: a left-to-right HMM over such repetitions puts each
state from one held pose to the next, so its mean is a pose between two key poses and
the state's middle falls in a move. Each group's repetitions are therefore rotated
(cyclically; a repetition ends in the pose the next one starts in) to start at
:func:`~dancebench.motion.repetitions.move_phase`, the speed maximum of their mean
repetition nearest the figure's start, in the middle of a move: then each state holds
one pose. The group's clock offset (``GroupHMM.offset_``, a share of the figure) is
stored with it and synthesis plays state ``i`` over figure phases
``offset_ + phases_[i .. i+1]``. A frame stands for the ``1 / T`` of the figure centred
on its time, so the clock starts half a frame before the first frame of the rotated
repetitions (dating states by their frames' indices alone puts every state half a frame
late).

Models are stored as plain arrays + JSON (``figures.npz`` loaded with
``allow_pickle=False``, ``figures.json`` with the body layout and the npz's sha256);
loading checks integrity and, when a body is given, that the layout matches.

This module offers :class:`FigureModel`, :func:`fit_figures`, :func:`save_figures` and
:func:`load_figures`.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dancebench.body import GROUPS
from dancebench.errors import InputError, ModelError
from dancebench.files import (
    MODEL_HINT,
    atomic_write,
    check_input_file,
    read_json,
    refuse_links_outside,
    sha256_file,
    short_repr,
)
from dancebench.motion.features import group_features
from dancebench.motion.hmm import GroupHMM
from dancebench.motion.repetitions import move_phase

MODEL_SCHEMA = 3


# ---------------------------------------------------------------------- a figure
@dataclass
class FigureModel:
    """A dance figure: one :class:`GroupHMM` per group, its timing and closing offset.

    Attributes
    ----------
    name, genre : str
    groups : dict of str to GroupHMM
        ``torso``, ``upper`` and ``lower``.
    beats : int
        Length of the figure in beats.
    bpm : float
        Average tempo of the training repetitions.
    closing : np.ndarray [shape=(6,)]
        Mean torso features at the end of a repetition (where the next one starts).
    n_repetitions : int
    """

    name: str
    genre: str
    groups: dict
    beats: int
    bpm: float
    closing: np.ndarray
    n_repetitions: int
    n_states: dict = field(init=False)

    def __post_init__(self):
        self.n_states = {g: int(h.n_states) for g, h in self.groups.items()}


def fit_figures(reps, body, n_states, timing, **hmm_options):
    """Fit the three group HMMs of every figure.

    Parameters
    ----------
    reps : dict
        ``figure -> (genre, [angles (T_i, n_dof), ...])`` from :func:`merge_repetitions`.
    body : dancebench.body.Body
    n_states : dict
        ``(figure, group) -> int`` states (e.g. chosen by :mod:`dancebench.motion.selection`).
    timing : dict
        ``figure -> FigureTiming`` (:mod:`dancebench.motion.timing`).
    **hmm_options
        Passed to :class:`GroupHMM`.

    Returns
    -------
    figures : list of FigureModel
    """
    figures = []
    for name, (genre, seqs) in reps.items():
        groups = {}
        for group in GROUPS:
            feats = [group_features(s, body, group) for s in seqs]
            offset = move_phase(feats)
            shifts = [int(round(offset * len(f))) for f in feats]
            hmm = GroupHMM(n_states[name, group], **hmm_options)
            groups[group] = hmm.fit([np.roll(f, -k, axis=0)
                                     for f, k in zip(feats, shifts, strict=True)])
            # the clock starts where the first frame's share of the figure starts
            hmm.offset_ = float(np.mean([(k - 0.5) / len(f)
                                         for f, k in zip(feats, shifts, strict=True)]))
        closing = np.mean([group_features(s, body, "torso")[-1] for s in seqs], axis=0)
        figures.append(FigureModel(name, genre, groups, int(timing[name].beats),
                                   float(timing[name].bpm), closing, len(seqs)))
    return figures


# ---------------------------------------------------------------------- storage
def _layout(body):
    return [[d.name, d.group] for d in body.dofs]


def save_figures(figures, body, directory):
    """Write ``figures.npz`` and ``figures.json`` into ``directory`` (atomically).

    Parameters
    ----------
    figures : list of FigureModel
    body : dancebench.body.Body
    directory : path
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays, meta = {}, []
    for k, fig in enumerate(figures):
        for group, hmm in fig.groups.items():
            arrays.update(hmm.to_arrays(f"f{k}/{group}/"))
        arrays[f"f{k}/closing"] = fig.closing
        meta.append({"name": fig.name, "genre": fig.genre, "beats": fig.beats, "bpm": fig.bpm,
                     "n_repetitions": fig.n_repetitions, "n_states": fig.n_states})
    npz = directory / "figures.npz"

    def write_npz(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(npz, write_npz)
    doc = {"schema": MODEL_SCHEMA, "body_layout": _layout(body), "figures": meta,
           "arrays": {"file": npz.name, "sha256": sha256_file(npz)}}
    atomic_write(directory / "figures.json",
                 lambda tmp: Path(tmp).write_text(json.dumps(doc, indent=1)))


def load_figures(directory, *, body=None):
    """Read figures written by :func:`save_figures`.

    Parameters
    ----------
    directory : path
    body : dancebench.body.Body, optional
        When given, its DoF names and groups must match the stored layout.

    Returns
    -------
    figures : list of FigureModel
    layout : list of [name, group]
        The stored body layout.
    """
    directory = Path(directory)
    meta_path = directory / "figures.json"
    refuse_links_outside(directory, "model", MODEL_HINT, error=ModelError)
    if not meta_path.exists():
        raise ModelError(f"{meta_path}: not found; is {directory} a model from "
                         "`dancebench train`?")
    try:
        return _read_figures(directory, meta_path, body)
    except ModelError:
        raise
    except InputError as err:  # the file readers' own refusals: not JSON, not a file, too big
        raise ModelError(str(err)) from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, TypeError,
            IndexError, AttributeError) as err:
        raise ModelError(f"{directory}: the figure model is damaged ({type(err).__name__}: "
                         f"{short_repr(str(err))}); retrain it with `dancebench train`") from None


def _read_figures(directory, meta_path, body):
    """:func:`load_figures` without its translation of damage into :class:`ModelError`."""
    doc = read_json(meta_path, "figure model (figures.json)")
    if not isinstance(doc, dict) or doc.get("schema") != MODEL_SCHEMA:
        schema = doc.get("schema") if isinstance(doc, dict) else doc
        raise ModelError(f"{meta_path}: schema {short_repr(schema)}, expected {MODEL_SCHEMA}")
    if body is not None and doc["body_layout"] != _layout(body):
        raise ModelError(f"{meta_path}: trained for the body layout {doc['body_layout']} "
                         f"which differs from {body.source}; retrain for this body")
    name = doc["arrays"]["file"]
    if not isinstance(name, str) or Path(name).name != name or name in ("", ".", ".."):
        raise ModelError(f"{meta_path}: arrays file {short_repr(name)} must be a file name "
                         "inside the model folder")
    npz = directory / name
    if not npz.exists():
        raise ModelError(f"{npz}: missing or its sha256 differs from {meta_path}; the model "
                         "was modified or copied incompletely")
    check_input_file(npz, "figure model arrays")
    if sha256_file(npz) != doc["arrays"]["sha256"]:
        raise ModelError(f"{npz}: missing or its sha256 differs from {meta_path}; the model "
                         "was modified or copied incompletely")
    sizes = {g: sum(1 for _, grp in doc["body_layout"] if grp == g) for g in GROUPS}
    with np.load(npz, allow_pickle=False) as arrays:
        figures = []
        for k, m in enumerate(doc["figures"]):
            groups = {g: GroupHMM.from_arrays(arrays, f"f{k}/{g}/") for g in GROUPS}
            for g, hmm in groups.items():
                if hmm.means_.shape[1] != sizes[g]:
                    raise ModelError(f"{npz}: figure {m['name']!r} {g} HMM has "
                                     f"{hmm.means_.shape[1]} dims, the layout {sizes[g]}")
            figures.append(FigureModel(m["name"], m["genre"], groups, int(m["beats"]),
                                       float(m["bpm"]), arrays[f"f{k}/closing"],
                                       int(m["n_repetitions"])))
    return figures, doc["body_layout"]
