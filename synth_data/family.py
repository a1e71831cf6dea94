"""World cards: the world of one seed, drawn from the family or set to the paper's.

A *world card* fixes what every scenario of one seed shares (the world
families): per dance genre the figure (beats, key poses per body group, the share of
time each key pose is held, the seed of its procedural key poses), the music (typical
tempo, its spread per take, the style and a slow tempo drift), the style of the unknown
track, the studio's rig and whether dancers are drawn. Train and test takes, the genre
music and the demo tracks of one seed read the same card, so the system can learn on
one and be tested on another. The card is drawn from the seed alone, through a stream
of its own (``SeedSequence(seed, spawn_key=(FAMILY_KEY,))``), independent of the
scenario and studio streams of the same seed.

Two cards:

- ``paper`` -- the world of Ofli et al. (ICASSP 2008) as the generator had it before the
  family: the designed salsa (8 beats, 13/12/14 key poses for lower/upper/torso) and belly
  (3 beats, 6/8/5) figures held for half of every key interval, their music at its typical
  tempo (185 and 134 BPM, +-3 % per take) in the genre's own style, rock or waltz as the
  unknown music, the default body and the preset's rig.
- ``family`` -- drawn per seed from the ranges below (module constants; they *are* the
  family), wider than what the system was designed on.

Family of figures and music, per genre:

- beats per figure from :data:`BEATS_PER_FIGURE`, uniformly;
- typical tempo uniform within :data:`TEMPO_BPM`, restricted so that one repetition lasts
  :data:`REPETITION_S` (a figure is a phrase of a few seconds, not a flicker or a
  minute);
- key poses per body group uniform on :data:`KEY_POSES`, independently per group, at most
  as many as leave :data:`MIN_KEY_SPACING_S` between key poses at the typical tempo (the
  dancer can reach them);
- hold share exactly 0 with probability :data:`NO_HOLD_PROBABILITY` (smooth motion through
  the key poses, no stops), else uniform on :data:`HOLD_SHARE`;
- a music style from :func:`synth_data.music.draw_style` and a slow tempo drift of depth
  0 (with probability :data:`NO_DRIFT_PROBABILITY`) or uniform on :data:`DRIFT_DEPTH`.

The unknown track plays one of :data:`synth_data.music.UNKNOWN_STYLES` (styles no rule was
designed against) at a tempo within :data:`TEMPO_BPM`.

Family of rigs: :data:`N_CAMERAS` cameras, each at its own distance
(:data:`CAMERA_RADIUS_M`), height (:data:`CAMERA_HEIGHT_M`) and horizontal field of view
(:data:`CAMERA_FOV_DEG`), at azimuths evenly spaced around the dancer with a random
offset and a jitter of :data:`AZIMUTH_JITTER` of the spacing, all aimed at
:data:`synth_data.rig.DEFAULT_TARGET`. A camera's field of view is drawn no narrower than
what shows, in a 4:3 image with a margin of :data:`VIEW_MARGIN`, the whole *view
cylinder* (radius :data:`VIEW_RADIUS_M` around the vertical axis through the volume
centre, from the floor to :data:`VIEW_TOP_M`): the dancer's body, head and steps are in
every view; hands raised or stretched out may leave some views, as in a studio (every
distance and height of the ranges allows a field of view within them). The rig is
written as keyword arguments of :func:`synth_data.rig.make_rig` (per-camera sequences).

Dancers: ``"dancer": "family"`` draws a body per take from
:func:`synth_data.bodies.draw_body_spec`; ``"default"`` uses the default body.

Turning and travelling dancers: a card drawn here never turns; a scenario option
(``--set turn_share=...``) adds a ``turns`` entry and widens the rig to show the travel
(:mod:`synth_data.turns`).

This module offers :func:`world_card`, :func:`check_card` and :func:`min_fov_deg`.
"""

from __future__ import annotations

import numpy as np

from synth_data import choreography, figures, music, rig, tempo
from synth_data.errors import InputError
from synth_data.skeleton import GROUPS

