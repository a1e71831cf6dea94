"""Rotations as exponential maps (rotation vectors): Rodrigues' formula both ways, vectorised.

An exponential map ``v`` is a rotation about the unit axis ``v / |v|`` by the angle
``|v|`` radians (Grassia, "Practical parameterization of rotations using the exponential
map", J. Graphics Tools 3(3), 1998). All functions act on any leading shape.

Offers :func:`expmap_to_matrix`, :func:`matrix_to_expmap`, :func:`normalise_expmap`
(re-normalisation to an angle of at most pi), :func:`compose_expmap` and
:func:`relative_expmap` (increments in a rotation's own frame).
"""

from __future__ import annotations

import numpy as np


def expmap_to_matrix(v):
    """Rotation matrices from exponential maps (Rodrigues' formula).

    Parameters
    ----------
    v : np.ndarray [shape=(..., 3)]
        Rotation vectors: axis times angle in radians.

    Returns
    -------
    R : np.ndarray [shape=(..., 3, 3)]
        Rotation matrices. Near zero angle the second-order Taylor series is used.

    Examples
    --------
    A quarter turn about z takes x to y:

    >>> import numpy as np
    >>> R = expmap_to_matrix([0.0, 0.0, np.pi / 2])
    >>> np.round(R @ [1.0, 0.0, 0.0], 6) + 0.0
    array([0., 1., 0.])
    """
    v = np.asarray(v, dtype=float)
    theta2 = np.einsum("...i,...i->...", v, v)
    theta = np.sqrt(theta2)
    small = theta2 < 1e-12
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / np.where(small, 1.0, theta2))
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x)
    K = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(v.shape[:-1] + (3, 3))
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def matrix_to_expmap(R):
    """Exponential maps from rotation matrices, angle in ``[0, pi]``.

    Parameters
    ----------
    R : np.ndarray [shape=(..., 3, 3)]
        Rotation matrices.

    Returns
    -------
    v : np.ndarray [shape=(..., 3)]
        Rotation vectors. For angles within 1e-6 of pi the axis is taken from the
        symmetric part of ``R``; its sign is then arbitrary.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([0.1, -0.2, 0.3])
    >>> bool(np.allclose(matrix_to_expmap(expmap_to_matrix(v)), v))
    True
    """
    R = np.asarray(R, dtype=float)
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                  R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    sin = np.sin(theta)
    small = theta < 1e-8
    scale = np.where(small, 0.5 + theta**2 / 12.0, theta / (2.0 * np.where(small, 1.0, sin)))
    v = scale[..., None] * w
    near_pi = np.pi - theta < 1e-6
    if np.any(near_pi):
        S = (R[near_pi] + np.eye(3)) / 2.0
        diag = np.clip(np.diagonal(S, axis1=-2, axis2=-1), 0.0, None)
        k = np.argmax(diag, axis=-1)
        axis = S[np.arange(len(k)), k] / np.sqrt(diag[np.arange(len(k)), k])[:, None]
        v[near_pi] = axis * theta[near_pi][:, None]
    return v


def normalise_expmap(v):
    """The same rotations as exponential maps of angle at most pi (Grassia 1998, sec. 4).

    An exponential map of angle ``|v|`` and one of angle ``|v| - 2 pi`` about the same
    axis are one rotation; re-normalising keeps ``|v|`` in ``[0, pi]``, away from the
    singular shell ``|v| = 2 pi`` where a small rotation change needs a large change of
    ``v`` (Grassia, "Practical parameterization of rotations using the exponential
    map", J. Graphics Tools 3(3), 1998).

    Parameters
    ----------
    v : np.ndarray [shape=(..., 3)]

    Returns
    -------
    v : np.ndarray [shape=(..., 3)]
        ``v / |v| * (((|v| + pi) mod 2 pi) - pi)``; unchanged where ``|v| <= pi``.

    Examples
    --------
    >>> import numpy as np
    >>> normalise_expmap([0.0, 0.0, 1.5 * np.pi]) / np.pi + 0.0
    array([ 0. ,  0. , -0.5])
    """
    v = np.asarray(v, dtype=float)
    theta = np.sqrt(np.einsum("...i,...i->...", v, v))
    wrapped = np.mod(theta + np.pi, 2.0 * np.pi) - np.pi
    scale = np.where(theta > np.pi, wrapped / np.where(theta > 0, theta, 1.0), 1.0)
    return v * scale[..., None]


