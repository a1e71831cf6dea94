"""The world's dance figures: the paper's two designed ones and the family's procedural ones.

Key poses are samples of a designed choreography, a smooth periodic curve per DoF over
the figure's beats (units: metres and radians, DoF order of the body):

- **salsa** (basic step "on 1"): left forward on 1, replace on 2, close on 3, pause on 4,
  right back on 5, replace on 6, close on 7, pause on 8; the body follows the weight
  foot (a few centimetres), the pelvis rolls and twists towards it (Cuban hip motion);
  arms held in a bent dance frame swing against the steps, the right arm styles a
  raise on 5-7.
- **belly** (hip circle with a knee shimmy): one hip circle per figure (pelvis shift,
  roll and tilt), knees alternating (each bends once per beat), arms raised sideways in waves
  (shoulder and elbow in opposite phase on the two sides).

Figures of the world family (card ``family``, :func:`family_figure`) are procedural:
any beats and key-pose counts, key poses sampled from random smooth periodic curves
around a dance posture, built like the designs above (the weight moves between the feet
and the knee of the free leg bends, the feet step forward and back, the pelvis shifts,
rolls and twists with the weight, both arms swing, raise and bend), all amplitudes
drawn within ranges that stay well inside the joint limits (:data:`FAMILY_POSTURE`). A
group's curves have ``K_g // 3`` harmonics per figure (at least 1, at most
:data:`MAX_HARMONICS`), so the key poses sample even the fastest of them at least three
times per period: neighbouring key poses differ, and the motion between them is smooth.

This module offers

- :func:`default_figure`, :data:`FIGURE_GENRES`, :data:`PAPER_FIGURES` -- the paper's
  figure of each genre;
- :func:`family_figure` -- a procedural figure from a world card's genre entry
  (:mod:`synth_data.family`), and :func:`card_figure`, either one as the card says;
- :func:`figure_from_design` -- key poses sampled from design curves.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.interpolate import CubicSpline

from synth_data.errors import InputError
from synth_data.figures import DWELL, Figure
from synth_data.skeleton import GROUPS


def _plateau(b, up, down, beats):
    """1 from the end of the ``up`` ramp to the start of the ``down`` ramp (beats), else 0.

    The ramps are smoothsteps (C1); ``down`` lies within one period after ``up``.
    """
    def smoothstep(u):
        u = np.clip(u, 0.0, 1.0)
        return u * u * (3.0 - 2.0 * u)
    x = (np.asarray(b, dtype=float) - up[0]) % beats + up[0]
    return (smoothstep((x - up[0]) / (up[1] - up[0]))
            - smoothstep((x - down[0]) / (down[1] - down[0])))


def _bump(b, centre, half_width, beats):
    """Raised-cosine bump of height 1 at ``centre`` (beats), periodic in ``beats``."""
    d = (np.asarray(b, dtype=float) - centre + beats / 2) % beats - beats / 2
    return np.where(np.abs(d) < half_width, 0.5 * (1.0 + np.cos(np.pi * d / half_width)), 0.0)


def _periodic(values, b, beats):
    """Periodic cubic spline through ``values`` at beats ``0 .. len(values) - 1``."""
    x = np.arange(len(values) + 1, dtype=float) * beats / len(values)
    return CubicSpline(x, np.append(values, values[0]), bc_type="periodic")(np.asarray(b) % beats)


def _salsa_design(b):
    """Salsa basic step with arm styling: DoF name -> values at beats ``b`` (0 .. 8)."""
    B = 8
    fwd_l = 0.22 * _plateau(b, (-0.5, 0.0), (1.5, 2.0), B)     # left foot forward on 1-2
    fwd_r = -0.20 * _plateau(b, (3.5, 4.0), (5.5, 6.0), B)     # right foot back on 5-6
    w_l = _periodic([1, 0, 1, 1, 0, 1, 0, 0], b, B)           # weight on the left foot
    lift_l = _bump(b, -0.25, 0.45, B) + _bump(b, 1.75, 0.45, B)
    lift_r = _bump(b, 3.75, 0.45, B) + _bump(b, 5.75, 0.45, B)
    knee_l = 0.12 + 0.22 * (1.0 - w_l) + 0.25 * lift_l
    knee_r = 0.12 + 0.22 * w_l + 0.25 * lift_r
    side = 2.0 * w_l - 1.0                                     # +1 weight left, -1 right
    raise_r = _plateau(b, (3.4, 4.8), (6.0, 7.4), B)           # right-arm styling on 5-7
    swing = np.sin(2 * np.pi * b / B)
    return {
        "root_tx": 0.6 * (w_l * fwd_l + (1.0 - w_l) * fwd_r),
        "root_ty": 0.03 * side,
        "root_rx": 0.07 * side, "root_ry": 0.05 + 0.03 * fwd_l / 0.22,
        "root_rz": 0.10 * side,
        "l_hip_rx": 0.03 + 0.02 * side, "l_hip_ry": -np.arcsin(fwd_l / 0.85) - 0.5 * knee_l,
        "l_hip_rz": 0.10 + 0.05 * side, "l_knee": knee_l,
        "r_hip_rx": -0.03 + 0.02 * side, "r_hip_ry": -np.arcsin(fwd_r / 0.85) - 0.5 * knee_r,
        "r_hip_rz": -0.10 + 0.05 * side, "r_knee": knee_r,
        "l_shoulder_rx": 0.30 + 0.10 * swing, "l_shoulder_ry": -0.40 + 0.15 * side,
        "l_shoulder_rz": 0.20 * np.sin(4 * np.pi * b / B), "l_elbow": 1.40 - 0.15 * side,
        "r_shoulder_rx": -0.30 + 0.10 * swing - 1.00 * raise_r,
        "r_shoulder_ry": -0.40 - 0.15 * side - 0.30 * raise_r,
        "r_shoulder_rz": -0.20 * np.sin(4 * np.pi * b / B) - 0.40 * raise_r,
        "r_elbow": 1.40 + 0.15 * side - 0.70 * raise_r,
    }


def _belly_design(b):
    """Belly dance hip circle, knee shimmy and arm waves: DoF name -> values at beats (0 .. 3)."""
    p = 2 * np.pi * np.asarray(b, dtype=float) / 3.0           # one circle per figure
    shimmy = np.cos(3 * p)                                    # knees alternate twice a beat
    wave = 2 * p                                              # two arm waves per figure
    knee_l, knee_r = 0.28 + 0.14 * shimmy, 0.28 - 0.14 * shimmy
    return {
        "root_tx": 0.03 * np.cos(p), "root_ty": 0.05 * np.sin(p),
        "root_rx": 0.09 * np.sin(p), "root_ry": 0.04 - 0.06 * np.cos(p),
        "root_rz": 0.06 * np.sin(p + 0.5),
        "l_hip_rx": 0.04, "l_hip_ry": -0.5 * knee_l, "l_hip_rz": 0.05, "l_knee": knee_l,
        "r_hip_rx": -0.04, "r_hip_ry": -0.5 * knee_r, "r_hip_rz": -0.05, "r_knee": knee_r,
        "l_shoulder_rx": 1.25 + 0.25 * np.sin(wave), "l_shoulder_ry": -0.25,
        "l_shoulder_rz": 0.35 * np.sin(wave - np.pi / 2),
        "l_elbow": 0.55 + 0.30 * np.sin(wave + np.pi / 2),
        "r_shoulder_rx": -1.25 - 0.25 * np.sin(wave + np.pi), "r_shoulder_ry": -0.25,
        "r_shoulder_rz": -0.35 * np.sin(wave + np.pi / 2),
        "r_elbow": 0.55 + 0.30 * np.sin(wave - np.pi / 2),
    }


def figure_from_design(name, genre, beats, design, counts, body, hold_share=DWELL):
    """A :class:`~synth_data.figures.Figure` whose key poses sample design curves.

    Parameters
    ----------
    name, genre : str
    beats : int
        Beats per repetition.
    design : callable
        ``design(b)`` -> ``{dof name: values at beats b}``; DoF it leaves out stay at rest.
    counts : dict
        Key poses per group (integers >= 2), key ``k`` at beat ``k * beats / K_g``.
    body : synth_data.skeleton.Skeleton
        The subject; key poses are clipped to its joint limits.
    hold_share : float
        Share of every key interval the key poses are held.

    Returns
    -------
    figure : Figure
    """
    key_poses = {}
    for group in GROUPS:
        k = counts[group]
        if int(k) != k or k < 2:
            raise InputError(f"figure {name!r}: group {group!r} needs an integer number of "
                             f"key poses >= 2, got {k}")
        values = design(np.arange(k) * beats / k)
        idx = body.group_indices(group)
        rest = body.rest_pose()
        pose = np.empty((k, len(idx)))
        for j, i in enumerate(idx):
            pose[:, j] = np.broadcast_to(values.get(body.dof_names[i], rest[i]), (k,))
        key_poses[group] = np.clip(pose, body.lower[idx], body.upper[idx])
    return Figure(name, genre, beats, key_poses, float(hold_share))


#: Beats, design and default key-pose counts (the paper's) of each genre's figure.
_FIGURES = {
    "salsa": (8, _salsa_design, {"lower": 13, "upper": 12, "torso": 14}),
    "belly": (3, _belly_design, {"lower": 6, "upper": 8, "torso": 5}),
}
#: Genres that have a figure.
FIGURE_GENRES = tuple(_FIGURES)
#: The paper's figures: beats and key poses per group of each genre.
PAPER_FIGURES = {g: (beats, dict(counts)) for g, (beats, _, counts) in _FIGURES.items()}


def default_figure(genre, body, **counts):
    """The figure of a genre: salsa basic step (8 beats) or belly hip circle (3 beats).

    Parameters
    ----------
    genre : {"salsa", "belly"}
    body : synth_data.skeleton.Skeleton
        The subject; DoF the design does not move stay at the rest pose.
    **counts : int
        Key poses per group (``lower``, ``upper``, ``torso``) overriding the paper's.

    Returns
    -------
    figure : Figure
        Named after its genre.
    """
    if genre not in _FIGURES:
        raise InputError(f"no dance figure for genre {genre!r}; known: "
                         f"{', '.join(FIGURE_GENRES)}")
    beats, design, defaults = _FIGURES[genre]
    unknown = set(counts) - set(GROUPS)
    if unknown:
        raise InputError(f"figure {genre!r}: unknown groups {sorted(unknown)}; known: {GROUPS}")
    return figure_from_design(genre, genre, beats, design, {**defaults, **counts}, body)


#: Ranges (uniform) of the family's dance posture and movement amplitudes: rad, and m
#: for steps and root translations (``*_m``). ``X_base`` is the mean of a DoF over the
#: figure and ``X`` the amplitude of its curve around it; arm values are for the left
#: side (the right arm's rotations are mirrored, its curves its own).
FAMILY_POSTURE = {
    "step_m": (0.05, 0.22), "knee_base": (0.05, 0.25), "knee_bend": (0.15, 0.45),
    "hip_abduction": (0.0, 0.08), "hip_turn": (0.0, 0.12),
    "shift_m": (0.01, 0.05), "travel_m": (0.0, 0.06), "roll": (0.02, 0.10),
    "tilt_base": (-0.02, 0.08), "tilt": (0.0, 0.06), "twist": (0.03, 0.20),
    "arm_raise_base": (0.25, 1.4), "arm_raise": (0.15, 0.6),
    "arm_forward_base": (-0.9, 0.0), "arm_forward": (0.1, 0.6), "arm_turn": (0.0, 0.4),
    "elbow_base": (0.4, 1.6), "elbow": (0.2, 0.7),
}
#: Least sideways raise of a family figure's arms (rad; 0 hangs the arm along the trunk).
MIN_ARM_RAISE = 0.1
#: Most harmonics per figure of a family figure's curves.
MAX_HARMONICS = 4
#: Leg length the step sizes are converted to hip angles with (m).
_LEG_M = 0.85


class _Waves:
    """Random smooth periodic curves over a figure: ``curve(group)`` -> ``f(b)`` in [-1, 1].

    Each curve is a sum of cosines with harmonics ``1 .. H_g`` of the figure period,
    amplitudes uniform on [0.3, 1] divided by the harmonic number, random phases, shifted
    and scaled so that it spans exactly [-1, 1] over a period.
    """

    def __init__(self, beats, counts, rng):
        self.beats, self.rng = beats, rng
        self.harmonics = {g: int(np.clip(counts[g] // 3, 1, MAX_HARMONICS)) for g in GROUPS}

    def curve(self, group):
        h = np.arange(1, self.harmonics[group] + 1)
        amp = self.rng.uniform(0.3, 1.0, size=len(h)) / h
        phase = self.rng.uniform(0.0, 2 * np.pi, size=len(h))
        grid = self._eval(np.linspace(0.0, self.beats, 256, endpoint=False), h, amp, phase)
        mid, half = (grid.max() + grid.min()) / 2, (grid.max() - grid.min()) / 2
        return lambda b: (self._eval(b, h, amp, phase) - mid) / half

    def _eval(self, b, h, amp, phase):
        x = 2 * np.pi * np.asarray(b, dtype=float)[..., None] * h / self.beats
        return (amp * np.cos(x + phase)).sum(axis=-1)


def _family_design(beats, counts, rng):
    """A procedural figure: DoF name -> values at beats ``b``, drawn from ``rng``."""
    waves = _Waves(beats, counts, rng)

    def draw(key):
        return float(rng.uniform(*FAMILY_POSTURE[key]))

    weight = waves.curve("lower")                     # weight share on the left foot, 2w - 1
    steps = {side: (draw("step_m"), waves.curve("lower")) for side in "lr"}
    knee_base, knee_bend = draw("knee_base"), draw("knee_bend")
    hip = {side: (draw("hip_abduction"), draw("hip_turn"), waves.curve("lower"))
           for side in "lr"}
    torso = {"shift": draw("shift_m"), "travel": (draw("travel_m"), waves.curve("torso")),
             "roll": (draw("roll"), waves.curve("torso")),
             "tilt": (draw("tilt_base"), draw("tilt"), waves.curve("torso")),
             "twist": (draw("twist"), waves.curve("torso"))}
    arms = {side: {k: (draw(f"{k}_base") if f"{k}_base" in FAMILY_POSTURE else 0.0, draw(k),
                       waves.curve("upper"))
                   for k in ("arm_raise", "arm_forward", "arm_turn", "elbow")}
            for side in "lr"}
    for arm in arms.values():  # the arm never swings in through the trunk
        base, amp, curve = arm["arm_raise"]
        arm["arm_raise"] = (base, min(amp, base - MIN_ARM_RAISE), curve)

    def design(b):
        side = weight(b)                              # +1 weight on the left foot, -1 right
        w_l = 0.5 * (1.0 + side)
        fwd = {s: amp * curve(b) for s, (amp, curve) in steps.items()}
        knee = {"l": knee_base + knee_bend * (1.0 - w_l), "r": knee_base + knee_bend * w_l}
        out = {"root_tx": 0.6 * (w_l * fwd["l"] + (1.0 - w_l) * fwd["r"])
               + torso["travel"][0] * torso["travel"][1](b),
               "root_ty": torso["shift"] * side,
               "root_rx": torso["roll"][0] * (0.6 * side + 0.4 * torso["roll"][1](b)),
               "root_ry": torso["tilt"][0] + torso["tilt"][1] * torso["tilt"][2](b),
               "root_rz": torso["twist"][0] * torso["twist"][1](b)}
        for s, sign in (("l", 1.0), ("r", -1.0)):
            abduction, turn, turn_curve = hip[s]
            out[f"{s}_hip_rx"] = sign * 0.03 + abduction * side
            out[f"{s}_hip_ry"] = -np.arcsin(fwd[s] / _LEG_M) - 0.5 * knee[s]
            out[f"{s}_hip_rz"] = sign * (0.05 + turn * turn_curve(b))
            out[f"{s}_knee"] = knee[s]
            arm = {k: base + amp * curve(b) for k, (base, amp, curve) in arms[s].items()}
            out[f"{s}_shoulder_rx"] = sign * arm["arm_raise"]
            out[f"{s}_shoulder_ry"] = arm["arm_forward"]
            out[f"{s}_shoulder_rz"] = sign * arm["arm_turn"]
            out[f"{s}_elbow"] = arm["elbow"]
        return out

    return design


def family_figure(genre, entry, body):
    """A procedural figure of the world family, from a world card's genre entry.

    Parameters
    ----------
    genre : str
        Name and genre of the figure.
    entry : dict
        The card's entry of the genre (:func:`synth_data.family.world_card`): ``beats``,
        ``key_poses`` (per group), ``hold_share`` and ``figure_seed``, the seed of the
        key poses (the same entry gives the same figure on every body).
    body : synth_data.skeleton.Skeleton
        The subject; key poses are clipped to its joint limits.

    Returns
    -------
    figure : Figure
    """
    rng = np.random.default_rng(entry["figure_seed"])
    design = _family_design(entry["beats"], entry["key_poses"], rng)
    return figure_from_design(genre, genre, entry["beats"], design, entry["key_poses"], body,
                   entry["hold_share"])


def card_figure(genre, entry, body):
    """The figure a card's genre entry describes: the paper's design or a family figure.

    Parameters
    ----------
    genre : {"salsa", "belly"}
    entry : dict
        The card's genre entry; ``figure_seed`` None means the paper's designed figure
        with the entry's key-pose counts.
    body : synth_data.skeleton.Skeleton

    Returns
    -------
    figure : Figure
    """
    if entry["figure_seed"] is not None:
        return family_figure(genre, entry, body)
    figure = default_figure(genre, body, **entry["key_poses"])
    if entry["beats"] != figure.beats:
        raise InputError(f"card {genre}.beats={entry['beats']}: the paper's designed "
                         f"{genre} figure has {figure.beats} beats")
    return replace(figure, hold_share=float(entry["hold_share"]))
