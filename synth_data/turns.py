"""Dancers who turn and travel: turning figures, a path across the floor, a seamless root.

Real dancers turn: salsa *vueltas* (quarter, half and full turns), a belly-dance spin of
720 degrees. A world card may carry a ``turns`` entry (absent: nobody turns, the world as
before) with three settings:

- ``turn_share`` -- the probability that a repetition of the figure turns (0: none);
- ``max_turn_rate`` -- the fastest the dancer turns (turns/s), drawn uniformly on
  :data:`MAX_TURN_RATE` from the card's seed;
- ``travel_m`` -- how far the dancer travels from the volume centre (m), drawn uniformly
  on :data:`TRAVEL_M` from the card's seed and capped so that every camera still sees the
  widened view cylinder (:func:`travel_cap_m`).

A turning repetition turns by one of :data:`TURNS` (turns) that fits into the repetition
at the fastest tempo, over a smoothstep ramp whose peak rate is ``max_turn_rate``; the
direction is drawn while the dancer faces the start, and afterwards always turns back
towards it, so the yaw stays within two full turns of the start. The key poses of the
figure go on throughout: the whole figure is rotated about the vertical through the
root, and its steps are rotated with it. The root travels a figure-of-eight (a Lissajous
curve, :func:`travel_path`) of half-width ``travel_m`` around the volume centre at most
:data:`TRAVEL_SPEED_M_S`.

The root's rotation is an exponential map, which is singular on the shells
``|v| = 2 pi k`` (Grassia 1998, "Practical parameterization of rotations using the
exponential map", J. Graphics Tools 3(3)). :func:`seamless_rotvec` keeps it continuous
from frame to frame (of the representatives ``(theta + 2 pi k) axis`` of each rotation it
takes the one nearest the previous frame) as long as that representative lies in the
body's box limits, and re-normalises by one full turn (Grassia's rule) where it would
leave them. A turning dancer's body has its root yaw limits widened to
:data:`ROOT_YAW_LIMIT` (:func:`turning_body_spec`), so the yaw runs on past +-pi.

This module offers :func:`draw_settings`, :func:`with_turns`, :func:`travel_cap_m`,
:func:`turning_body_spec`, :func:`turn_schedule`, :func:`travel_path`,
:func:`seamless_rotvec` and :func:`turn_dance`.
"""

from __future__ import annotations

import copy
import inspect

import numpy as np
from scipy.spatial.transform import Rotation

from synth_data import family, rig
from synth_data.errors import InputError

#: Turns of a turning repetition: quarter, half, full and a 720-degree spin.
TURNS = (0.25, 0.5, 1.0, 2.0)
#: Range of the fastest turn rate (turns/s) a card draws.
MAX_TURN_RATE = (0.5, 2.0)
#: Range of the travel half-width (m) a card draws.
TRAVEL_M = (0.0, 1.5)
#: Fastest travel across the floor (m/s), a walking pace.
TRAVEL_SPEED_M_S = 0.5
#: Peak over mean rate of a smoothstep ramp.
_RAMP_PEAK = 1.5
#: Spawn index (under the card's stream) of the turn settings.
_TURNS_CHILD = 3
#: Box limit of the root exp-map's yaw component of a turning dancer (rad).
ROOT_YAW_LIMIT = 4 * np.pi
_ROOT_ROT = ("root_rx", "root_ry", "root_rz")


def _smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def draw_settings(card, turn_share, *, max_turn_rate=None, travel_m=None):
    """A card's turn settings: the given ones, the rest drawn from the card's seed.

    Parameters
    ----------
    card : dict
        A world card (:func:`synth_data.family.world_card`).
    turn_share : float
        Share of repetitions that turn, in [0, 1].
    max_turn_rate, travel_m : float, optional
        Override the drawn values (turns/s within :data:`MAX_TURN_RATE`, m within
        :data:`TRAVEL_M`); an overridden travel is capped like a drawn one.

    Returns
    -------
    settings : dict
        ``turn_share``, ``max_turn_rate``, ``travel_m`` (capped) and ``travel_cap_m``.
    """
    _check("turn_share", turn_share, (0.0, 1.0))
    seed = 0 if card.get("seed") is None else int(card["seed"])  # a card built without one
    rng = np.random.default_rng(np.random.SeedSequence(
        seed, spawn_key=(family.FAMILY_KEY, _TURNS_CHILD)))
    drawn_rate, drawn_travel = rng.uniform(*MAX_TURN_RATE), rng.uniform(*TRAVEL_M)
    rate = drawn_rate if max_turn_rate is None else max_turn_rate
    travel = drawn_travel if travel_m is None else travel_m
    _check("max_turn_rate", rate, MAX_TURN_RATE)
    _check("travel_m", travel, TRAVEL_M)
    cap = travel_cap_m(card["rig"])
    return {"turn_share": float(turn_share), "max_turn_rate": float(rate),
            "travel_m": float(min(travel, cap)), "travel_cap_m": float(cap)}


