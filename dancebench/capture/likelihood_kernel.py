"""The compiled kernel of :meth:`dancebench.capture.likelihood.FrameLikelihood.pose_costs`.

Forward kinematics of :mod:`dancebench.body` (Rodrigues' formula per joint), pinhole
projection and the truncated reprojection and epipolar costs of the likelihood
(:mod:`dancebench.capture.likelihood` states the method) for a batch of poses in one
numba loop (``cache=True``; set ``NUMBA_CACHE_DIR`` to a writable folder). It computes
only the joints the scored markers depend on, and adds the truncation cost of a camera
pair without an epipolar line without scanning it: both give the numbers of the full
computation exactly.
"""

from __future__ import annotations

import numba
import numpy as np

_FAR = 1e6  # pixel distance standing in for "no detection"; always truncated
_KIND_CODES = {"free": 0, "ball": 1, "hinge": 2, "fixed": 3}


def _kinematics(body):
    """The body as flat arrays for the compiled kernel (cached on the body)."""
    kin = getattr(body, "_kernel_arrays", None)
    if kin is None:
        kin = (body.parents.astype(np.int64),
               np.array([_KIND_CODES[k] for k in body.kinds], dtype=np.int64),
               np.array([sl.start for sl in body.dof_slices], dtype=np.int64),
               np.ascontiguousarray(body.offsets), np.ascontiguousarray(body.axes),
               body.marker_joints.astype(np.int64), np.ascontiguousarray(body.marker_offsets))
        body._kernel_arrays = kin
    return kin


def _needed_joints(body, markers):
    """Joints whose pose the markers depend on (theirs and their ancestors), shape (J,).

    Cached on the body per marker set: the kernel skips the forward kinematics of the
    other joints (a root partition scores a handful of markers near the root).
    """
    cache = body.__dict__.setdefault("_kernel_needed", {})
    key = markers.tobytes()
    need = cache.get(key)
    if need is None:
        need = np.zeros(body.n_joints, dtype=np.bool_)
        for j in np.unique(body.marker_joints[markers]):
            while j >= 0 and not need[j]:
                need[j] = True
                j = body.parents[j]
        cache[key] = need
    return need


@numba.njit(cache=True)
def _rodrigues(vx, vy, vz, R):
    """Write the rotation matrix of the exponential map (vx, vy, vz) into R (3, 3)."""
    t2 = vx * vx + vy * vy + vz * vz
    if t2 < 1e-12:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        t = np.sqrt(t2)
        a = np.sin(t) / t
        b = (1.0 - np.cos(t)) / t2
    R[0, 0] = 1.0 - b * (vy * vy + vz * vz)
    R[1, 1] = 1.0 - b * (vx * vx + vz * vz)
    R[2, 2] = 1.0 - b * (vx * vx + vy * vy)
    R[0, 1] = -a * vz + b * vx * vy
    R[1, 0] = a * vz + b * vx * vy
    R[0, 2] = a * vy + b * vx * vz
    R[2, 0] = -a * vy + b * vx * vz
    R[1, 2] = -a * vx + b * vy * vz
    R[2, 1] = a * vx + b * vy * vz


@numba.njit(cache=True)
def _pose_costs(x, parents, kinds, dof_start, offsets, axes, mjoint, moffset, needed, markers,
                P, cand, lines, has_line, wr, we, tr2, te2, out):
    """Compiled FK (of the ``needed`` joints) + projection + truncated costs; fills out (N, M')."""
    N, J, C, K = x.shape[0], parents.shape[0], P.shape[0], cand.shape[2]
    pos = np.empty((J, 3))
    rot = np.empty((J, 3, 3))
    loc = np.empty((3, 3))
    y = np.empty((C, 2))
    front = np.empty(C, dtype=np.bool_)
    for n in range(N):
        for j in range(J):
            if not needed[j]:
                continue
            s = dof_start[j]
            kind = kinds[j]
            if kind == 0:
                _rodrigues(x[n, s + 3], x[n, s + 4], x[n, s + 5], loc)
            elif kind == 1:
                _rodrigues(x[n, s], x[n, s + 1], x[n, s + 2], loc)
            elif kind == 2:
                a = x[n, s]
                _rodrigues(a * axes[j, 0], a * axes[j, 1], a * axes[j, 2], loc)
            else:
                for i in range(3):
                    for k in range(3):
                        loc[i, k] = 1.0 if i == k else 0.0
            if j == 0:
                for i in range(3):
                    pos[0, i] = x[n, s + i] + offsets[0, i]
                    for k in range(3):
                        rot[0, i, k] = loc[i, k]
                continue
            p = parents[j]
            for i in range(3):
                pos[j, i] = pos[p, i] + (rot[p, i, 0] * offsets[j, 0] + rot[p, i, 1]
                                         * offsets[j, 1] + rot[p, i, 2] * offsets[j, 2])
                for k in range(3):
                    rot[j, i, k] = (rot[p, i, 0] * loc[0, k] + rot[p, i, 1] * loc[1, k]
                                    + rot[p, i, 2] * loc[2, k])
        for q in range(markers.shape[0]):
            m = markers[q]
            j = mjoint[m]
            X0 = pos[j, 0] + rot[j, 0, 0] * moffset[m, 0] + rot[j, 0, 1] * moffset[m, 1] \
                + rot[j, 0, 2] * moffset[m, 2]
            X1 = pos[j, 1] + rot[j, 1, 0] * moffset[m, 0] + rot[j, 1, 1] * moffset[m, 1] \
                + rot[j, 1, 2] * moffset[m, 2]
            X2 = pos[j, 2] + rot[j, 2, 0] * moffset[m, 0] + rot[j, 2, 1] * moffset[m, 1] \
                + rot[j, 2, 2] * moffset[m, 2]
            cost = 0.0
            for c in range(C):
                u = P[c, 0, 0] * X0 + P[c, 0, 1] * X1 + P[c, 0, 2] * X2 + P[c, 0, 3]
                v = P[c, 1, 0] * X0 + P[c, 1, 1] * X1 + P[c, 1, 2] * X2 + P[c, 1, 3]
                z = P[c, 2, 0] * X0 + P[c, 2, 1] * X1 + P[c, 2, 2] * X2 + P[c, 2, 3]
                front[c] = z > 0
                if z > 0:
                    y[c, 0] = u / z
                    y[c, 1] = v / z
                else:
                    y[c, 0] = _FAR
                    y[c, 1] = _FAR
                if wr > 0:
                    best = tr2
                    for k in range(K):
                        du = y[c, 0] - cand[c, m, k, 0]
                        dv = y[c, 1] - cand[c, m, k, 1]
                        d2 = du * du + dv * dv
                        if d2 < best:
                            best = d2
                    cost += wr * best
            if we > 0:
                for b in range(C):
                    for a in range(C):
                        best = te2
                        if not has_line[b, m, a]:
                            cost += we * best
                            continue
                        for k in range(K):
                            e = (lines[b, m, a, k, 0] * y[b, 0] + lines[b, m, a, k, 1]
                                 * y[b, 1] + lines[b, m, a, k, 2])
                            if e * e < best:
                                best = e * e
                        cost += we * best
            out[n, q] = cost
