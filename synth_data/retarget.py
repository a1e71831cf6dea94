"""A BVH clip retargeted onto the 22-DoF body: limb directions and bend planes matched.

**Joints.** A joint map (:mod:`synth_data.joint_maps`) names the BVH joint at each body
joint (pelvis, neck, head, shoulders, elbows, wrists, hips, knees, ankles). The body's
bones are the segments between those joints' world positions, so extra joints in the
file (collars, twist bones, fingers) and its bone lengths do not matter.

**Axes from the file, never assumed.** In a BVH file's zero pose every joint frame is
aligned with the world, and the pose is made of the offsets alone; what that pose looks
like (a T-pose, or every bone along x as in the Bandai-Namco files) and so what each
joint's frame means differ between datasets. The retargeting reads the pelvis's own
axes from the zero pose (:func:`rest_axes`): *left* from the pelvis's child towards the
left hip to the one towards the right hip, *up* from the pelvis to its child towards
the neck (orthogonalised against left), *forward* = left x up. Both children are rigid
to the pelvis, so these axes move with it whatever its frame is, and the pelvis's body
frame at frame ``t`` is its world rotation times them: the same motion gives the same
body angles under any choice of joint frames. (The body's torso so follows the clip's
lowest spine segment; CMU's leans back a little from its hip's axes.) The world's
vertical is the file axis nearest to the pelvis's median up (y for y-up files, z for
z-up ones); the clip is turned about it so its median heading faces +x (x forward,
y left, z up).

**Limbs.** A ball joint's frame has its -z axis along the bone and its +x axis towards
the side the next segment bends to (forward for the elbow, backward is the shin's side
for the knee); when the limb is nearly straight (bent less than about 3 degrees) the
joint's own zero-pose forward, carried by its world rotation, takes over smoothly
(:data:`STRAIGHT_LIMB_BLEND`); a limb bent more follows its bend plane exactly. Limb
directions are matched in the world frame, so the clip's spine bending is folded into
the shoulders (the body's spine is rigid). The hinge angle is the angle between the
two bones. Angles outside the joint limits are clipped; the root's exponential map is
kept continuous within its limits (:func:`synth_data.turns.seamless_rotvec`), so a
spinning clip's yaw runs on past +-pi where the body's limits allow.

**Scale and units.** Root translation is scaled by the ratio of the body's leg length
to the clip's (CMU's rescaled figures are about 70 % of human size) and centred on the
clip's mean floor position; the root height is left to
:func:`synth_data.dances.plant_feet`. The file's length unit is the one of
:data:`UNITS` that brings its ankle-to-head length closest (in ratio) to the body's own.

**Check.** Every retarget is checked (:func:`limb_errors`): the body's forward
kinematics (MuJoCo) against the clip's bone directions, per bone and frame. A median
above :data:`MAX_LIMB_ERROR_DEG` raises :class:`~synth_data.errors.RetargetError`
naming the worst bones: never a silent lean.

This module offers :func:`retarget`, :class:`Retarget`, :func:`body_frame`,
:func:`rest_axes`, :func:`detect_units`, :func:`limb_errors`, :data:`BONES` and
:data:`UNITS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from synth_data.errors import InputError, RetargetError
from synth_data.humanoid import Humanoid
from synth_data.joint_maps import BUILTIN_MAPS
from synth_data.turns import seamless_rotvec

#: Weight of the joint's own forward axis when choosing the bend plane of a straight limb,
#: fading to 0 at a bend whose sine is :data:`STRAIGHT_LIMB_SIN` (about 3 degrees).
STRAIGHT_LIMB_BLEND = 0.01
STRAIGHT_LIMB_SIN = 0.05
#: Median limb-direction error (degrees) above which a retarget is refused.
MAX_LIMB_ERROR_DEG = 5.0
#: Length units a BVH file may use, in metres.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
#: Checked bones: name -> (from, to) body joints.
BONES = {f"{s}_{bone}": (f"{s}_{a}", f"{s}_{b}") for s in "lr"
         for bone, a, b in (("upper_arm", "shoulder", "elbow"), ("forearm", "elbow", "wrist"),
                            ("thigh", "hip", "knee"), ("shin", "knee", "ankle"))}
#: Body joints along the ankle-to-head length.
_HEIGHT_CHAIN = ("l_ankle", "l_knee", "l_hip", "pelvis", "neck", "head")
_LIMBS = (("l_shoulder", "l_elbow", "l_wrist", 1.0), ("r_shoulder", "r_elbow", "r_wrist", 1.0),
          ("l_hip", "l_knee", "l_ankle", -1.0), ("r_hip", "r_knee", "r_ankle", -1.0))


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _path(clip, top, joint):
    """Joint indices from below ``top`` down to ``joint``; an error if not below it."""
    path, j = [], joint
    while j != top:
        if j < 0:
            raise InputError(f"{clip.source}: joint {clip.joints[joint]!r} is not below "
                             f"the pelvis joint {clip.joints[top]!r}")
        path.append(j)
        j = clip.parents[j]
    return path[::-1]


def _first_apart(rest, a, b, tol):
    """Rest-position difference of the first joints of paths ``a`` and ``b`` that differ."""
    for i, j in zip(a, b, strict=False):
        d = rest[i] - rest[j]
        if np.linalg.norm(d) > tol:
            return d
    return None


def rest_axes(clip, joints):
    """The pelvis's body axes in its own frame, read from the file's zero pose.

    Parameters
    ----------
    clip : synth_data.bvh.BvhClip
    joints : dict
        Body joint -> joint index (:meth:`synth_data.joint_maps.JointMap.resolve`).

    Returns
    -------
    np.ndarray [shape=(3, 3)]
        Columns forward, left, up in the pelvis's frame (see the module docstring).

    Raises
    ------
    InputError
        The hips or neck are not below the pelvis, or coincide with it at rest.
    """
    rest = clip.rest_positions()
    pelvis = joints["pelvis"]
    tol = 1e-3 * np.ptp(rest, axis=0).max()
    left = _first_apart(rest, _path(clip, pelvis, joints["l_hip"]),
                        _path(clip, pelvis, joints["r_hip"]), tol)
    neck = _path(clip, pelvis, joints["neck"])
    up = next((rest[j] - rest[pelvis] for j in neck
               if np.linalg.norm(rest[j] - rest[pelvis]) > tol), None)
    if left is None or up is None:
        raise InputError(f"{clip.source}: cannot read the pelvis axes from the zero pose: "
                         "the hips (or the neck and pelvis) coincide; check the joint map")
    y = _unit(left)
    z = _unit(up - np.dot(up, y) * y)
    return np.stack([np.cross(y, z), y, z], axis=1)


def body_frame(clip, joints):
    """File-to-body rotation: body axes (x forward, y left, z up), median heading +x.

    Parameters
    ----------
    clip : synth_data.bvh.BvhClip
    joints : dict
        Body joint -> joint index.

    Returns
    -------
    turn : np.ndarray [shape=(3, 3)]
        Body world = ``turn @`` file world.
    axes : np.ndarray [shape=(3, 3)]
        :func:`rest_axes`.
    positions : np.ndarray [shape=(F, J, 3)]
        World joint positions in body axes (file units).
    rotations : np.ndarray [shape=(F, J, 3, 3)]
        World joint rotations (file frames), as :meth:`BvhClip.world`.
    """
    pos, rot = clip.world()
    axes = rest_axes(clip, joints)
    pelvis = rot[:, joints["pelvis"]] @ axes
    up = np.median(pelvis[..., 2], axis=0)
    k = int(np.abs(up).argmax())
    z = np.sign(up[k]) * np.eye(3)[k]
    x = np.eye(3)[(k + 1) % 3]
    to_body = np.stack([x, np.cross(z, x), z])  # rows: body axes in file coordinates
    heading = to_body @ pelvis[..., 0].T
    yaw = np.median(np.unwrap(np.arctan2(heading[1], heading[0])))
    turn = Rotation.from_euler("z", -yaw).as_matrix() @ to_body
    return turn, axes, pos @ turn.T, rot


def _limb_frame(bone, child, fallback, bend_sign):
    """World rotations ``(F, 3, 3)`` with -z along ``bone`` and ``bend_sign * x`` to the bend."""
    z = -bone
    bend = child - np.sum(child * bone, axis=-1, keepdims=True) * bone
    fb = fallback - np.sum(fallback * bone, axis=-1, keepdims=True) * bone
    size = np.linalg.norm(bend, axis=-1, keepdims=True)
    weight = STRAIGHT_LIMB_BLEND * np.clip(1.0 - size / STRAIGHT_LIMB_SIN, 0.0, 1.0)
    x = _unit(bend_sign * bend + weight * _unit(fb))
    y = np.cross(z, x)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def _length(pos, joints, chain):
    steps = [pos[:, joints[a]] - pos[:, joints[b]] for a, b in zip(chain[:-1], chain[1:],
                                                                    strict=True)]
    return float(np.median(np.sum([np.linalg.norm(s, axis=-1) for s in steps], axis=0)))


def _body_length(body, chain):
    """Length of a chain of adjacent body joints at rest (m)."""
    total = 0.0
    for a, b in zip(chain[:-1], chain[1:], strict=True):
        ia, ib = body.joint_index(a), body.joint_index(b)
        total += np.linalg.norm(body.offsets[ia] if body.parents[ia] == ib else body.offsets[ib])
    return float(total)


def detect_units(clip_length, body_length):
    """The unit of :data:`UNITS` bringing ``clip_length`` closest in ratio to ``body_length``."""
    if not (np.isfinite(clip_length) and clip_length > 0):
        raise InputError(f"skeleton ankle-to-head length {clip_length} is not positive; "
                         "are the offsets all zero?")
    return min(UNITS, key=lambda u: abs(np.log(clip_length * UNITS[u] / body_length)))


def limb_errors(body_joints, clip_positions, body, joints):
    """Per-bone direction errors (degrees) of the body against the clip.

    Parameters
    ----------
    body_joints : np.ndarray [shape=(F, J_body, 3)]
        Body joint positions (forward kinematics of the retargeted angles).
    clip_positions : np.ndarray [shape=(F, J_clip, 3)]
        Clip joint positions in body axes.
    body : synth_data.skeleton.Skeleton
    joints : dict
        Body joint -> clip joint index.

    Returns
    -------
    dict
        Bone of :data:`BONES` -> errors ``(F,)`` in degrees.
    """
    out = {}
    for name, (a, b) in BONES.items():
        d1 = _unit(body_joints[:, body.joint_index(b)] - body_joints[:, body.joint_index(a)])
        d2 = _unit(clip_positions[:, joints[b]] - clip_positions[:, joints[a]])
        out[name] = np.degrees(np.arccos(np.clip(np.sum(d1 * d2, -1), -1.0, 1.0)))
    return out


@dataclass(frozen=True)
class Retarget:
    """A checked retarget: body angles and how faithfully they follow the clip.

    Attributes
    ----------
    angles : np.ndarray [shape=(F, n_dof)]
    skeleton : str
        The joint map's name.
    units : str
        The detected length unit (:data:`UNITS`).
    height_m : float
        The clip's ankle-to-head length in those units, in metres.
    bone_error_deg : dict
        Bone -> median direction error (degrees).
    median_error_deg : float
        Median over bones and frames.
    """

    angles: np.ndarray
    skeleton: str
    units: str
    height_m: float
    bone_error_deg: dict
    median_error_deg: float

    def summary(self):
        """One line for the command's output and ``take.json``."""
        worst = max(self.bone_error_deg, key=self.bone_error_deg.get)
        return (f"skeleton {self.skeleton}, units {self.units} (ankle to head "
                f"{self.height_m:.2f} m), median limb-direction error "
                f"{self.median_error_deg:.2f} deg (worst {worst} "
                f"{self.bone_error_deg[worst]:.2f} deg)")