#: The named cards.
CARDS = ("family", "paper")
#: Spawn key of the world-card stream of a seed.
FAMILY_KEY = 104729
#: Genres that have a dance figure, in card order.
GENRES = ("salsa", "belly")
#: Beats per figure.
BEATS_PER_FIGURE = (2, 3, 4, 6, 8, 12, 16)
#: Key poses per body group (inclusive range).
KEY_POSES = (3, 16)
#: Least time between two key poses of a group at the typical tempo (s).
MIN_KEY_SPACING_S = 0.15
#: Length of one repetition of a figure at the typical tempo (s).
REPETITION_S = (1.0, 6.0)
#: Share of every key interval spent holding the key poses.
HOLD_SHARE = (0.0, 0.6)
#: Probability that a figure has no holds at all (hold share exactly 0).
NO_HOLD_PROBABILITY = 0.25
#: Typical tempo of a genre's music (BPM).
TEMPO_BPM = (60.0, 200.0)
#: Per take, the tempo lies within this relative range around the typical tempo.
TEMPO_SPREAD = 0.03
#: Relative depth of the slow tempo drift (:func:`synth_data.tempo.tempo_curve` ``drift``),
#: and the probability of none.
DRIFT_DEPTH = (0.0, tempo.DRIFT_DEPTH)
NO_DRIFT_PROBABILITY = 0.5
#: Cameras of a rig (inclusive), and each camera's distance from the vertical axis
#: through the volume centre (m), height (m) and horizontal field of view (degrees).
N_CAMERAS = (4, 8)
CAMERA_RADIUS_M = (2.5, 5.0)
CAMERA_HEIGHT_M = (0.8, 3.0)
CAMERA_FOV_DEG = (45.0, 80.0)
#: The view cylinder every camera sees whole (m): radius and top (from the floor).
VIEW_RADIUS_M = 0.4
VIEW_TOP_M = 2.0
#: The view cylinder's extent in the image, as a share of the half field of view.
VIEW_MARGIN = 0.95
#: Azimuth jitter of each camera, as a share of the even spacing 360 / n.
AZIMUTH_JITTER = 0.25
#: Dancers of a card.
DANCERS = ("family", "default")
_ASPECT = 3.0 / 4.0


def world_card(seed, card="family"):
    """The world card of a seed: what every scenario of that seed shares.

    Parameters
    ----------
    seed : int or None
        Root seed of the world (>= 0); not used by ``card="paper"`` (may be None there).
    card : {"family", "paper"}
        Draw the world from the family, or take the paper's.

    Returns
    -------
    card : dict
        JSON-ready: ``card`` (the name), ``seed``, ``genres`` (per genre ``beats``,
        ``key_poses`` per group, ``hold_share``, ``bpm``, ``tempo_spread``, ``drift``,
        ``style`` and ``figure_seed``, None for the paper's designed figure),
        ``unknown`` (``style``, ``bpm``; None for the paper's rock-or-waltz draw), ``rig``
        (make_rig keyword arguments, None for the preset's rig) and ``dancer``.

    Raises
    ------
    InputError
        An unknown card, or a family card without a valid seed.
    """
    if card == "paper":
        return _paper(seed)
    if card != "family":
        raise InputError(f"card {card!r} not one of {', '.join(CARDS)}")
    if seed is None or int(seed) != seed or seed < 0:
        raise InputError(f"card 'family' needs a whole seed >= 0, got {seed!r}")
    genre_rng, unknown_rng, rig_rng = np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(FAMILY_KEY,))).spawn(3)
    drawn = {
        "card": "family", "seed": int(seed),
        "genres": {g: _draw_genre(g, r) for g, r in zip(GENRES, genre_rng.spawn(len(GENRES)),
                                                        strict=True)},
        "unknown": {"style": str(unknown_rng.choice(music.UNKNOWN_STYLES)),
                    "bpm": float(unknown_rng.uniform(*TEMPO_BPM))},
        "rig": _draw_rig(rig_rng),
        "dancer": "family",
    }
    return check_card(drawn)


def _paper(seed):
    genres = {}
    for genre in GENRES:
        beats, counts = choreography.PAPER_FIGURES[genre]
        genres[genre] = {"beats": beats, "key_poses": dict(counts),
                         "hold_share": figures.DWELL, "bpm": music.GENRES[genre]["bpm"],
                         "tempo_spread": TEMPO_SPREAD, "drift": 0.0, "style": None,
                         "figure_seed": None}
    return check_card({"card": "paper", "seed": None if seed is None else int(seed),
                       "genres": genres, "unknown": {"style": None, "bpm": None},
                       "rig": None, "dancer": "default"})


