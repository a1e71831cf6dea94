"""The studio's realism levels (issue 13): how far the films are from the ideal.

``studio`` is today's ideal; ``lab`` and ``field`` turn effects on. Every effect is its
own preset field, so that ``--set`` and compare configs can sweep one alone; a field
left at its "from the level" value takes the level's (:func:`settings`). So far:

- **Motion blur** (``shutter_s``). A camera integrates light over its exposure, so a
  moving marker draws a streak. The exposure, centred on the frame's instant, is
  sampled at :data:`MAX_SUBFRAMES` instants (:func:`subframe_angles`: the joint angles
  between frames by a cubic spline, ``scipy.interpolate.CubicSpline``); for each camera
  and frame, only as many of them are rendered as the fastest marker's image path over
  the exposure needs for one sample every ``blur_step_px`` pixels
  (:func:`exposure_samples`; nested sets that all hold the frame's own instant). The
  body layer alone is rendered per sample and the samples are averaged in linear light
  (:meth:`synth_data.render.CameraRenderer.render`), the accumulation-buffer method of
  Haeberli & Akeley (1990), "The accumulation buffer: hardware support for
  high-quality rendering", SIGGRAPH.
- **Sensor noise** (``full_well_e``, ``read_noise_e``). Noise is added in linear light,
  before the gamma, in electrons: a pixel's code value sets its mean charge (the full
  well at white), shot noise has the charge's variance and read noise a constant one
  (the photon-transfer model, Janesick 2007, "Photon transfer", SPIE), both drawn as
  one Gaussian (:func:`sensor_noise`; Poisson is Gaussian at these charges).
- **Codec** (``bitrate_mbps``). H.264 (libx264) at a constant average bitrate through
  the ffmpeg that imageio-ffmpeg ships, in place of OpenCV's ``mp4v``
  (:mod:`synth_data.videos`).

- **Lit markers, the key light, its drift and a head** (``lit_markers``,
  ``key_light_k``, ``light_drop``, ``head``): :mod:`synth_data.lighting` and the
  renderer's shader.
- **Lens distortion** (``lens_distortion``): :mod:`synth_data.lens`.

A level's ranges are drawn from the take's seed (:func:`draws`), so a take's effects
follow from its seed alone; the drawn values go to ``truth/world.json``.

This module offers :data:`LEVELS`, :func:`settings`, :func:`draws`, :func:`subframe_angles`,
:func:`exposure_samples` and :func:`sensor_noise`.
"""

from __future__ import annotations

import numpy as np

from synth_data.errors import InputError

#: Each level's effects; a preset field left negative takes its level's value.
#: ``full_well_e`` 0 means no sensor noise, ``bitrate_mbps`` 0 the ``mp4v`` codec.
#: A pair ``(low, high)`` is a range the take's seed draws the value from uniformly
#: (:func:`settings`). ``lit_markers`` and ``head`` are 0 (off) or 1 (on);
#: ``key_light_k`` 0 is a white key light; ``light_drop`` is the fraction of the
#: light's brightness lost by the take's end; ``lens_distortion`` the radial
#: displacement at the image corner as a fraction of its radius (barrel), 0 for none.
LEVELS = {
    "studio": {"shutter_s": 0.0, "full_well_e": 0.0, "read_noise_e": 0.0, "bitrate_mbps": 0.0,
               "lit_markers": 0.0, "key_light_k": 0.0, "light_drop": 0.0, "head": 0.0,
               "lens_distortion": 0.0},
    "lab": {"shutter_s": 1 / 60, "full_well_e": 6000.0, "read_noise_e": 8.0,
            "bitrate_mbps": 4.0, "lit_markers": 1.0, "key_light_k": (4500.0, 6500.0),
            "light_drop": (0.05, 0.15), "head": 1.0, "lens_distortion": (0.01, 0.03)},
    "field": {"shutter_s": 1 / 30, "full_well_e": 2500.0, "read_noise_e": 15.0,
              "bitrate_mbps": 2.0, "lit_markers": 1.0, "key_light_k": (2800.0, 4200.0),
              "light_drop": (0.25, 0.35), "head": 1.0, "lens_distortion": (0.03, 0.06)},
}
#: Entropy added to a take's seed for the realism draws, apart from its other streams.
_DRAW_STREAM = 13
#: 8-bit code value -> linear light, and 16-bit linear light -> 8-bit code (gamma 2.2).
_LINEAR = ((np.arange(256) / 255.0) ** 2.2).astype(np.float32)
_ENCODE = np.round(255.0 * (np.arange(65536) / 65535.0) ** (1 / 2.2)).astype(np.uint8)
#: Instants sampled over one exposure: ``2**k + 1``, so that the nested subsets of
#: 1, 3, 5 and 9 instants are evenly spaced and all hold the exposure's centre.
MAX_SUBFRAMES = 9
#: Spacing (pixels) of the exposure's samples along the fastest marker's image path.
BLUR_STEP_PX = 2.0