def _check(name, value, allowed):
    if not (isinstance(value, (int, float)) and allowed[0] <= value <= allowed[1]):
        raise InputError(f"option {name}={value!r}: expected a number within "
                         f"{allowed[0]:g}-{allowed[1]:g}")


def _preset_rig():
    """Distance, heights and field of view of :func:`synth_data.rig.make_rig`'s defaults."""
    defaults = inspect.signature(rig.make_rig).parameters
    return (defaults["radius_m"].default, defaults["heights_m"].default,
            defaults["fov_deg"].default)


def _cameras(card_rig):
    """``(radius, height, widest allowed fov)`` per camera of a card's rig (None: preset)."""
    if card_rig is None:
        radius, heights, fov = _preset_rig()
        return [(radius, h, fov) for h in heights]
    return [(r, h, family.CAMERA_FOV_DEG[1])
            for r, h in zip(card_rig["radius_m"], card_rig["heights_m"], strict=True)]


def travel_cap_m(card_rig):
    """The farthest the root may travel so that every camera can show the whole dancer.

    The view cylinder (:data:`synth_data.family.VIEW_RADIUS_M`) widened by the travel must
    fit in every camera's field of view: a family rig's camera may widen its field of view
    up to :data:`synth_data.family.CAMERA_FOV_DEG`'s upper end; the preset's rig (None)
    keeps its own. Found by bisection (the needed field of view grows with the radius).

    Parameters
    ----------
    card_rig : dict or None
        The card's ``rig`` entry.

    Returns
    -------
    travel_m : float
        Within :data:`TRAVEL_M`.
    """
    cameras = _cameras(card_rig)

    def fits(travel):
        return all(family.min_fov_deg(r, h, family.VIEW_RADIUS_M + travel) <= widest
                   for r, h, widest in cameras)

    lo, hi = TRAVEL_M
    if fits(hi):
        return hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def with_turns(card, settings):
    """A copy of a card with its ``turns`` entry and the rig widened to show the travel.

    Each camera of a family rig gets at least the field of view that shows the view
    cylinder widened by ``travel_m``; the preset's rig (None) is kept (the travel is
    capped to what it shows).
    """
    out = copy.deepcopy(card)
    out["turns"] = dict(settings)
    if out["rig"] is not None:
        radius = family.VIEW_RADIUS_M + settings["travel_m"]
        out["rig"]["fov_deg"] = [
            max(f, min(family.CAMERA_FOV_DEG[1], family.min_fov_deg(r, h, radius)))
            for r, h, f in zip(out["rig"]["radius_m"], out["rig"]["heights_m"],
                               out["rig"]["fov_deg"], strict=True)]
    return family.check_card(out)


def turning_body_spec(spec):
    """A copy of a ``body.json`` dict whose root yaw limits are +-:data:`ROOT_YAW_LIMIT`."""
    out = copy.deepcopy(spec)
    for dof in out["dofs"]:
        if dof["name"] == "root_rz":
            dof["limits"] = [-ROOT_YAW_LIMIT, ROOT_YAW_LIMIT]
    return out


def turn_schedule(settings, beats, n_repetitions, bpm_max, rng):
    """The turns of a take: ``(start_beat, end_beat, turns)`` with signed turns.

    Repetition ``r`` (0 .. n_repetitions - 1) turns with probability ``turn_share``, by
    one of the :data:`TURNS` whose ramp (peak rate ``max_turn_rate`` at ``bpm_max``)
    fits into its ``beats``, starting at a uniform beat of those that let it end within
    the repetition. See the module docstring for the direction.
    """
    out, yaw = [], 0.0
    beats_per_s = bpm_max / 60.0
    for r in range(int(n_repetitions)):
        if not rng.random() < settings["turn_share"]:
            continue
        length = {t: _RAMP_PEAK * t / settings["max_turn_rate"] * beats_per_s for t in TURNS}
        fitting = [t for t in TURNS if length[t] <= beats]
        if not fitting:
            continue
        turns = float(rng.choice(fitting))
        sign = (1.0 if rng.random() < 0.5 else -1.0) if yaw == 0.0 else -np.sign(yaw)
        start = r * beats + rng.uniform(0.0, beats - length[turns])
        out.append((float(start), float(start + length[turns]), float(sign * turns)))
        yaw += sign * turns
    return out


