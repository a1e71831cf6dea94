"""Capture settings: a TOML file of a few tables over defaults, strictly validated.

A config file may set any subset of::

    tracker = "apf"          # "apf" (annealed particle filter) or "triangulate" (baseline)
    seed = 0                 # root seed of the tracker's random stream
    cameras = []             # camera names to use, in order; empty = every camera

    [apf]                    # dancebench.capture.apf.APFSettings
    n_particles = 300
    n_layers = 8
    survival = 0.5           # target survival rate per layer, in (0, 1)
    velocity = 0.8           # constant-velocity factor of the prediction, in [0, 1]
    estimate = "mean"        # "mean" or "map"
    partitioned = true       # root first, then the four limbs
    associate = true         # left/right blobs assigned by the prediction
    adaptive = true          # diffusion capped by the particle spread
    sigma_translation_m = 0.02
    sigma_torso_rad = 0.05
    sigma_upper_rad = 0.1
    sigma_lower_rad = 0.06

    [likelihood]             # dancebench.capture.likelihood.LikelihoodSettings
    variant = "combined"     # "combined", "reprojection" or "epipolar"
    sigma_reprojection_px = 2.0
    ...

    [detector]               # dancebench.capture.markers.DetectorSettings
    [triangulate]            # dancebench.capture.triangulate.TriangulateSettings
    refit_m = 0.03           # warm IK fit RMS (m) above which the multi-start fit is tried
    chunk_frames = 32        # frames detected and triangulated per batch

Unknown tables or keys, values of the wrong type and values out of range are errors
(:class:`~dancebench.errors.InputError` naming the file, the key and what is
expected). Numbers must be finite and positive except the ones listed in
``_MAY_BE_ZERO``; the survival rate lies in (0, 1); the velocity factor is at most 1 (a
larger one extrapolates the last step beyond itself, and the prediction diverges); an
angle's diffusion (``sigma_*_rad``) is at most pi (a wider one is no longer a local
search). Integers are accepted where floats are expected.

This module offers :class:`CaptureConfig`, :func:`load_config` and :func:`config_from_dict`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from dancebench.capture.apf import APFSettings
from dancebench.capture.likelihood import LikelihoodSettings
from dancebench.capture.markers import DetectorSettings
from dancebench.capture.triangulate import TriangulateSettings
from dancebench.errors import InputError
from dancebench.files import read_toml

TRACKERS = ("apf", "triangulate")
SECTIONS = {"apf": APFSettings, "likelihood": LikelihoodSettings,
            "detector": DetectorSettings, "triangulate": TriangulateSettings}
_MAY_BE_ZERO = {"velocity", "epipolar_weight", "prior_weight", "min_points"}
_BELOW = {"survival": 1.0, "max_angle_deg": 90.0, "min_fill": 1.0, "min_area_share": 1.0}
_AT_MOST = {"velocity": 1.0, "sigma_torso_rad": math.pi, "sigma_upper_rad": math.pi,
            "sigma_lower_rad": math.pi}


@dataclass(frozen=True)
class CaptureConfig:
    """All capture settings; every field has a default."""

    tracker: str = "apf"
    seed: int = 0
    cameras: tuple = ()
    apf: APFSettings = field(default_factory=APFSettings)
    likelihood: LikelihoodSettings = field(default_factory=LikelihoodSettings)
    detector: DetectorSettings = field(default_factory=DetectorSettings)
    triangulate: TriangulateSettings = field(default_factory=TriangulateSettings)

    def to_dict(self):
        """The config as plain data (JSON/TOML-ready)."""
        out = dataclasses.asdict(self)
        out["cameras"] = list(self.cameras)
        return out


def _check_value(where, key, value, default):
    if isinstance(default, bool):
        ok = isinstance(value, bool)
        expected = "true or false"
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
        expected = "an integer"
    elif isinstance(default, float):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        expected = "a number"
        value = float(value) if ok else value
    else:
        ok = isinstance(value, str)
        expected = "a string"
    if not ok:
        raise InputError(f"{where}: {key} = {value!r}, expected {expected}")
    if isinstance(value, int | float) and not isinstance(value, bool):
        low_ok = value >= 0 if key in _MAY_BE_ZERO else value > 0
        high_ok = (value < _BELOW[key] if key in _BELOW else True) and value <= _AT_MOST.get(
            key, math.inf)
        if not (math.isfinite(value) and low_ok and high_ok):
            bound = ">= 0" if key in _MAY_BE_ZERO else "> 0"
            extra = (f" and < {_BELOW[key]}" if key in _BELOW
                     else f" and <= {_AT_MOST[key]:.6g}" if key in _AT_MOST else "")
            raise InputError(f"{where}: {key} = {value!r} out of range, expected a finite "
                             f"number {bound}{extra}")
    return value


def _section(where, cls, table):
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table of settings, got {table!r}")
    defaults = {f.name: f.default for f in dataclasses.fields(cls)}
    unknown = sorted(set(table) - set(defaults))
    if unknown:
        raise InputError(f"{where}: unknown keys {unknown}; known: {sorted(defaults)}")
    values = {k: _check_value(f"{where}", k, v, defaults[k]) for k, v in table.items()}
    try:
        return cls(**values)
    except InputError as err:
        raise InputError(f"{where}: {err}") from None


def config_from_dict(data, *, source="config"):
    """Build a :class:`CaptureConfig` from parsed TOML, validating every key.

    Parameters
    ----------
    data : dict
    source : str
        Named in error messages (the file).

    Returns
    -------
    CaptureConfig
    """
    top = {"tracker", "seed", "cameras", *SECTIONS}
    unknown = sorted(set(data) - top)
    if unknown:
        raise InputError(f"{source}: unknown keys {unknown}; known: {sorted(top)}")
    tracker = data.get("tracker", "apf")
    if tracker not in TRACKERS:
        raise InputError(f"{source}: tracker = {tracker!r}, expected one of {TRACKERS}")
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"{source}: seed = {seed!r}, expected a non-negative integer")
    cameras = data.get("cameras", [])
    if not isinstance(cameras, list) or not all(isinstance(c, str) for c in cameras):
        raise InputError(f"{source}: cameras = {cameras!r}, expected a list of camera names")
    sections = {name: _section(f"{source} [{name}]", cls, data.get(name, {}))
                for name, cls in SECTIONS.items()}
    return CaptureConfig(tracker=tracker, seed=seed, cameras=tuple(cameras), **sections)


def load_config(path=None, *, tracker=None):
    """Read a capture config (TOML); None gives the defaults.

    Parameters
    ----------
    path : str or Path, optional
    tracker : str, optional
        Overrides the file's ``tracker`` (the command line's ``--tracker``).

    Returns
    -------
    CaptureConfig
    """
    data = {}
    if path is not None:
        path = Path(path)
        data = read_toml(path, "capture config")
    if tracker is not None:
        data = {**data, "tracker": tracker}
    return config_from_dict(data, source=str(path or "default config"))
