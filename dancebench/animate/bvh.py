"""Write motion as Biovision Hierarchy (BVH), the hierarchy taken from ``body.json``.

Conventions of the file (what BVH readers and Blender's importer expect):

- Y up: file axes are ``(x_file, y_file, z_file) = (y_body, z_body, x_body)``, a proper
  rotation of the body's z-up world (:data:`FILE_FROM_BODY`), so the dancer faces +z;
- units are metres (Blender imports at the right size with its default scale 1);
- the root joint has ``CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation
  Yrotation`` with a zero ``OFFSET`` (the positions are absolute); every other joint
  with children has ``CHANNELS 3 Zrotation Xrotation Yrotation`` (fixed joints get
  zeros); a joint without children is an ``End Site``, or a joint with a zero-length
  ``End Site`` when they move;
- rotations are the local joint rotations of :meth:`~dancebench.body.Body.local_rotations`
  in file axes, as intrinsic Z-X-Y Euler angles in degrees (``R = Rz @ Rx @ Ry``), the
  order the channels are listed in.

This module offers :func:`write_bvh` and :func:`bvh_text`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from dancebench.errors import InputError
from dancebench.files import atomic_write

#: ``v_file = FILE_FROM_BODY @ v_body``.
FILE_FROM_BODY = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
ROOT_CHANNELS = "Xposition Yposition Zposition Zrotation Xrotation Yrotation"
JOINT_CHANNELS = "Zrotation Xrotation Yrotation"


def _fmt(v):
    return " ".join(f"{x:.6f}" for x in v)


def bvh_text(body, motion, fps):
    """The BVH file contents for a motion.

    Parameters
    ----------
    body : dancebench.body.Body
    motion : np.ndarray [shape=(T, n_dof)]
        DoF values (m, rad) per frame.
    fps : float
        Frame rate.

    Returns
    -------
    text : str
    """
    motion = np.asarray(motion, dtype=float)
    if motion.ndim != 2 or motion.shape[1] != body.n_dof or len(motion) == 0:
        raise InputError(f"motion of shape {motion.shape} is not (T > 0, {body.n_dof}) "
                         f"for {body.source}")
    if not fps > 0:
        raise InputError(f"fps={fps} must be positive")
    children = {i: [] for i in range(body.n_joints)}
    for i, p in enumerate(body.parents):
        if p >= 0:
            children[p].append(i)
    F = FILE_FROM_BODY
    lines, channelled = ["HIERARCHY"], []

    def emit(i, depth):
        pad = "  " * depth
        offset = F @ body.offsets[i] if i else np.zeros(3)
        if i and not children[i] and body.kinds[i] == "fixed":
            lines.extend([f"{pad}End Site", f"{pad}{{", f"{pad}  OFFSET {_fmt(offset)}",
                          f"{pad}}}"])
            return
        lines.append(f"{pad}{'JOINT' if i else 'ROOT'} {body.joint_names[i]}")
        lines.extend([f"{pad}{{", f"{pad}  OFFSET {_fmt(offset)}"])
        lines.append(f"{pad}  CHANNELS {6 if i == 0 else 3} "
                     f"{ROOT_CHANNELS if i == 0 else JOINT_CHANNELS}")
        channelled.append(i)
        for c in children[i]:
            emit(c, depth + 1)
        if not children[i]:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 0 0",
                          f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    local = body.local_rotations(motion)[:, channelled]  # (T, Jc, 3, 3)
    local = F @ local @ F.T
    euler = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_euler("ZXY", degrees=True)
    euler = euler.reshape(len(motion), -1)
    root = motion[:, body.dof_slices[0].start:body.dof_slices[0].start + 3]
    position = (root + body.offsets[0]) @ F.T
    frames = np.hstack([position, euler])
    lines += ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {1.0 / fps:.8f}"]
    lines += [_fmt(row) for row in frames]
    return "\n".join(lines) + "\n"


def write_bvh(path, body, motion, fps):
    """Write :func:`bvh_text` to ``path`` atomically.

    Parameters
    ----------
    path : path
    body : dancebench.body.Body
    motion : np.ndarray [shape=(T, n_dof)]
    fps : float
    """
    text = bvh_text(body, motion, fps)
    atomic_write(path, text)
