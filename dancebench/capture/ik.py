r"""Inverse kinematics of the body markers to 3D points, by a bounded Levenberg-Marquardt.

The model marker ``m`` of pose ``x`` sits at ``X_m(x) = p_j + R_j o_m`` (joint ``j``,
offset ``o_m``; :mod:`dancebench.body`). The fit minimises

.. math::

    \sum_{m \text{ seen}} \lVert X_m(x) - q_m \rVert^2 + w^2 \lVert x - x_0 \rVert^2

over the joint limits, for targets ``q_m`` and a start ``x_0``. The small Tikhonov term
keeps DoF the markers leave unobserved (upper-arm twist with a straight elbow) at their
start value.

**Jacobian in closed form.** A translation DoF moves every marker along its axis. A
rotational DoF of joint ``j`` turns everything below ``j`` about the world axis ``W``
through ``p_j``, so ``dX_m/dx = W x (X_m - p_j)`` for the markers on ``j`` and its
descendants. For a hinge, ``W = R_parent a`` (axis ``a``). For component ``k`` of an
exponential map ``v`` with ``R = exp([v]x)``,
``dR/dv_k = [w_k]x R`` with ``w_k = (v_k v + v x (I - R) e_k) / |v|^2`` (``e_k`` at
``v = 0``; Gallego & Yezzi 2015, eq. 9), and ``W = R_parent w_k``.

**Solver.** Levenberg-Marquardt (Marquardt's diagonal scaling) with a projected step for
the box limits: DoF at a limit whose gradient pushes outwards are held fixed for the step
(the active set of Bertsekas' projected Newton method), the step of the others is clipped
into the box, and a step is kept only if it lowers the cost (else the damping grows).
The root rotation has no box (:meth:`dancebench.body.Body.clip`): within one fit it may
cross an angle of pi (the Jacobian above holds up to 2 pi), and the result is
re-normalised to an angle of at most pi (Grassia 1998), so a turning dancer meets no wall.

**Shared colours.** Points of a shared colour are assigned to the model markers by the
cheaper of the two orders (distance to the start plus ``BONE_WEIGHT`` times the
bone-length mismatch to the parent marker, both squared); a pair fitted worse than
``flip_m`` is re-fitted swapped. With no start, the fit starts from the rest pose at the
triangulated pelvis turned to ``n_yaw_starts`` headings, and keeps the best.

References: Marquardt, "An algorithm for least-squares estimation of nonlinear
parameters", SIAM J. Appl. Math. 11 (1963); Bertsekas, "Projected Newton methods for
optimization problems with simple constraints", SIAM J. Control Optim. 20 (1982);
Gallego & Yezzi, "A compact formula for the derivative of a 3-D rotation in exponential
coordinates", J. Math. Imaging Vis. 51 (2015).

Conventions: metres, radians, DoF order of ``body.json``. This module offers
:class:`Chain` (fast kinematics and Jacobian of one pose) and :class:`PoseFitter`.
"""

from __future__ import annotations

import numpy as np

from dancebench.errors import InputError
from dancebench.rotations import expmap_to_matrix

#: Weight of a squared bone-length mismatch against a squared distance to the warm start
#: when ordering the points of a shared colour: a wrong order shows as centimetres of
#: bone mismatch but may sit closer to a drifted warm start.
BONE_WEIGHT = 100.0
#: Levenberg-Marquardt: initial damping, its factors down and up, and the relative cost
#: change and step length (m or rad) under which the iteration stops.
_DAMPING, _DOWN, _UP = 1e-3, 3.0, 4.0
_COST_TOL, _STEP_TOL = 1e-8, 1e-4


