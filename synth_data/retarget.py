"""A BVH clip retargeted onto the 22-DoF body: limb directions and bend planes matched.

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

This module offers :func:`body_frame`, :func:`retarget`, :data:`BVH_MAPPING` and
:data:`AXES`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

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