def settings(preset, seed=None):
    """The realism effects of a preset: its level's, overridden by its own fields.

    Parameters
    ----------
    preset : synth_data.scenarios.Preset
    seed : int, optional
        The take's seed, from which a level's ranges are drawn (one uniform draw per
        effect, in :data:`LEVELS` order, from a stream of its own); None leaves them as
        ``[low, high]`` (to validate a preset).

    Returns
    -------
    dict
        ``realism`` (the level) and every effect of :data:`LEVELS`; recorded in
        ``truth/world.json``.

    Raises
    ------
    InputError
        An unknown level, or a shutter longer than a frame.
    """
    if preset.realism not in LEVELS:
        raise InputError(f"preset field realism={preset.realism!r}: expected one of "
                         f"{', '.join(LEVELS)}")
    stream = draws(seed, "levels") if seed is not None else None
    effects = {}
    for key, level in LEVELS[preset.realism].items():
        if isinstance(level, tuple):  # drawn even when overridden: the stream stays put
            level = list(level) if stream is None else float(stream.uniform(*level))
        effects[key] = level if getattr(preset, key) < 0 else float(getattr(preset, key))
    if effects["shutter_s"] > 1.0 / preset.fps:
        raise InputError(f"preset field shutter_s={effects['shutter_s']}: expected at most "
                         f"one frame (1 / fps = {1.0 / preset.fps:.4f} s)")
    if 0 < effects["full_well_e"] < 100:
        raise InputError(f"preset field full_well_e={effects['full_well_e']}: expected 0 "
                         "(no sensor noise) or at least 100 electrons")
    for key in ("lit_markers", "head"):
        if effects[key] not in (0.0, 1.0):
            raise InputError(f"preset field {key}={effects[key]}: expected 0 (off), 1 (on) or "
                             "negative (the level's)")
    kelvin = effects["key_light_k"]
    if not isinstance(kelvin, list) and not (kelvin == 0 or 1667 <= kelvin <= 25000):
        raise InputError(f"preset field key_light_k={effects['key_light_k']}: expected 0 "
                         "(white) or a colour temperature of 1667-25000 K")
    if not isinstance(effects["light_drop"], list) and effects["light_drop"] >= 1:
        raise InputError(f"preset field light_drop={effects['light_drop']}: expected a "
                         "fraction below 1 of the light lost by the take's end")
    return {"realism": preset.realism, **effects}


def draws(seed, purpose):
    """The random stream of one of a take's realism draws, apart from its other streams.

    Parameters
    ----------
    seed : int
        The take's seed.
    purpose : str
        ``levels`` (the effects' values, :func:`settings`) or ``lens`` (the cameras'
        distortion coefficients, :func:`synth_data.lens.distort_rig`).

    Returns
    -------
    np.random.Generator
    """
    return np.random.default_rng([_DRAW_STREAM, ("levels", "lens").index(purpose), int(seed)])


def subframe_angles(angles, fps, shutter_s):
    """Joint angles at :data:`MAX_SUBFRAMES` instants over each frame's exposure.

    Parameters
    ----------
    angles : np.ndarray [shape=(T, n_dof)]
        At the frame instants ``t / fps``.
    fps : float
    shutter_s : float
        Exposure time, centred on each frame's instant (> 0).

    Returns
    -------
    np.ndarray [shape=(T, MAX_SUBFRAMES, n_dof)]
        A not-a-knot cubic spline through the frames (exact at the frame instants),
        held at the first and last frame beyond the take's ends.
    """
    angles = np.asarray(angles, dtype=float)
    T = len(angles)
    offsets = np.linspace(-0.5, 0.5, MAX_SUBFRAMES) * shutter_s * fps  # in frames
    times = np.clip(np.arange(T)[:, None] + offsets, 0, T - 1)
    if T < 2:
        return np.broadcast_to(angles[:, None], (T, MAX_SUBFRAMES, angles.shape[1])).copy()
    from scipy.interpolate import CubicSpline  # here: scenarios imports this module

    sub = CubicSpline(np.arange(T), angles, axis=0)(times)
    sub[:, MAX_SUBFRAMES // 2] = angles  # the frame's own instant, exactly
    return sub


def exposure_samples(camera, markers, step_px=BLUR_STEP_PX):
    """Which of an exposure's instants to render for one camera and frame.

    Parameters
    ----------
    camera : synth_data.rig.Camera
    markers : np.ndarray [shape=(MAX_SUBFRAMES, M, 3)]
        Marker centres at the exposure's instants (m).
    step_px : float
        Wanted spacing of the samples along the fastest marker's image path.

    Returns
    -------
    np.ndarray [shape=(n,), dtype=int]
        Indices of the fewest of 1, 3, 5 or 9 evenly spaced instants (the centre always
        among them) whose ``n - 1`` steps cover the longest marker image path over the
        exposure in steps of about ``step_px`` (9 at most).
    """
    uv = camera.project(markers)
    steps = np.nan_to_num(np.linalg.norm(np.diff(uv, axis=0), axis=-1))  # behind: no path
    needed = round(float(steps.sum(axis=0).max(initial=0.0)) / step_px)  # steps of the path
    n = next((k for k in (1, 3, 5) if k - 1 >= needed), MAX_SUBFRAMES)
    if n == 1:
        return np.array([MAX_SUBFRAMES // 2])
    return np.arange(0, MAX_SUBFRAMES, (MAX_SUBFRAMES - 1) // (n - 1))


def sensor_noise(rgb, rng, *, full_well_e, read_noise_e):
    """Shot and read noise of an image sensor, added before the gamma.

    Parameters
    ----------
    rgb : np.ndarray [shape=(H, W, C), dtype=uint8]
        The noiseless frame (gamma 2.2 code values).
    rng : np.random.Generator
    full_well_e : float
        Charge of a white pixel (electrons); shot noise is relatively larger below it.
    read_noise_e : float
        Standard deviation of the read noise (electrons).

    Returns
    -------
    np.ndarray [shape=(H, W, C), dtype=uint8]
    """
    charge = _LINEAR[rgb] * np.float32(full_well_e)
    sigma = np.sqrt(charge + np.float32(read_noise_e) ** 2)
    charge += sigma * rng.standard_normal(rgb.shape, dtype=np.float32)
    code = np.clip(charge * np.float32(65535.0 / full_well_e), 0, 65535)
    return _ENCODE[code.astype(np.uint16)]
