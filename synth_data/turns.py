"""Dancers who turn: quarter, half and full turns and spins laid over a danced take.

Real dancers turn (salsa *vueltas*, a belly-dance spin); the figures of
:mod:`synth_data.choreography` never do. :func:`add_turns` lays turns over the angles
of a danced take, as a world option (scenario option ``turns``; the paper card never
turns):

- the turns start at random times, at least :data:`TURN_GAP_S` apart; each turns by a
  multiple of a quarter turn drawn from :data:`TURN_DEG` (either way, a quarter, half
  or full turn or a 720-degree spin) at a mean rate uniform on :data:`TURN_RATE`
  turns/s, eased in and out by a raised-cosine velocity profile, whose peak, twice
  the mean, stays at most :data:`MAX_TURN_RATE`;
- the dancer turns about the vertical through the pelvis: the root rotation becomes
  ``Rz(psi) R`` and the dance's own sway of the pelvis on the floor turns with it;
- optionally the dancer travels: a smooth path on the floor within ``travel_m`` of the
  centre (the family rig's view cylinder, :data:`synth_data.family.VIEW_RADIUS_M`, is
  what every camera sees whole; travel beyond it leaves some views).

Offers :func:`turn_plan`, :func:`heading`, :func:`travel` and :func:`add_turns`.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.spatial.transform import Rotation

#: Turn sizes (degrees, drawn uniformly, either direction).
TURN_DEG = (90.0, 180.0, 360.0, 720.0)
#: Mean turn rate (turns per second) and the peak the eased profile may reach.
TURN_RATE = (0.4, 1.0)
MAX_TURN_RATE = 2.0
#: Least time between the end of one turn and the start of the next (s).
TURN_GAP_S = 0.5
#: Spacing of the travel path's random knots (s).
TRAVEL_KNOT_S = 1.5


def turn_plan(duration_s, rng, *, first_s=0.3):
    """Random turns over a take: rows of ``(start_s, duration_s, degrees)``.

    Parameters
    ----------
    duration_s : float
        Length of the take (s).
    rng : np.random.Generator
    first_s : float
        Earliest start of a turn (s).

    Returns
    -------
    plan : np.ndarray [shape=(K, 3)]
    """
    rows, t = [], float(first_s) + float(rng.uniform(0.0, TURN_GAP_S))
    while True:
        deg = float(rng.choice(TURN_DEG)) * float(rng.choice([-1.0, 1.0]))
        rate = min(float(rng.uniform(*TURN_RATE)), MAX_TURN_RATE / 2.0)
        length = abs(deg) / 360.0 / rate
        if t + length > duration_s:
            break
        rows.append((t, length, deg))
        t += length + TURN_GAP_S + float(rng.uniform(0.0, 1.0))
    return np.array(rows, dtype=float).reshape(-1, 3)


def heading(plan, times):
    """The heading added by a plan at ``times`` (s), radians, shape ``times.shape``.

    Each turn follows ``deg * (u - sin(2 pi u) / (2 pi))`` over its span ``u`` in
    [0, 1]: a raised-cosine velocity ``1 - cos(2 pi u)``, zero at both ends and twice
    the mean at the middle.
    """
    times = np.asarray(times, dtype=float)
    psi = np.zeros_like(times)
    for start, length, deg in plan:
        u = np.clip((times - start) / length, 0.0, 1.0)
        psi += np.radians(deg) * (u - np.sin(2 * np.pi * u) / (2 * np.pi))
    return psi


def travel(duration_s, fps, n_frames, travel_m, rng):
    """A smooth path on the floor within ``travel_m`` of the centre, shape (T, 2), m.

    Knots every :data:`TRAVEL_KNOT_S` drawn uniformly in the disc of radius
    ``travel_m`` (the first at the centre), joined by PCHIP, which stays within the
    knots' range per axis; the path is then scaled back into the disc where it left it.
    """
    times = np.arange(n_frames) / fps
    n_knots = max(2, int(np.ceil(duration_s / TRAVEL_KNOT_S)) + 1)
    r = travel_m * np.sqrt(rng.uniform(0.0, 1.0, n_knots))
    a = rng.uniform(0.0, 2 * np.pi, n_knots)
    knots = np.column_stack([r * np.cos(a), r * np.sin(a)])
    knots[0] = 0.0
    path = PchipInterpolator(np.linspace(0.0, max(duration_s, 1e-9), n_knots), knots)(times)
    norm = np.linalg.norm(path, axis=-1, keepdims=True)
    return path * np.minimum(1.0, travel_m / np.maximum(norm, 1e-12))


def add_turns(body, angles, fps, rng, *, travel_m=0.0):
    """Lay random turns (and travel) over a danced take (module docstring).

    Parameters
    ----------
    body : synth_data.skeleton.Skeleton
        The dancer (its root DoF ``root_t*`` and ``root_r*`` are turned).
    angles : np.ndarray [shape=(T, n_dof)]
    fps : float
    rng : np.random.Generator
    travel_m : float
        Radius of the floor area the dancer travels in (m); 0 stays in place.

    Returns
    -------
    angles : np.ndarray [shape=(T, n_dof)]
        The root rotation as an exponential map of angle at most pi (not clipped to
        the box of ``body.json``, which is no limit on a heading).
    plan : np.ndarray [shape=(K, 3)]
        :func:`turn_plan`.
    """
    angles = np.array(angles, dtype=float)
    n = len(angles)
    duration = n / fps
    plan_rng, travel_rng = rng.spawn(2)
    plan = turn_plan(duration, plan_rng)
    psi = heading(plan, np.arange(n) / fps)
    root = body.dof_slices[0]
    t, r = slice(root.start, root.start + 2), slice(root.start + 3, root.stop)
    turn = Rotation.from_euler("z", psi[:, None])
    angles[:, r] = (turn * Rotation.from_rotvec(angles[:, r])).as_rotvec()
    centre = angles[:, t].mean(axis=0)
    sway = angles[:, t] - centre
    c, s = np.cos(psi), np.sin(psi)
    turned = np.column_stack([c * sway[:, 0] - s * sway[:, 1], s * sway[:, 0] + c * sway[:, 1]])
    offset = travel(duration, fps, n, travel_m, travel_rng) if travel_m > 0 else 0.0
    angles[:, t] = centre + turned + offset
    return angles, plan