def _angles(body, joints, pos, rot, turn, axes):
    """Body angles from clip positions and rotations in body axes (see the module docstring)."""
    pelvis = joints["pelvis"]
    root_rot = turn @ rot[:, pelvis] @ axes
    scale = (_body_length(body, ("l_ankle", "l_knee", "l_hip"))
             / _length(pos, joints, ("l_ankle", "l_knee", "l_hip")))
    angles = np.broadcast_to(body.rest_pose(), (len(pos), body.n_dof)).copy()
    trans = pos[:, pelvis] * scale
    trans[:, :2] -= trans[:, :2].mean(axis=0)
    sl = body.dof_slices[0]
    angles[:, sl.start:sl.start + 3] = trans
    root = slice(sl.start + 3, sl.stop)
    angles[:, root] = seamless_rotvec(Rotation.from_matrix(root_rot), body.lower[root],
                                      body.upper[root])
    for joint, hinge, end, bend_sign in _LIMBS:
        a, b, c = joints[joint], joints[hinge], joints[end]
        bone, child = _unit(pos[:, b] - pos[:, a]), _unit(pos[:, c] - pos[:, b])
        fallback = turn @ rot[:, a] @ axes[:, 0]
        world = _limb_frame(bone, child, fallback, bend_sign)
        local = np.swapaxes(root_rot, -1, -2) @ world
        angles[:, body.dof_slices[body.joint_index(joint)]] = Rotation.from_matrix(
            local).as_rotvec()
        bend = np.arccos(np.clip(np.sum(bone * child, axis=-1), -1.0, 1.0))
        angles[:, body.dof_slices[body.joint_index(hinge)]] = bend[:, None]
    return body.clip(angles)


