"""BVH motion capture: import, resampling, and retargeting onto the 22-DoF body.

**Format.** Biovision Hierarchy: a ``HIERARCHY`` of ``ROOT``/``JOINT`` blocks with an
``OFFSET`` (parent frame, file units) and ``CHANNELS`` (``Xposition`` ... ``Zrotation``,
angles in degrees), ``End Site`` leaves, then ``MOTION`` with ``Frames: F``,
``Frame Time: dt`` and F lines of channel values. A joint's local rotation is the
product of its rotation channels in file order (``Zrotation Xrotation Yrotation`` gives
``Rz @ Rx @ Ry``, scipy's intrinsic ``"ZXY"``); its local translation is its offset plus
its position channels. Truncated files, frame lines whose value count differs from the
declared channels, and malformed numbers raise :class:`~synth_data.errors.InputError`
naming the file and line.

**Resampling** (:func:`resample`): rotations by spherical linear interpolation per joint,
positions linearly, onto ``t = k / fps`` within the clip.

**Retargeting** (:func:`retarget`) onto the default body (x forward, y left, z up) from a
y-up BVH whose figure faces +z with its left at +x (CMU convention): a world vector
``(x, y, z)`` of the file becomes ``(z, x, y)``. The mapping (:data:`BVH_MAPPING`) names,
per body joint, the BVH joints of its bone chain:

============ ========================= =====================================
body joint   BVH chain                 what is matched
============ ========================= =====================================
pelvis       hip                       root position and world rotation
l/r_shoulder l/rShldr, l/rForeArm,     upper-arm direction, elbow bend plane
             l/rHand
l/r_elbow    (same chain)              angle between upper arm and forearm
l/r_hip      l/rThigh, l/rShin, l/rFoot thigh direction, knee bend plane
l/r_knee     (same chain)              angle between thigh and shin
============ ========================= =====================================

Limb directions are matched in the world frame, so the clip's spine bending is folded
into the shoulders (the body's spine is rigid). A ball joint's frame has its -z axis
along the bone and its +x axis towards the side the next segment bends to (forward
for the elbow, backward is the shin's side for the knee); when the limb is nearly
straight the BVH joint's own forward axis takes over smoothly. Root translation is
scaled by the ratio of the body's leg length to the clip's (CMU's rescaled figures are
about 70 % of human size) and centred on the clip's mean floor position; the whole clip
is turned about the vertical so its median heading faces +x (spins still wrap the root's
exponential map at +-pi); the root height is left to
:func:`synth_data.dances.plant_feet`. Angles outside the joint limits are clipped.

This module offers :class:`BvhClip`, :func:`load_bvh`, :func:`parse_bvh`,
:func:`resample`, :func:`body_frame`, :func:`retarget` and :data:`BVH_MAPPING`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from synth_data.errors import InputError

#: Body joint -> BVH joints of its chain (see the module docstring).
BVH_MAPPING = {
    "pelvis": ("hip",),
    "l_shoulder": ("lShldr", "lForeArm", "lHand"),
    "r_shoulder": ("rShldr", "rForeArm", "rHand"),
    "l_hip": ("lThigh", "lShin", "lFoot"),
    "r_hip": ("rThigh", "rShin", "rFoot"),
}
#: File axes -> body axes: body = AXES @ file (x forward, y left, z up from y-up, +z facing).
AXES = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Weight of the BVH joint's own forward axis when choosing a bend plane.
STRAIGHT_LIMB_BLEND = 0.01
_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file.

    Attributes
    ----------
    source : str
        File name, for messages.
    joints : list of str
        Joint names in file order (End Sites excluded).
    parents : np.ndarray [shape=(J,)]
        Parent index of every joint, -1 for the root.
    offsets : np.ndarray [shape=(J, 3)]
        Offsets in the parent frame (file units).
    channels : list of tuple of str
        Channel names of every joint, in file order.
    motion : np.ndarray [shape=(F, C)]
        Channel values per frame (degrees for rotations).
    fps : float
        Frames per second.
    """

    source: str
    joints: list
    parents: np.ndarray
    offsets: np.ndarray
    channels: list
    motion: np.ndarray
    fps: float

    @property
    def n_frames(self):
        """Number of frames F."""
        return int(self.motion.shape[0])

    def _columns(self):
        start, cols = 0, []
        for ch in self.channels:
            cols.append(np.arange(start, start + len(ch)))
            start += len(ch)
        return cols

    def local_transforms(self):
        """Local rotations ``(F, J, 3, 3)`` and translations ``(F, J, 3)`` of every joint."""
        F, J = self.n_frames, len(self.joints)
        rot = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
        trans = np.broadcast_to(self.offsets, (F, J, 3)).copy()
        for j, (names, cols) in enumerate(zip(self.channels, self._columns(), strict=True)):
            r = [(n[0], c) for n, c in zip(names, cols, strict=True) if n.endswith("rotation")]
            if r:
                order = "".join(a for a, _ in r)
                rot[:, j] = Rotation.from_euler(order, self.motion[:, [c for _, c in r]],
                                                degrees=True).as_matrix()
            for n, c in zip(names, cols, strict=True):
                if n.endswith("position"):
                    trans[:, j, "XYZ".index(n[0])] += self.motion[:, c]
        return rot, trans

    def world(self):
        """World positions ``(F, J, 3)`` (file units and axes) and rotations ``(F, J, 3, 3)``."""
        local, trans = self.local_transforms()
        pos, rot = np.empty_like(trans), np.empty_like(local)
        for j, p in enumerate(self.parents):
            if p < 0:
                pos[:, j], rot[:, j] = trans[:, j], local[:, j]
            else:
                pos[:, j] = pos[:, p] + np.einsum("fij,fj->fi", rot[:, p], trans[:, j])
                rot[:, j] = rot[:, p] @ local[:, j]
        return pos, rot

    def index(self, name):
        """Index of a joint; a clear error if the file lacks it."""
        try:
            return self.joints.index(name)
        except ValueError:
            raise InputError(f"{self.source}: no joint {name!r}, which the retargeting "
                             f"mapping needs; joints in the file: {', '.join(self.joints)}"
                             ) from None