def _draw_genre(genre, rng):
    """One genre's figure and music: see the module docstring for the family."""
    beats = int(rng.choice(BEATS_PER_FIGURE))
    lo = max(TEMPO_BPM[0], 60.0 * beats / REPETITION_S[1])
    hi = min(TEMPO_BPM[1], 60.0 * beats / REPETITION_S[0])
    bpm = float(rng.uniform(lo, hi))
    repetition_s = 60.0 * beats / bpm
    most = int(min(KEY_POSES[1], np.floor(repetition_s / MIN_KEY_SPACING_S + 1e-9)))
    key_poses = {g: int(rng.integers(KEY_POSES[0], most + 1)) for g in GROUPS}
    hold = 0.0 if rng.random() < NO_HOLD_PROBABILITY else float(rng.uniform(*HOLD_SHARE))
    drift = 0.0 if rng.random() < NO_DRIFT_PROBABILITY else float(rng.uniform(*DRIFT_DEPTH))
    style_rng, figure_rng = rng.spawn(2)
    return {"beats": beats, "key_poses": key_poses, "hold_share": hold, "bpm": bpm,
            "tempo_spread": TEMPO_SPREAD, "drift": drift,
            "style": music.draw_style(genre, style_rng),
            "figure_seed": int(figure_rng.integers(2**31))}


def min_fov_deg(radius_m, height_m, view_radius_m=VIEW_RADIUS_M):
    """The narrowest horizontal field of view that shows the view cylinder (4:3 image).

    The camera stands at ``(radius_m, 0, height_m)`` aimed at
    :data:`synth_data.rig.DEFAULT_TARGET` (the cylinder is symmetric about the vertical
    axis, so the azimuth does not matter). Points on the cylinder's bottom and top rims are
    taken into the camera frame; the field of view must hold the largest ``|x / z|`` and
    ``|y / z| / (3 / 4)`` within :data:`VIEW_MARGIN` of its half-width.

    Parameters
    ----------
    radius_m, height_m : float
        Camera distance from the vertical axis and height (m).
    view_radius_m : float
        Radius of the view cylinder (m); wider for a dancer who travels
        (:mod:`synth_data.turns`).

    Returns
    -------
    fov_deg : float
    """
    position = np.array([radius_m, 0.0, height_m])
    R = rig.look_at(position, rig.DEFAULT_TARGET)
    a = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    rim = np.column_stack([view_radius_m * np.cos(a), view_radius_m * np.sin(a),
                           np.zeros_like(a)])
    points = np.concatenate([rim, rim + [0.0, 0.0, VIEW_TOP_M]]) - position
    cam = points @ R.T
    if np.any(cam[:, 2] <= 0):  # part of the cylinder behind the camera: no view shows it
        return 180.0
    tan_half = max(np.abs(cam[:, 0] / cam[:, 2]).max(),
                   np.abs(cam[:, 1] / cam[:, 2]).max() / _ASPECT) / VIEW_MARGIN
    return float(np.rad2deg(2 * np.arctan(tan_half)))


def _draw_camera(rng):
    """Distance, height and field of view of one camera of the family."""
    radius, height = float(rng.uniform(*CAMERA_RADIUS_M)), float(rng.uniform(*CAMERA_HEIGHT_M))
    narrowest = max(CAMERA_FOV_DEG[0], min_fov_deg(radius, height))
    if narrowest > CAMERA_FOV_DEG[1]:  # only if the family's ranges are edited apart
        raise InputError(f"a camera {radius:.2f} m away at {height:.2f} m needs a field of "
                         f"view of {narrowest:.1f} degrees to see the view cylinder; "
                         f"CAMERA_FOV_DEG allows {CAMERA_FOV_DEG[0]:g}-{CAMERA_FOV_DEG[1]:g}")
    return radius, height, float(rng.uniform(narrowest, CAMERA_FOV_DEG[1]))


def _draw_rig(rng):
    """A rig of the family as :func:`synth_data.rig.make_rig` keyword arguments."""
    n = int(rng.integers(N_CAMERAS[0], N_CAMERAS[1] + 1))
    radius, heights, fov = (list(v) for v in zip(*(_draw_camera(rng) for _ in range(n)),
                                                 strict=True))
    spacing = 360.0 / n
    azimuths = (rng.uniform(0.0, 360.0) + spacing * np.arange(n)
                + rng.uniform(-AZIMUTH_JITTER, AZIMUTH_JITTER, size=n) * spacing) % 360.0
    return {"n_cameras": n, "radius_m": radius, "heights_m": heights, "fov_deg": fov,
            "azimuths_deg": azimuths.tolist()}


