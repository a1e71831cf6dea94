"""Synthetic dance takes for the motion tests: cyclic key-pose figures with noise.

Each figure has, per body group, ``K`` key poses spread evenly (with timing jitter) over
its beats; consecutive key poses are joined by a cosine ease, so the motion dwells at
key poses and has no velocity jumps. Repetitions follow each other on a constant-tempo
beat grid, each with its own pose noise.
"""

import zlib

import numpy as np

from dancebench.body import GROUPS, Body
from synth_data.bodies import default_body_spec

#: name -> (genre, beats, bpm, key poses per group)
FIGURES = {
    "salsa_basic": ("salsa", 8, 185.0, {"torso": 14, "upper": 12, "lower": 13}),
    "belly_hips": ("belly", 3, 134.0, {"torso": 5, "upper": 8, "lower": 6}),
}


def default_body():
    return Body(default_body_spec(), source="default")


def key_poses(body, counts, rng):
    """Key poses (K_g, n_group) per group, within a calm range of the joint limits."""
    poses = {}
    for g in GROUPS:
        idx = body.group_indices(g)
        k = counts[g]
        if g == "torso":
            p = np.zeros((k, 6))
            p[:, :2] = rng.uniform(-0.06, 0.06, (k, 2))
            p[0, :2] = 0.0
            p[:, 2] = 0.95 + rng.uniform(-0.04, 0.04, k)
            p[:, 3:] = rng.uniform(-0.25, 0.25, (k, 3))
            p[0, 3:] = 0.0
        else:
            lo, hi = body.lower[idx], body.upper[idx]
            mid, half = (lo + hi) / 2, (hi - lo) / 2
            p = mid + rng.uniform(-0.45, 0.45, (k, len(idx))) * half
        poses[g] = p
    return poses


def repetition(poses, n_frames, rng, *, noise=0.01, jitter=0.15):
    """One repetition (n_frames, n) through the cyclic key poses of one group."""
    k = len(poses)
    times = (np.arange(k + 1) + np.r_[0, rng.uniform(-jitter, jitter, k - 1), 0]) / k
    pts = poses + rng.normal(0, noise, poses.shape)
    pts = np.vstack([pts, poses[:1]])
    u = np.arange(n_frames) / n_frames
    seg = np.clip(np.searchsorted(times, u, side="right") - 1, 0, k - 1)
    w = (u - times[seg]) / (times[seg + 1] - times[seg])
    w = 0.5 - 0.5 * np.cos(np.pi * np.clip(w, 0, 1))
    return pts[seg] * (1 - w[:, None]) + pts[seg + 1] * w[:, None]


def make_take(body, figures=("salsa_basic", "belly_hips"), *, n_reps=6, fps=30.0, seed=0,
              noise=0.01, origin=(0.3, -0.2, 0.7)):
    """Angles (T, 22), segments, beat times (s) of repetitions of each figure in turn."""
    rng = np.random.default_rng(seed)
    shapes = {f: key_poses(body, FIGURES[f][3], np.random.default_rng(zlib.crc32(f.encode())))
              for f in figures}
    rows, segments, beats, t = [], [], [], 0.0
    x0, y0, psi0 = origin
    c, s = np.cos(psi0), np.sin(psi0)
    for f in figures:
        genre, n_beats, bpm, _ = FIGURES[f]
        period = 60.0 / bpm
        for _ in range(n_reps):
            start = int(round(t * fps))
            end = int(round((t + n_beats * period) * fps))
            rep = np.zeros((end - start, body.n_dof))
            for g in GROUPS:
                rep[:, body.group_indices(g)] = repetition(shapes[f][g], end - start, rng,
                                                           noise=noise)
            # place the torso at the take's origin and heading
            xy = rep[:, :2].copy()
            rep[:, 0] = x0 + c * xy[:, 0] - s * xy[:, 1]
            rep[:, 1] = y0 + s * xy[:, 0] + c * xy[:, 1]
            rep[:, 5] += psi0  # small tilts: adding yaw to rz is close enough for tests
            rows.append(rep)
            segments.append((f, genre, start, end))
            beats.extend(t + period * np.arange(n_beats))
            t += n_beats * period
    return np.vstack(rows), segments, np.array(beats)