def parse_bvh(text, *, source="<bvh>"):
    """Parse BVH text.

    Parameters
    ----------
    text : str
        The file contents.
    source : str
        Name used in error messages.

    Returns
    -------
    BvhClip

    Raises
    ------
    InputError
        Truncated hierarchy or motion, channel count mismatch, malformed values.
    """
    lines = text.splitlines()
    tokens = [(i + 1, tok) for i, line in enumerate(lines) for tok in line.split()]
    pos = 0

    def fail(what, line=None):
        where = f" (line {line})" if line else ""
        raise InputError(f"{source}: {what}{where}")

    def take():
        nonlocal pos
        if pos >= len(tokens):
            fail("file is truncated inside the HIERARCHY (is the download complete?)")
        pos += 1
        return tokens[pos - 1]

    def number(line_tok):
        line, tok = line_tok
        try:
            return float(tok)
        except ValueError:
            fail(f"expected a number, got {tok!r}", line)

    if not tokens or tokens[0][1] != "HIERARCHY":
        fail("not a BVH file: it does not start with HIERARCHY")
    take()
    joints, parents, offsets, channels, stack = [], [], [], [], []
    while True:
        line, tok = take()
        if tok in ("ROOT", "JOINT"):
            if (tok == "ROOT") != (not stack and not joints):
                fail(f"unexpected {tok}", line)
            name = take()[1]
            if take()[1] != "{":
                fail(f"expected '{{' after joint {name!r}", line)
            joints.append(name)
            parents.append(stack[-1] if stack else -1)
            stack.append(len(joints) - 1)
            if take()[1] != "OFFSET":
                fail(f"expected OFFSET in joint {name!r}", line)
            offsets.append([number(take()) for _ in range(3)])
            if take()[1] != "CHANNELS":
                fail(f"expected CHANNELS in joint {name!r}", line)
            n = int(number(take()))
            names = tuple(take()[1] for _ in range(n))
            bad = [c for c in names if c not in _CHANNELS]
            if bad:
                fail(f"joint {name!r}: unknown channel {bad[0]!r}; expected {_CHANNELS}", line)
            channels.append(names)
        elif tok == "End":
            take()  # "Site"
            if take()[1] != "{" or take()[1] != "OFFSET":
                fail("malformed End Site", line)
            [number(take()) for _ in range(3)]
            if take()[1] != "}":
                fail("expected '}' closing End Site", line)
        elif tok == "}":
            if not stack:
                fail("unbalanced '}'", line)
            stack.pop()
        elif tok == "MOTION":
            if stack:
                fail("MOTION before the HIERARCHY is closed", line)
            break
        else:
            fail(f"unexpected token {tok!r} in the HIERARCHY", line)
    if not joints:
        fail("no joints in the HIERARCHY")
    header = [take() for _ in range(5)]
    words = [t for _, t in header]
    if words[0] != "Frames:" or words[2:4] != ["Frame", "Time:"]:
        fail("expected 'Frames: F' and 'Frame Time: dt' after MOTION", header[0][0])
    n_frames, dt = int(number(header[1])), number(header[4])
    if n_frames < 1 or not dt > 0:
        fail(f"Frames {n_frames} must be >= 1 and Frame Time {dt} > 0", header[0][0])
    n_channels = sum(len(c) for c in channels)
    first = header[4][0]  # line number (1-based) of "Frame Time"
    rows = [ln for ln in lines[first:] if ln.strip()]
    if len(rows) < n_frames:
        fail(f"file is truncated: the header declares {n_frames} frames but only "
             f"{len(rows)} frame lines follow (is the download complete?)")
    motion = np.empty((n_frames, n_channels))
    for k, row in enumerate(rows[:n_frames]):
        values = row.split()
        if len(values) != n_channels:
            fail(f"channel count mismatch: frame {k} has {len(values)} values but the "
                 f"HIERARCHY declares {n_channels} channels", first + 1 + k)
        try:
            motion[k] = [float(v) for v in values]
        except ValueError:
            fail(f"frame {k} holds a value that is not a number", first + 1 + k)
    return BvhClip(source=str(source), joints=joints, parents=np.array(parents, dtype=int),
                   offsets=np.array(offsets, dtype=float), channels=channels, motion=motion,
                   fps=1.0 / dt)


