"""BVH fixtures: a tiny CMU-style skeleton, a BVH writer and a skeleton converter.

:func:`convert` rewrites a clip under another dataset's conventions with the motion
unchanged: joints renamed, lengths in other units, and every joint's zero-pose frame
rotated by its own ``C_j``. With world rotations ``W'_j = W_j C_j`` the offsets become
``C_parent^T o_j`` and the local rotations ``L'_j = C_parent^T L_j C_j``, so every joint
stays where it was in every frame while the file's zero pose (and each joint's axes)
differ.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

#: The real CMU clips (not in the repo; CI has none): ../shared/realdata beside the
#: checkout, or the folder named by DANCEBENCH_REALDATA.
REALDATA = Path(os.environ.get("DANCEBENCH_REALDATA",
                               Path(__file__).resolve().parents[2] / "shared" / "realdata"))

# A tiny CMU-style skeleton (y up, facing +z, left at +x) whose rest pose hangs the arms.
TINY_JOINTS = [  # name, parent, offset
    ("hip", None, (0, 0, 0)),
    ("neck", "hip", (0, 0.4, 0)), ("head", "neck", (0, 0.1, 0)),
    ("lShldr", "neck", (0.15, -0.05, 0)), ("lForeArm", "lShldr", (0, -0.21, 0)),
    ("lHand", "lForeArm", (0, -0.18, 0)),
    ("rShldr", "neck", (-0.15, -0.05, 0)), ("rForeArm", "rShldr", (0, -0.21, 0)),
    ("rHand", "rForeArm", (0, -0.18, 0)),
    ("lThigh", "hip", (0.07, -0.05, 0)), ("lShin", "lThigh", (0, -0.29, 0)),
    ("lFoot", "lShin", (0, -0.30, 0)),
    ("rThigh", "hip", (-0.07, -0.05, 0)), ("rShin", "rThigh", (0, -0.29, 0)),
    ("rFoot", "rShin", (0, -0.30, 0)),
]
TINY_NAMES = [n for n, _, _ in TINY_JOINTS]
N_CHANNELS = 6 + 3 * (len(TINY_JOINTS) - 1)
ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
ROTATIONS = ("Zrotation", "Xrotation", "Yrotation")


def bvh_text(joints, parents, offsets, channels, motion, fps, *, end_site=(0, -0.05, 0)):
    """BVH text of a skeleton (parents listed first) and its ``(F, C)`` channel values."""
    children = {j: [k for k, p in enumerate(parents) if p == j] for j in range(len(joints))}

    def block(j, depth):
        pad = "  " * depth
        off = " ".join(f"{v:.9g}" for v in offsets[j])
        out = [f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {joints[j]}", f"{pad}{{",
               f"{pad}  OFFSET {off}", f"{pad}  CHANNELS {len(channels[j])} "
               + " ".join(channels[j])]
        for c in children[j]:
            out += block(c, depth + 1)
        if not children[j]:
            end = " ".join(f"{v:g}" for v in end_site)
            out += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {end}", f"{pad}  }}"]
        return out + [f"{pad}}}"]

    lines = ["HIERARCHY", *block(0, 0), "MOTION", f"Frames: {len(motion)}",
             f"Frame Time: {1 / fps:.6f}"]
    lines += [" ".join(f"{v:.9g}" for v in row) for row in motion]
    return "\n".join(lines) + "\n"


def make_bvh(frames, *, fps=120.0, rename=None):
    """BVH text of the tiny skeleton; ``frames`` rows of N_CHANNELS values."""
    rename = rename or {}
    parents = [-1 if p is None else TINY_NAMES.index(p) for _, p, _ in TINY_JOINTS]
    channels = [ROOT_CHANNELS] + [ROTATIONS] * (len(TINY_JOINTS) - 1)
    return bvh_text([rename.get(n, n) for n in TINY_NAMES], parents,
                    [o for _, _, o in TINY_JOINTS], channels, frames, fps)


def rest_frames(n):
    """``n`` frames of the tiny skeleton standing in its rest pose, hip 0.65 high."""
    frames = np.zeros((n, N_CHANNELS))
    frames[:, 1] = 0.65
    return frames


def channel(joint, axis):
    """Column of a joint's rotation channel in the tiny skeleton."""
    j = TINY_NAMES.index(joint)
    return 6 + 3 * (j - 1) + "ZXY".index(axis)


def convert(clip, *, rename, scale, frames, order="XYZ", positions_everywhere=False,
            dummy_root=None, world=None):
    """BVH text of ``clip`` under other conventions, the motion unchanged.

    Parameters
    ----------
    clip : synth_data.bvh.BvhClip
    rename : dict
        Old joint name -> new (others keep their names).
    scale : float
        Length factor (100 for metres to centimetres).
    frames : dict
        Joint name -> its zero-pose frame ``C_j`` (3x3); identity for the others.
    order : str
        Rotation channel order of every joint (e.g. ``"XYZ"``, ``"ZXY"``).
    positions_everywhere : bool
        Give every joint position channels repeating its offset (Bandai-Namco style).
    dummy_root : str, optional
        Put the skeleton under a motionless root of this name, and give the old root a
        non-zero offset that its position channels replace.
    world : np.ndarray [shape=(3, 3)], optional
        New world axes = ``world @`` old ones (e.g. a z-up file from a y-up one).
    """
    pos, rot = clip.world()
    if world is not None:
        pos, rot = pos @ np.asarray(world).T, np.asarray(world) @ rot
    J = len(clip.joints)
    C = np.stack([np.asarray(frames.get(n, np.eye(3)), dtype=float) for n in clip.joints])
    new_rot = rot @ C
    offsets = np.empty((J, 3))
    motion = []
    rot_names = tuple(f"{a}rotation" for a in order)
    channels = []
    for j, p in enumerate(clip.parents):
        if p < 0:
            local, offsets[j] = new_rot[:, j], (0.0, 0.0, 0.0)
        else:
            local = np.swapaxes(new_rot[:, p], -1, -2) @ new_rot[:, j]
            offsets[j] = C[p].T @ clip.offsets[j] * scale
        euler = Rotation.from_matrix(local).as_euler(order, degrees=True)
        if p < 0 or positions_everywhere:
            where = pos[:, j] * scale if p < 0 else np.broadcast_to(offsets[j], pos[:, j].shape)
            motion += [where, euler]
            channels.append(("Xposition", "Yposition", "Zposition") + rot_names)
        else:
            motion.append(euler)
            channels.append(rot_names)
    names = [rename.get(n, n) for n in clip.joints]
    parents = list(clip.parents)
    motion = np.hstack(motion)
    if dummy_root is not None:
        offsets[0] = (3.0 * scale, 9.0 * scale, -2.0 * scale)  # replaced by the channels
        names, parents = [dummy_root] + names, [-1] + [p + 1 for p in parents]
        offsets = np.vstack([np.zeros(3), offsets])
        channels = [ROOT_CHANNELS] + channels
        motion = np.hstack([np.zeros((len(motion), 6)), motion])
    return bvh_text(names, parents, offsets, channels, motion, clip.fps,
                    end_site=(0.0, 0.0, 0.0))
