"""The metrics' reader of ground truth: a take's or track's ``truth/`` folder.

Layout (DESIGN.md). Takes and tracks both have ``beats.csv`` (time_s, bar_position),
``tempo.csv`` (time_s, bpm) and ``genre.csv`` (start_s, end_s, genre); takes add
``angles.npy`` (T, 22), ``joints3d.npy`` (T, J, 3), ``markers3d.npy`` (T, M, 3),
``markers2d.npz`` (``uv`` (C, T, M, 2) pixels, ``visible`` (C, T, M) bool, ``dropped``
(C, T, M) bool) and ``keyposes.json``. Units: seconds, BPM, metres, radians, pixels.

This module offers :func:`load_truth`.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from dancebench.errors import TakeError

_TABLES = {"beats": ["time_s", "bar_position"], "tempo": ["time_s", "bpm"]}
_ARRAYS = ("angles", "joints3d", "markers3d")


def _read_table(path, header):
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise TakeError(f"{path}: ground-truth table missing") from None
    if not rows or rows[0] != header:
        raise TakeError(f"{path}: header {rows[0] if rows else None}, expected {header}")
    return rows[1:]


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
    path = Path(path)
    truth = path if path.name == "truth" else path / "truth"
    if not truth.is_dir():
        raise TakeError(f"{truth}: no truth folder (only generated takes and tracks have one)")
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