def load_bvh(path):
    """Read and parse a BVH file (see :func:`parse_bvh`)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: BVH file not found") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text BVH file") from None
    return parse_bvh(text, source=str(path))


def resample(clip, fps):
    """The clip resampled to ``fps`` frames per second.

    Parameters
    ----------
    clip : BvhClip
    fps : float
        Target frame rate (Hz), > 0.

    Returns
    -------
    BvhClip
        Frames at ``t = k / fps`` for ``t`` within the clip's duration; rotation channels
        by slerp (re-expressed in each joint's channel order), positions linearly.
    """
    if not fps > 0:
        raise InputError(f"resampling fps must be > 0, got {fps}")
    src = np.arange(clip.n_frames) / clip.fps
    # BVH frame times are rounded (0.008333 s): allow a thousandth of a frame of slack
    dst = np.minimum(np.arange(int(np.floor(src[-1] * fps + 1e-3)) + 1) / fps, src[-1])
    motion = np.empty((len(dst), clip.motion.shape[1]))
    for names, cols in zip(clip.channels, clip._columns(), strict=True):
        rot = [(n[0], c) for n, c in zip(names, cols, strict=True) if n.endswith("rotation")]
        for n, c in zip(names, cols, strict=True):
            if n.endswith("position"):
                motion[:, c] = np.interp(dst, src, clip.motion[:, c])
        if rot:
            order = "".join(a for a, _ in rot)
            idx = [c for _, c in rot]
            if clip.n_frames == 1:
                motion[:, idx] = clip.motion[:, idx]
                continue
            r = Rotation.from_euler(order, clip.motion[:, idx], degrees=True)
            motion[:, idx] = Slerp(src, r)(dst).as_euler(order, degrees=True)
    return replace(clip, motion=motion, fps=float(fps))


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _limb_frame(bone, child, fallback, bend_sign):
    """World rotations ``(F, 3, 3)`` with -z along ``bone`` and ``bend_sign * x`` to the bend."""
    z = -bone
    bend = child - np.sum(child * bone, axis=-1, keepdims=True) * bone
    fb = fallback - np.sum(fallback * bone, axis=-1, keepdims=True) * bone
    x = _unit(bend_sign * bend + STRAIGHT_LIMB_BLEND * _unit(fb))
    y = np.cross(z, x)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def body_frame(clip, *, root="hip"):
    """World joint positions and rotations in body axes, turned to face +x.

    Parameters
    ----------
    clip : BvhClip
    root : str
        The joint whose median heading is turned to +x.

    Returns
    -------
    positions : np.ndarray [shape=(F, J, 3)]
        File units, x forward, y left, z up.
    rotations : np.ndarray [shape=(F, J, 3, 3)]
        Joint rotations re-expressed so the rest pose is the identity in body axes.
    """
    pos, rot = clip.world()
    heading = AXES @ rot[:, clip.index(root)] @ AXES.T[:, 0]  # root's forward, body axes
    yaw = np.median(np.unwrap(np.arctan2(heading[:, 1], heading[:, 0])))
    turn = Rotation.from_euler("z", -yaw).as_matrix() @ AXES  # file -> body, facing +x
    return pos @ turn.T, turn @ rot @ AXES.T


def retarget(clip, body, *, mapping=None):
    """Body angles reproducing a clip's root motion and limb directions.

    Parameters
    ----------
    clip : BvhClip
        Usually resampled to the take's fps first.
    body : synth_data.skeleton.Skeleton
        The default body (or one with the same joint names).
    mapping : dict, optional
        Body joint -> BVH chain; default :data:`BVH_MAPPING`.

    Returns
    -------
    angles : np.ndarray [shape=(F, n_dof)]
        DoF values clipped to the joint limits; ``root_tz`` is the scaled clip height.

    Raises
    ------
    InputError
        The clip lacks a joint the mapping needs.
    """
    mapping = BVH_MAPPING if mapping is None else mapping
    idx = {j: [clip.index(n) for n in chain] for j, chain in mapping.items()}
    root = idx["pelvis"][0]
    pos, rot = body_frame(clip, root=mapping["pelvis"][0])
    forward = rot[..., :, 0]  # each joint's own x axis, the body's forward at rest
    _, shin, foot = idx["l_hip"]
    clip_leg = (np.linalg.norm(clip.offsets[shin]) + np.linalg.norm(clip.offsets[foot]))
    body_leg = (np.linalg.norm(body.offsets[body.joint_index("l_knee")])
                + np.linalg.norm(body.offsets[body.joint_index("l_ankle")]))
    scale = body_leg / clip_leg
    angles = np.broadcast_to(body.rest_pose(), (clip.n_frames, body.n_dof)).copy()
    root_rot = rot[:, root]
    trans = pos[:, root] * scale
    trans[:, :2] -= trans[:, :2].mean(axis=0)
    sl = body.dof_slices[0]
    angles[:, sl.start:sl.start + 3] = trans
    angles[:, sl.start + 3:sl.stop] = Rotation.from_matrix(root_rot).as_rotvec()
    limbs = (("l_shoulder", "l_elbow", 1.0), ("r_shoulder", "r_elbow", 1.0),
             ("l_hip", "l_knee", -1.0), ("r_hip", "r_knee", -1.0))
    for joint, hinge, bend_sign in limbs:
        a, b, c = idx[joint]
        bone, child = _unit(pos[:, b] - pos[:, a]), _unit(pos[:, c] - pos[:, b])
        world = _limb_frame(bone, child, forward[:, a], bend_sign)
        local = np.swapaxes(root_rot, -1, -2) @ world
        local_v = Rotation.from_matrix(local).as_rotvec()
        angles[:, body.dof_slices[body.joint_index(joint)]] = local_v
        bend = np.arccos(np.clip(np.sum(bone * child, axis=-1), -1.0, 1.0))
        angles[:, body.dof_slices[body.joint_index(hinge)]] = bend[:, None]
    return body.clip(angles)