# ---------------------------------------------------------------- validation
def _within(name, value, allowed):
    lo, hi = allowed
    if not (isinstance(value, (int, float)) and lo <= value <= hi):
        raise InputError(f"card {name}={value!r} outside its allowed range {lo:g}-{hi:g}")


def check_card(card):
    """Check a world card against the family's ranges and return it.

    Every drawn value must lie in its family range; the paper's card lies in them too.

    Parameters
    ----------
    card : dict
        A card as :func:`world_card` returns it.

    Returns
    -------
    card : dict
        The same card.

    Raises
    ------
    InputError
        Naming the first parameter out of its range (dotted, e.g. ``salsa.beats``) and
        the allowed range.
    """
    if not isinstance(card, dict):
        raise InputError(f"a world card is a dict, got {type(card).__name__}")
    missing = sorted({"card", "genres", "unknown", "rig", "dancer"} - set(card))
    if missing:
        raise InputError(f"world card without {missing}")
    if card["card"] not in CARDS:
        raise InputError(f"card {card['card']!r} not one of {', '.join(CARDS)}")
    if card["dancer"] not in DANCERS:
        raise InputError(f"card dancer={card['dancer']!r} not one of {', '.join(DANCERS)}")
    for genre in GENRES:
        _check_genre(genre, card["genres"].get(genre))
    style = card["unknown"]["style"]
    if style is not None and style not in music.UNKNOWN_STYLES:
        raise InputError(f"card unknown.style={style!r} not one of "
                         f"{', '.join(music.UNKNOWN_STYLES)}")
    if card["unknown"]["bpm"] is not None:
        _within("unknown.bpm", card["unknown"]["bpm"], TEMPO_BPM)
    if card["rig"] is not None:
        _check_rig(card["rig"])
    return card


def _check_genre(genre, entry):
    if not isinstance(entry, dict):
        raise InputError(f"card has no figure for genre {genre!r}")
    if entry["beats"] not in BEATS_PER_FIGURE:
        raise InputError(f"card {genre}.beats={entry['beats']!r} not one of "
                         f"{', '.join(map(str, BEATS_PER_FIGURE))}")
    _within(f"{genre}.bpm", entry["bpm"], TEMPO_BPM)
    repetition_s = 60.0 * entry["beats"] / entry["bpm"]
    _within(f"{genre}.repetition_s (beats * 60 / bpm)", repetition_s, REPETITION_S)
    for group in GROUPS:
        k = entry["key_poses"].get(group)
        if not isinstance(k, int) or not KEY_POSES[0] <= k <= KEY_POSES[1]:
            raise InputError(f"card {genre}.key_poses.{group}={k!r} outside its allowed "
                             f"range {KEY_POSES[0]}-{KEY_POSES[1]}")
        spacing = repetition_s / k
        if spacing < MIN_KEY_SPACING_S - 1e-9:
            raise InputError(f"card {genre}.key_poses.{group}={k}: key poses {spacing:.3f} s "
                             f"apart at {entry['bpm']:g} BPM, allowed >= {MIN_KEY_SPACING_S} s")
    _within(f"{genre}.hold_share", entry["hold_share"], HOLD_SHARE)
    _within(f"{genre}.tempo_spread", entry["tempo_spread"], (0.0, TEMPO_SPREAD))
    _within(f"{genre}.drift", entry["drift"], DRIFT_DEPTH)


def _check_rig(rig):
    n = rig.get("n_cameras")
    if not isinstance(n, int) or not N_CAMERAS[0] <= n <= N_CAMERAS[1]:
        raise InputError(f"card rig.n_cameras={n!r} outside its allowed range "
                         f"{N_CAMERAS[0]}-{N_CAMERAS[1]}")
    for key, allowed in (("radius_m", CAMERA_RADIUS_M), ("heights_m", CAMERA_HEIGHT_M),
                         ("fov_deg", CAMERA_FOV_DEG), ("azimuths_deg", (0.0, 360.0))):
        values = rig.get(key)
        if values is None or len(values) != n:
            raise InputError(f"card rig.{key}: expected {n} values (one per camera), got "
                             f"{values!r}")
        for i, v in enumerate(values):
            _within(f"rig.{key}[{i}]", v, allowed)