def _cross(a, b):
    """Cross product over the last axis (broadcasting), cheaper than ``np.cross`` here."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


class Chain:
    """Kinematics of one pose of a body: marker positions and their Jacobian.

    Equal to :meth:`dancebench.body.Body.marker_positions` for one pose, with every
    joint's rotation computed in one vectorised Rodrigues call.

    Parameters
    ----------
    body : dancebench.body.Body
    """

    def __init__(self, body):
        self.body = body
        J, D = body.n_joints, body.n_dof
        # exponential-map source of each joint: DoF index per component (-1 = none)
        self._vec = np.full((J, 3), -1)
        self._axis = np.zeros((J, 3))          # hinge axis, multiplied by its one DoF
        self._trans = None
        self._dof_joint = np.zeros(D, dtype=int)
        self._dof_kind = np.zeros(D, dtype=int)   # 0 translation, 1 expmap, 2 hinge
        self._dof_comp = np.zeros(D, dtype=int)
        for j, (kind, sl) in enumerate(zip(body.kinds, body.dof_slices, strict=True)):
            dofs = np.arange(sl.start, sl.stop)
            self._dof_joint[dofs] = j
            if kind == "free":
                self._trans = dofs[:3]
                self._vec[j] = dofs[3:]
                self._dof_kind[dofs[3:]] = 1
                self._dof_comp[dofs] = [0, 1, 2, 0, 1, 2]
            elif kind == "ball":
                self._vec[j] = dofs
                self._dof_kind[dofs] = 1
                self._dof_comp[dofs] = [0, 1, 2]
            elif kind == "hinge":
                self._vec[j] = dofs[0]
                self._axis[j] = body.axes[j]
                self._dof_kind[dofs] = 2
        self._hinge = np.array([k == "hinge" for k in body.kinds])
        # ancestor-or-self table: below[j, m] is True when marker m moves with joint j
        below = np.zeros((J, len(body.markers)), dtype=bool)
        for m, j in enumerate(body.marker_joints):
            while j >= 0:
                below[j, m] = True
                j = body.parents[j]
        self._moves = below[self._dof_joint]                     # (D, M)

    def _local(self, x):
        v = np.where(self._vec >= 0, x[np.maximum(self._vec, 0)], 0.0)
        v = np.where(self._hinge[:, None], v[:, :1] * self._axis, v)
        return v, expmap_to_matrix(v)

    def forward(self, x):
        """Joint positions and rotations, local exponential maps and rotations of ``x``."""
        body = self.body
        v, local = self._local(x)
        pos = np.empty((body.n_joints, 3))
        rot = np.empty_like(local)
        pos[0] = x[self._trans] + body.offsets[0]
        rot[0] = local[0]
        for i in range(1, body.n_joints):
            p = body.parents[i]
            pos[i] = pos[p] + rot[p] @ body.offsets[i]
            rot[i] = rot[p] @ local[i]
        return pos, rot, v, local

    def markers(self, x, fk=None):
        """Marker positions of one pose, shape (M, 3)."""
        pos, rot = (fk or self.forward(x))[:2]
        j = self.body.marker_joints
        return pos[j] + np.einsum("mij,mj->mi", rot[j], self.body.marker_offsets)

    def jacobian(self, x):
        """Marker positions (M, 3) and their Jacobian (M, 3, n_dof) at one pose."""
        body = self.body
        fk = self.forward(x)
        pos, rot, v, local = fk
        X = self.markers(x, fk)
        j = self._dof_joint
        parent_rot = np.where((body.parents[j] >= 0)[:, None, None],
                              rot[np.maximum(body.parents[j], 0)], np.eye(3))
        # local axis of every rotational DoF: the hinge axis or w_k of the exponential map
        e = np.eye(3)[self._dof_comp]                            # (D, 3)
        vj, Rj = v[j], local[j]
        t2 = np.einsum("di,di->d", vj, vj)
        small = t2 < 1e-12
        w = (vj * vj[np.arange(len(j)), self._dof_comp][:, None]
             + _cross(vj, e - np.einsum("dik,dk->di", Rj, e))) / np.where(small, 1.0, t2)[:, None]
        w = np.where(small[:, None], e, w)
        w = np.where((self._dof_kind == 2)[:, None], self._axis[j], w)
        W = np.einsum("dij,dj->di", parent_rot, w)               # world axes (D, 3)
        lever = X[None] - pos[j][:, None]                        # (D, M, 3)
        dX = _cross(W[:, None], lever)
        dX[self._dof_kind == 0] = e[self._dof_kind == 0][:, None]
        dX *= self._moves[..., None]
        return X, dX.transpose(1, 2, 0)


class PoseFitter:
    """Inverse kinematics of the body markers to 3D points (see the module docstring).

    Parameters
    ----------
    body : dancebench.body.Body
    colour : np.ndarray [shape=(M,), dtype=int]
        Colour of each marker; markers sharing a colour are assigned by the fit.
    prior_weight : float
        Weight (m per rad or m per m) of the pull towards the starting pose.
    n_yaw_starts : int
        Headings tried when there is no previous pose.
    max_iter : int
        Iteration cap of each Levenberg-Marquardt fit.
    flip_m : float
        A shared-colour pair whose fitted residual exceeds this (m) is re-fitted with its
        two points swapped, and the better fit kept.
    """

    def __init__(self, body, colour, *, prior_weight=0.01, n_yaw_starts=8, max_iter=30,
                 flip_m=0.03):
        self.body = body
        self.chain = Chain(body)
        self.colour = np.asarray(colour, dtype=int)
        self.prior_weight = float(prior_weight)
        self.n_yaw_starts = int(n_yaw_starts)
        self.max_iter = int(max_iter)
        self.flip_m = float(flip_m)
        if any(np.count_nonzero(self.colour == k) > 2 for k in np.unique(self.colour)):
            raise InputError("the IK assigns at most two markers per colour; body.json "
                             "gives more markers one colour")
        self._yaw = next((i for i, d in enumerate(body.dofs) if d.name.endswith("rz")
                          and d.joint == body.joint_names[0]), None)
        # parent marker of each marker (on the nearest ancestor joint with one) and the
        # rest-pose distance to it: a bone length when both sit on joint centres
        joint_marker = {j: m for m, j in enumerate(body.marker_joints)}
        self.parent_marker = np.full(len(self.colour), -1)
        for m, j in enumerate(body.marker_joints):
            p = body.parents[j]
            while p >= 0 and p not in joint_marker:
                p = body.parents[p]
            self.parent_marker[m] = joint_marker.get(p, -1)
        rest = body.marker_positions(body.rest_pose())
        self.bone = np.where(self.parent_marker >= 0, np.linalg.norm(
            rest - rest[self.parent_marker], axis=-1), 0.0)
        pairs = [np.flatnonzero(self.colour == k) for k in np.unique(self.colour)
                 if np.count_nonzero(self.colour == k) == 2]
        self.pairs = sorted(pairs, key=lambda pair: body.marker_joints[pair[0]])

    def assign(self, pose, points):
        """Reorder the points of each shared colour to the markers of ``pose``.

        The order of a pair ``(i, j)`` minimises the squared distances to the model
        markers of ``pose`` plus the squared bone-length mismatches to the (already
        assigned) parent markers, so a knee point stays with its own hip.
        """
        model = self.chain.markers(np.asarray(pose, dtype=float))
        out = points.copy()
        for i, j in self.pairs:
            a, b = points[i], points[j]
            if self._order_cost(model, out, (i, j), (b, a)) < \
                    self._order_cost(model, out, (i, j), (a, b)):
                out[i], out[j] = b, a
        return out

    def residual(self, pose, points):
        """RMS distance (m) of ``points``, assigned to ``pose`` (:meth:`assign`), to its markers.

        Infinite when no point is present.
        """
        pose = np.asarray(pose, dtype=float)
        d = np.sum((self.chain.markers(pose) - self.assign(pose, points)) ** 2, axis=-1)
        d = d[np.isfinite(d)]
        return float(np.sqrt(d.mean())) if d.size else float("inf")

    def _order_cost(self, model, assigned, markers, points):
        """Cost of giving ``points`` to ``markers``: warm-start distance + bone mismatch."""
        c = 0.0
        for m, q in zip(markers, points, strict=True):
            c += np.nansum((model[m] - q) ** 2)
            if self.parent_marker[m] >= 0:
                d = np.linalg.norm(q - assigned[self.parent_marker[m]]) - self.bone[m]
                c += BONE_WEIGHT * d * d if np.isfinite(d) else 0.0
        return c

    def fit(self, points, start=None):
        """Fit a pose to unlabelled 3D marker points.

        Parameters
        ----------
        points : np.ndarray [shape=(M, 3)]
            Triangulated markers (NaN where missing), unordered within a colour.
        start : np.ndarray [shape=(n_dof,)], optional
            Warm start (the previous frame); None tries ``n_yaw_starts`` headings.

        Returns
        -------
        pose : np.ndarray [shape=(n_dof,)]
        rms_m : float
            Root-mean-square marker residual in metres over the points present.
        """
        if start is None:  # a few iterations from every heading, then refine the best
            coarse = [self.solve(self.assign(s, points), s, max_iter=6)
                      for s in self._starts(points)]
            start = min(coarse, key=lambda r: r[1])[0]
        return self._fit_assigned(points, np.asarray(start, dtype=float))

    def _starts(self, points):
        body = self.body
        pose = body.rest_pose()
        root = body.joint_names[0]
        pelvis = [i for i, m in enumerate(body.markers) if m.joint == root]
        centre = np.nanmean(points[pelvis] if pelvis and np.all(np.isfinite(points[pelvis]))
                            else points, axis=0)
        pose[:3] = centre - body.offsets[0]
        for yaw in np.linspace(-np.pi, np.pi, self.n_yaw_starts, endpoint=False):
            p = pose.copy()
            if self._yaw is not None:
                p[self._yaw] = yaw
            yield body.clip(p)

    def _fit_assigned(self, points, start):
        target = self.assign(start, points)
        pose, rms = self.solve(target, start)
        model = self.chain.markers(pose)
        for i, j in self.pairs:  # a pair fitted badly may have been assigned the wrong way
            bad = np.linalg.norm(model[[i, j]] - target[[i, j]], axis=-1)
            if not np.all(np.isfinite(bad)) or bad.max() < self.flip_m:
                continue
            flipped = target.copy()
            flipped[[i, j]] = target[[j, i]]
            other = self.solve(flipped, start)
            if other[1] < rms:
                (pose, rms), target = other, flipped
        return pose, rms

    def solve(self, target, start, *, max_iter=None):
        """Fit a pose to labelled targets from ``start`` (see the module docstring).

        Parameters
        ----------
        target : np.ndarray [shape=(M, 3)]
            One point per marker, NaN where missing.
        start : np.ndarray [shape=(n_dof,)]
        max_iter : int, optional
            Default ``self.max_iter``.

        Returns
        -------
        pose : np.ndarray [shape=(n_dof,)]
        rms_m : float
            RMS marker residual over the targets present (inf when none).
        """
        body = self.body
        seen = np.all(np.isfinite(target), axis=-1)
        if not np.any(seen):
            return body.clip(np.asarray(start, dtype=float)), float("inf")
        tgt, w = target[seen], self.prior_weight
        lo, hi = body.clip_lower, body.clip_upper   # the root rotation is unbounded
        x0 = body.clip(np.asarray(start, dtype=float))

        def evaluate(x):
            X, dX = self.chain.jacobian(x)
            r = X[seen] - tgt
            return float(np.sum(r * r) + w * w * np.sum((x - x0) ** 2)), r, dX[seen]

        x, damping = x0, _DAMPING
        f, r, dX = evaluate(x)
        for _ in range(max_iter or self.max_iter):
            J = dX.reshape(-1, body.n_dof)
            g = J.T @ r.reshape(-1) + w * w * (x - x0)
            H = J.T @ J + w * w * np.eye(body.n_dof)
            free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
            Hf = H[np.ix_(free, free)]
            while True:
                step = np.zeros(body.n_dof)
                step[free] = -np.linalg.solve(Hf + damping * np.diag(np.diag(Hf) + 1e-9),
                                              g[free])
                x_new = np.clip(x + step, lo, hi)
                trial = evaluate(x_new)
                if trial[0] < f or damping > 1e8:
                    break
                damping *= _UP
            if trial[0] >= f:
                break
            converged = (f - trial[0] <= _COST_TOL * f
                         or np.abs(x_new - x).max() < _STEP_TOL)
            x, (f, r, dX), damping = x_new, trial, damping / _DOWN
            if converged:
                break
        return body.clip(x), float(np.sqrt(np.mean(np.sum(r * r, axis=-1))))