def yaw_at(schedule, beat_phase):
    """The turning yaw (rad, continuous) at beat phases: the sum of the schedule's ramps."""
    b = np.asarray(beat_phase, dtype=float)
    yaw = np.zeros_like(b)
    for start, end, turns in schedule:
        yaw += 2 * np.pi * turns * _smoothstep((b - start) / (end - start))
    return yaw


def travel_path(travel_m, times, rng):
    """A figure-of-eight across the floor: ``(T, 2)`` offsets (m) within ``travel_m``.

    ``travel_m (sin(w t + a), sin(2 w t + b)) / sqrt(2)``, random phases, ``w`` the
    fastest that keeps the speed within :data:`TRAVEL_SPEED_M_S`.
    """
    a, b = rng.uniform(0.0, 2 * np.pi, size=2)
    times = np.asarray(times, dtype=float)
    if travel_m == 0.0:
        return np.zeros((len(times), 2))
    w = TRAVEL_SPEED_M_S * np.sqrt(2.0) / (travel_m * np.sqrt(5.0))
    return travel_m / np.sqrt(2.0) * np.column_stack([np.sin(w * times + a),
                                                      np.sin(2 * w * times + b)])


def seamless_rotvec(rotations, lower, upper):
    """Exponential maps of rotations, continuous where the box limits allow.

    Of the representatives ``(theta + 2 pi k) axis`` (k = -2 .. 2) of each rotation, the
    one nearest the previous frame's within ``[lower, upper]``; the principal one (|v| <=
    pi) when none lies within (Grassia 1998, re-normalisation by a full turn).

    Parameters
    ----------
    rotations : scipy.spatial.transform.Rotation
        T rotations.
    lower, upper : np.ndarray [shape=(3,)]
        Box limits of the three components.

    Returns
    -------
    rotvec : np.ndarray [shape=(T, 3)]
    """
    principal = rotations.as_rotvec().reshape(-1, 3)
    theta = np.linalg.norm(principal, axis=1)
    axis = np.where(theta[:, None] > 1e-12, principal / np.maximum(theta, 1e-12)[:, None],
                    [0.0, 0.0, 1.0])
    k = np.arange(-2, 3)
    candidates = axis[:, None, :] * (theta[:, None] + 2 * np.pi * k)[:, :, None]
    inside = np.all((candidates >= lower) & (candidates <= upper), axis=2)
    out = principal.copy()
    previous = np.zeros(3)
    for t in range(len(out)):
        if inside[t].any():
            ok = candidates[t][inside[t]]
            out[t] = ok[np.argmin(np.linalg.norm(ok - previous, axis=1))]
        previous = out[t]
    return out


def turn_dance(body, angles, settings, *, beats, beat_phase, times, bpm_max, rng):
    """Turn and move a dance: the root yawed by the schedule, carried along the path.

    Parameters
    ----------
    body : synth_data.skeleton.Skeleton
        A body with the root's ``free`` DoF (:func:`turning_body_spec` limits).
    angles : np.ndarray [shape=(T, n_dof)]
        The dance, feet planted (turning and travelling keep heights).
    settings : dict
        The card's ``turns`` entry.
    beats : int
        Beats per repetition.
    beat_phase, times : np.ndarray [shape=(T,)]
        Beat phase and time (s) of every frame.
    bpm_max : float
        Fastest tempo of the take.
    rng : np.random.Generator

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
    schedule : list of (float, float, float)
        See :func:`turn_schedule`.
    """
    n_reps = int(np.ceil(max(beat_phase[-1], 0.0) / beats))  # those starting in the take
    schedule_rng, path_rng = rng.spawn(2)
    schedule = [turn for turn in turn_schedule(settings, beats, n_reps, bpm_max, schedule_rng)
                if turn[0] < beat_phase[-1]]
    yaw = yaw_at(schedule, beat_phase)
    names = body.dof_names
    xy = [names.index("root_tx"), names.index("root_ty")]
    rot = [names.index(n) for n in _ROOT_ROT]
    turn = Rotation.from_euler("z", yaw[:, None])
    out = np.array(angles, dtype=float)
    local = np.column_stack([out[:, xy], np.zeros(len(out))])
    out[:, xy] = turn.apply(local)[:, :2] + travel_path(settings["travel_m"], times, path_rng)
    out[:, rot] = seamless_rotvec(turn * Rotation.from_rotvec(out[:, rot]),
                                  body.lower[rot], body.upper[rot])
    if np.any((out < body.lower) | (out > body.upper)):
        raise InputError("a turning dance left the body's joint limits; the root's "
                         "limits need widening (synth_data.turns.turning_body_spec)")
    return out, schedule
