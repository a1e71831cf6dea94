"""The metrics' reader of ground truth: a take's or track's ``truth/`` folder.

Layout (docs/take-format.md). Takes and tracks both have ``beats.csv`` (time_s, bar_position),
``tempo.csv`` (time_s, bpm) and ``genre.csv`` (start_s, end_s, genre); takes add
``angles.npy`` (T, 22), ``joints3d.npy`` (T, J, 3), ``markers3d.npy`` (T, M, 3),
``markers2d.npz`` (``uv`` (C, T, M, 2) pixels, ``visible`` (C, T, M) bool, ``dropped``
(C, T, M) bool) and ``keyposes.json``. Units: seconds, BPM, metres, radians, pixels.
``world.json`` records how the world made the recording (``docs/take-format.md``): ``schema``,
``generator``, ``scenario``, ``card``, ``preset``, ``seed``, ``config`` (the scenario's
options, e.g. ``bpm``) and ``world`` (the world card drawn for the seed). A real
recording has no ``truth/``: it runs through every system command but cannot be scored,
and the readers here say so.

This module is the only reader of ``truth/``; it offers :func:`load_truth` and
:func:`load_world`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dancebench.errors import TakeError
from dancebench.files import read_csv

_TABLES = {"beats": ["time_s", "bar_position"], "tempo": ["time_s", "bpm"]}
_ARRAYS = ("angles", "joints3d", "markers3d")
_WORLD_KEYS = ("scenario", "seed", "config")


def _truth_dir(path):
    path = Path(path)
    truth = path if path.name == "truth" else path / "truth"
    if not truth.is_dir():
        raise TakeError(f"{truth}: missing; scoring compares with the world's ground truth "
                        "(truth/angles.npy, markers3d.npy, markers2d.npz, beats.csv, world.json, "
                        "...), which only takes and tracks simulated by `dancebench generate` "
                        "have (a real recording runs through capture, analyze-audio, train and "
                        "synthesize, but cannot be scored)")
    return truth


def _read_table(path, header):
    return read_csv(path, header, "ground-truth table", error=TakeError)


def _float_table(path, header):
    rows = _read_table(path, header)
    try:
        return np.array(rows, dtype=float).reshape(-1, len(header))
    except ValueError:
        raise TakeError(f"{path}: expected {len(header)} numeric columns {header}") from None


def load_truth(path):
    """Read the ground truth of a take or a track directory.

    Parameters
    ----------
    path : str or Path
        The take (or track) directory, or its ``truth/`` folder.

    Returns
    -------
    dict
        ``beats`` (B, 2), ``tempo`` (K, 2), ``genres`` list of (start_s, end_s, genre);
        for takes also ``angles`` (T, 22), ``joints3d`` (T, J, 3), ``markers3d``
        (T, M, 3), ``uv`` (C, T, M, 2), ``visible`` (C, T, M), ``dropped`` (C, T, M) and
        ``keyposes`` (dict).

    Raises
    ------
    TakeError
        A truth file is missing or malformed.
    """
    truth = _truth_dir(path)
    out = {name: _float_table(truth / f"{name}.csv", header) for name, header in _TABLES.items()}
    genre_path = truth / "genre.csv"
    try:
        out["genres"] = [(float(a), float(b), g) for a, b, g in
                         _read_table(genre_path, ["start_s", "end_s", "genre"])]
    except ValueError:
        raise TakeError(f"{genre_path}: expected rows start_s, end_s, genre") from None
    if not (truth / "angles.npy").exists():
        return out  # a music track
    for name in _ARRAYS:
        try:
            out[name] = np.load(truth / f"{name}.npy", allow_pickle=False)
        except (FileNotFoundError, ValueError) as err:
            raise TakeError(f"{truth / name}.npy: cannot read ({err})") from None
    try:
        with np.load(truth / "markers2d.npz", allow_pickle=False) as z:
            out.update(uv=z["uv"], visible=z["visible"], dropped=z["dropped"])
        out["keyposes"] = json.loads((truth / "keyposes.json").read_text())
    except (FileNotFoundError, KeyError, ValueError) as err:
        raise TakeError(f"{truth}: markers2d.npz or keyposes.json missing or malformed "
                        f"({err})") from None
    T = out["angles"].shape[0]
    if any(out[k].shape[0] != T for k in ("joints3d", "markers3d")) or out["uv"].shape[1] != T:
        raise TakeError(f"{truth}: truth arrays disagree on the frame count "
                        f"(angles has {T})")
    return out


def load_world(path):
    """Read ``truth/world.json``: how the world made a take or a track.

    Parameters
    ----------
    path : str or Path
        The take (or track) directory, or its ``truth/`` folder.

    Returns
    -------
    world : dict
        The parsed file (format in ``docs/take-format.md``); at least ``scenario``, ``seed`` and
        ``config`` (the scenario's options).

    Raises
    ------
    TakeError
        ``truth/`` or ``world.json`` is missing, not JSON or lacks those keys.
    """
    world_path = _truth_dir(path) / "world.json"
    try:
        world = json.loads(world_path.read_text())
    except FileNotFoundError:
        raise TakeError(f"{world_path}: missing; takes written before the generator recorded "
                        "its world there (regenerate with `dancebench generate`)") from None
    except json.JSONDecodeError as err:
        raise TakeError(f"{world_path}: not valid JSON ({err})") from None
    lacking = [k for k in _WORLD_KEYS if not isinstance(world, dict) or k not in world]
    if lacking:
        raise TakeError(f"{world_path}: lacks {lacking}; expected at least {list(_WORLD_KEYS)}")
    return world
