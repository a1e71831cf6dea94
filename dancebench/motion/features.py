"""The HMM observations of a body group: the torso in its own frame, the limbs as they are.

The 22 DoF are split into the body groups of ``body.json`` (Ofli et al., ICASSP 2008,
one HMM per group):

- ``torso`` (6): the root, in a representation that does not depend on where the
  dancer stands or which way they face when the repetition starts. With ``p0`` the
  root position and ``psi0`` the heading (yaw of the body's forward x axis) at the
  repetition's first frame, the features are ``Rz(-psi0) @ (p - p0)`` for x and y,
  the absolute pelvis height z, and the exponential map of ``Rz(-psi0) @ R_root``.
  :func:`torso_features` and :func:`torso_absolute` convert both ways;
- ``upper`` (8) and ``lower`` (8): the joint angles as they are (exp maps and hinges).

Offers :func:`group_features`, :func:`torso_features`, :func:`torso_absolute`,
:func:`heading` and :func:`yaw_matrix`.
"""

from __future__ import annotations

import numpy as np

from dancebench.errors import InputError
from dancebench.rotations import expmap_to_matrix, matrix_to_expmap


def heading(rotvec):
    """Yaw (rad) of the body's forward x axis about world z.

    Parameters
    ----------
    rotvec : np.ndarray [shape=(..., 3)]
        Root rotations as exponential maps.

    Returns
    -------
    psi : np.ndarray [shape=(...)]

    Examples
    --------
    >>> import numpy as np
    >>> round(float(heading(np.array([0.0, 0.0, np.pi / 2]))), 4)
    1.5708
    """
    R = expmap_to_matrix(rotvec)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def yaw_matrix(psi):
    """Rotation by ``psi`` (rad) about world z, shape ``(3, 3)``."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def torso_features(torso):
    """Torso DoF relative to the first frame's ground position and heading.

    Parameters
    ----------
    torso : np.ndarray [shape=(T, 6)]
        Root translation (m, world) and root exp map (rad), one row per frame.

    Returns
    -------
    features : np.ndarray [shape=(T, 6)]
        ``(dx, dy, z, rx, ry, rz)``: ground displacement in the start heading frame,
        absolute height, and the root rotation with the start heading removed.
    """
    torso = np.asarray(torso, dtype=float)
    back = yaw_matrix(-heading(torso[0, 3:]))
    out = np.empty_like(torso)
    out[:, :2] = ((torso[:, :3] - torso[0, :3]) @ back.T)[:, :2]
    out[:, 2] = torso[:, 2]
    out[:, 3:] = matrix_to_expmap(back @ expmap_to_matrix(torso[:, 3:]))
    return out


def torso_absolute(features, origin):
    """Invert :func:`torso_features` for a repetition starting at ``origin``.

    Parameters
    ----------
    features : np.ndarray [shape=(T, 6)]
    origin : tuple of float
        ``(x0, y0, psi0)``: ground position (m) and heading (rad) at the start.

    Returns
    -------
    torso : np.ndarray [shape=(T, 6)]
        Root translation (m) and exp map (rad) in the world frame.
    """
    features = np.asarray(features, dtype=float)
    x0, y0, psi0 = origin
    turn = yaw_matrix(psi0)
    out = np.empty_like(features)
    out[:, :2] = features[:, :2] @ turn[:2, :2].T + (x0, y0)
    out[:, 2] = features[:, 2]
    out[:, 3:] = matrix_to_expmap(turn @ expmap_to_matrix(features[:, 3:]))
    return out


def _check_torso_layout(body):
    torso = body.group_indices("torso")
    roles = [body.dofs[i].role for i in torso]
    if len(torso) != 6 or roles != ["translation"] * 3 + ["expmap"] * 3:
        raise InputError(f"{body.source}: the torso group must be the root translation (3) "
                         f"and exp map (3), got roles {roles}")
    return torso


def group_features(angles, body, group):
    """The HMM observation sequence of one group for one repetition.

    Parameters
    ----------
    angles : np.ndarray [shape=(T, n_dof)]
        Captured DoF values of one repetition.
    body : dancebench.body.Body
    group : str
        ``torso``, ``upper`` or ``lower``.

    Returns
    -------
    features : np.ndarray [shape=(T, n_group_dof)]
        :func:`torso_features` for the torso, the raw angles otherwise.
    """
    angles = np.asarray(angles, dtype=float)
    if group == "torso":
        return torso_features(angles[:, _check_torso_layout(body)])
    return angles[:, body.group_indices(group)]