def _half_turn(v):
    """Unit quaternions ``(w, u)`` of exponential maps: ``cos(|v|/2)`` and ``sin(|v|/2) v/|v|``.

    Near zero angle ``sin(t/2)/t`` is its Taylor series ``1/2 - t^2/48``.
    """
    theta2 = np.einsum("...i,...i->...", v, v)
    theta = np.sqrt(theta2)
    small = theta2 < 1e-12
    safe = np.where(small, 1.0, theta)
    s = np.where(small, 0.5 - theta2 / 48.0, np.sin(0.5 * safe) / safe)
    return np.cos(0.5 * theta), s[..., None] * v


def _quaternion_log(w, u):
    """Exponential maps, angle in ``[0, pi]``, of quaternions ``(w, u)`` (not necessarily unit).

    ``q`` and ``-q`` are one rotation; the one with ``w >= 0`` gives the angle
    ``2 atan2(|u|, w)`` of at most pi (atan2 stays accurate near 0 and pi, where
    arccos of the matrix trace does not).
    """
    sign = np.where(w < 0, -1.0, 1.0)
    w, u = sign * w, sign[..., None] * u
    n = np.sqrt(np.einsum("...i,...i->...", u, u))
    angle = 2.0 * np.arctan2(n, w)
    small = n < 1e-12
    scale = np.where(small, 2.0 / np.where(small, w, 1.0), angle / np.where(small, 1.0, n))
    return scale[..., None] * u


def compose_expmap(base, delta):
    """``log(exp(base) exp(delta))``: a rotation moved by an increment in its own frame.

    Computed in closed form as the product of the unit quaternions of the two
    rotations (Rodrigues' composition formula: ``w = w_a w_b - u_a . u_b``,
    ``u = w_a u_b + w_b u_a + u_a x u_b``; Grassia 1998), with no rotation matrices.

    Parameters
    ----------
    base, delta : np.ndarray [shape=(..., 3)]
        Exponential maps (broadcasting).

    Returns
    -------
    v : np.ndarray [shape=(..., 3)]
        Angle in ``[0, pi]``; for an angle of pi the sign is arbitrary.

    Examples
    --------
    Two quarter turns about z make a half turn:

    >>> import numpy as np
    >>> v = compose_expmap([0.0, 0.0, np.pi / 2], [0.0, 0.0, np.pi / 2])
    >>> bool(np.allclose(np.abs(v), [0.0, 0.0, np.pi]))
    True
    """
    base = np.asarray(base, dtype=float)
    delta = np.asarray(delta, dtype=float)
    wa, ua = _half_turn(base)
    wb, ub = _half_turn(delta)
    w = wa * wb - np.einsum("...i,...i->...", ua, ub)
    u = wa[..., None] * ub + wb[..., None] * ua + np.cross(ua, ub)
    return _quaternion_log(w, u)


def relative_expmap(start, end):
    """``log(exp(start)^T exp(end))``: the increment taking ``start`` to ``end``.

    The inverse of :func:`compose_expmap` in its second argument
    (``exp(start)^T = exp(-start)``); its angle is the geodesic distance of the two
    rotations, so a 2 pi wrap of either is no difference.

    Parameters
    ----------
    start, end : np.ndarray [shape=(..., 3)]

    Returns
    -------
    delta : np.ndarray [shape=(..., 3)]
        Angle in ``[0, pi]``.

    Examples
    --------
    >>> import numpy as np
    >>> d = relative_expmap([0.0, 0.0, 3.1], [0.0, 0.0, -3.1])
    >>> bool(np.allclose(d, [0.0, 0.0, 2 * np.pi - 6.2]))
    True
    """
    return compose_expmap(-np.asarray(start, dtype=float), end)