def retarget(clip, body, *, joint_map=None, max_error_deg=MAX_LIMB_ERROR_DEG):
    """Body angles reproducing a clip's root motion and limb directions, checked.

    Parameters
    ----------
    clip : BvhClip
        Usually resampled to the take's fps first.
    body : synth_data.skeleton.Skeleton
        The default body (or one with the same joint names).
    joint_map : synth_data.joint_maps.JointMap, optional
        Default: the ``cmu`` map.
    max_error_deg : float
        Refuse a retarget whose median limb-direction error exceeds this.

    Returns
    -------
    Retarget
        Angles ``(F, n_dof)`` clipped to the joint limits (``root_tz`` is the scaled clip
        height) and the check's numbers.

    Raises
    ------
    InputError
        The clip lacks a joint the map names; the pelvis axes cannot be read.
    RetargetError
        The median limb-direction error exceeds ``max_error_deg`` (the worst bones named).
    """
    joint_map = BUILTIN_MAPS["cmu"] if joint_map is None else joint_map
    joints = joint_map.resolve(clip)
    turn, axes, pos, rot = body_frame(clip, joints)
    angles = _angles(body, joints, pos, rot, turn, axes)
    length = _length(pos, joints, _HEIGHT_CHAIN)
    units = detect_units(length, _body_length(body, _HEIGHT_CHAIN))
    errors = limb_errors(Humanoid(body).positions(angles)[0], pos, body, joints)
    bone = {k: float(np.median(v)) for k, v in errors.items()}
    median = float(np.median(np.concatenate(list(errors.values()))))
    if not median <= max_error_deg:
        worst = sorted(bone, key=bone.get, reverse=True)[:3]
        raise RetargetError(
            f"{clip.source}: refusing to retarget with joint map {joint_map.name!r}: the median "
            f"limb-direction error is {median:.1f} deg (limit {max_error_deg:g}); worst: "
            + ", ".join(f"{b} {bone[b]:.1f} deg ({joint_map.joints[BONES[b][0]]} -> "
                        f"{joint_map.joints[BONES[b][1]]})" for b in worst)
            + ". Is the joint map right (left and right, upper arm vs shoulder)?")
    return Retarget(angles=angles, skeleton=joint_map.name, units=units,
                    height_m=length * UNITS[units],
                    bone_error_deg=bone, median_error_deg=median)
