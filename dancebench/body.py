"""The articulated body: ``body.json`` as data, and forward kinematics by exponential maps.

The subject is a tree of joints (Bregler & Malik 1998). Each joint has a parent, an
offset in metres in its parent's frame at the rest pose, and a kind:

- ``free`` (the root): translation ``(x, y, z)`` in the world frame followed by a
  rotation as an exponential map ``(rx, ry, rz)`` -- 6 DoF;
- ``ball``: a rotation as an exponential map -- 3 DoF;
- ``hinge``: a rotation by one angle about a fixed unit ``axis`` in the joint frame -- 1 DoF;
- ``fixed``: rigid to its parent -- 0 DoF.

Conventions: world frame z-up, metres, radians. At the rest pose (all rotations
zero) the body frame has x forward, y to the body's left and z up; limbs hang down.
A joint's world rotation is ``R_parent @ R_local`` and its world position is
``p_parent + R_parent @ offset``. Markers sit at ``p_joint + R_joint @ offset``.

The DoF vector (22 values for the default body) lists the DoF of every joint in joint
order; each DoF has a name, a group (``torso``, ``upper``, ``lower``) and box limits.
Exponential-map limits are box limits on the three components; those of the root
rotation are read but never enforced (:meth:`Body.clip`), so the root turns freely.

This module offers

- :class:`Body` -- the parsed ``body.json``, with :meth:`Body.fk` and :meth:`Body.markers`
  vectorised over any leading shape of poses, :meth:`Body.clip` and
  :meth:`Body.random_poses`;
- rotations by exponential maps are :mod:`dancebench.rotations`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.errors import InputError
from dancebench.files import read_json, short_repr
from dancebench.rotations import expmap_to_matrix, normalise_expmap

BODY_SCHEMA = 1
GROUPS = ("torso", "upper", "lower")
JOINT_KINDS = {"free": 6, "ball": 3, "hinge": 1, "fixed": 0}
ROLES = ("translation", "expmap", "hinge")


@dataclass(frozen=True)
class Dof:
    """One degree of freedom: its name, body group, joint, role and limits (m or rad)."""

    name: str
    group: str
    joint: str
    role: str  # "translation", "expmap" or "hinge"
    limits: tuple[float, float]


@dataclass(frozen=True)
class Marker:
    """A coloured marker rigid to a joint: offset in the joint frame (m), colour (RGB 0-255)."""

    name: str
    joint: str
    offset: tuple[float, float, float]
    rgb: tuple[int, int, int]


class Body:
    """The subject described by ``body.json``.

    Parameters
    ----------
    spec : dict
        The parsed JSON: ``{"schema", "name", "joints": [{"name", "parent", "kind",
        "offset", ["axis"]}], "dofs": [{"name", "group", "joint", "role", "limits"}],
        "markers": [{"name", "joint", "offset", "rgb"}]}``. Validated on construction.
    source : str, optional
        Where the spec came from, for error messages.
    """

    def __init__(self, spec, *, source="body.json"):
        self.source = str(source)
        self.spec = spec
        self._parse(spec)

    # ------------------------------------------------------------------ parsing
    def _fail(self, what):
        raise InputError(f"{self.source}: {what}")

    def _entries(self, spec, key, fields):
        """The list ``spec[key]`` of objects, each with ``fields`` of the right types."""
        items = spec.get(key, [])
        if not isinstance(items, list):
            self._fail(f"{key} = {short_repr(items)}, expected a list of objects")
        for k, item in enumerate(items):
            if not isinstance(item, dict):
                self._fail(f"{key}[{k}] = {short_repr(item)}, expected an object with {fields}")
            for f, types in fields.items():
                if f not in item or not isinstance(item[f], types):
                    got = short_repr(item[f]) if f in item else "missing"
                    self._fail(f"{key}[{k}] {f}: {got}, expected "
                               + " or ".join(t.__name__ for t in types))
        return items

    def _numbers(self, value, n, where):
        """``value`` as ``n`` finite numbers (booleans are not numbers)."""
        ok = (isinstance(value, list | tuple) and len(value) == n
              and all(isinstance(x, int | float) and not isinstance(x, bool) for x in value))
        vector = np.array(value, dtype=float) if ok else None
        if not ok or not np.all(np.isfinite(vector)):
            self._fail(f"{where} = {short_repr(value)}, expected {n} finite numbers")
        return vector

    def _parse_joints(self, spec):
        """Joint names, parents, kinds, offsets and hinge axes; returns name -> index."""
        joints = self._entries(spec, "joints", {"name": (str,), "kind": (str,),
                                                "parent": (str, type(None))})
        if not joints:
            self._fail("no joints")
        self.joint_names = [j["name"] for j in joints]
        index = {n: i for i, n in enumerate(self.joint_names)}
        if len(index) != len(joints):
            self._fail("duplicate joint names")
        self.parents = np.full(len(joints), -1, dtype=int)
        self.offsets = np.zeros((len(joints), 3))
        self.kinds, self.axes = [], np.zeros((len(joints), 3))
        for i, j in enumerate(joints):
            parent = j.get("parent")
            if i == 0:
                if parent is not None or j.get("kind") != "free":
                    self._fail("the first joint must be the free root with parent null")
            elif index.get(parent, i) >= i:
                self._fail(f"joint {j['name']!r}: parent {parent!r} must be listed before it")
            else:
                self.parents[i] = index[parent]
            kind = j.get("kind")
            if kind not in JOINT_KINDS or (kind == "free" and i != 0):
                self._fail(f"joint {j['name']!r}: kind {kind!r} not one of "
                           f"{sorted(JOINT_KINDS)} (free only for the root)")
            self.kinds.append(kind)
            self.offsets[i] = self._numbers(j.get("offset", [0.0, 0.0, 0.0]), 3,
                                            f"joint {j['name']!r} offset")
            if kind == "hinge":
                axis = self._numbers(j.get("axis", [0, 0, 0]), 3, f"joint {j['name']!r} axis")
                if abs(np.linalg.norm(axis) - 1.0) > 1e-9:
                    self._fail(f"joint {j['name']!r}: hinge axis {axis.tolist()} is not unit")
                self.axes[i] = axis
        return index

    def _parse(self, spec):
        if not isinstance(spec, dict) or spec.get("schema") != BODY_SCHEMA:
            got = spec.get("schema") if isinstance(spec, dict) else spec
            self._fail(f"expected a body spec with schema {BODY_SCHEMA}, got schema "
                       f"{short_repr(got)}")
        self.name = spec.get("name", "body")
        if not isinstance(self.name, str):
            self._fail(f"name = {short_repr(self.name)}, expected a string")
        if "rest_root" in spec:
            self._numbers(spec["rest_root"], 3, "rest_root")
        index = self._parse_joints(spec)
        expected = sum(JOINT_KINDS[k] for k in self.kinds)
        dofs = self._entries(spec, "dofs", {"name": (str,), "group": (str,), "joint": (str,),
                                            "role": (str,), "limits": (list,)})
        if len(dofs) != expected:
            self._fail(f"{len(dofs)} DoF listed but the joint kinds need {expected}")
        self.dofs = [Dof(d["name"], d["group"], d["joint"], d["role"],
                         tuple(self._numbers(d["limits"], 2, f"DoF {d['name']!r} limits")))
                     for d in dofs]
        # DoF slice of every joint, in joint order
        self.dof_slices, start = [], 0
        for name, kind in zip(self.joint_names, self.kinds, strict=True):
            n = JOINT_KINDS[kind]
            for d in self.dofs[start:start + n]:
                if d.joint != name:
                    self._fail(f"DoF {d.name!r} belongs to joint {d.joint!r}, expected {name!r}")
            self.dof_slices.append(slice(start, start + n))
            start += n
        for d in self.dofs:
            if d.group not in GROUPS:
                self._fail(f"DoF {d.name!r}: group {d.group!r} not one of {GROUPS}")
            if d.role not in ROLES:
                self._fail(f"DoF {d.name!r}: role {d.role!r} not one of {ROLES}")
            if not d.limits[0] < d.limits[1]:
                self._fail(f"DoF {d.name!r}: limits {d.limits} are not increasing")
        self.lower = np.array([d.limits[0] for d in self.dofs])
        self.upper = np.array([d.limits[1] for d in self.dofs])
        # the root rotation is free: its file limits never clip (see clip)
        self.root_rotation = np.arange(self.dof_slices[0].start + 3, self.dof_slices[0].stop)
        self.clip_lower, self.clip_upper = self.lower.copy(), self.upper.copy()
        self.clip_lower[self.root_rotation] = -np.inf
        self.clip_upper[self.root_rotation] = np.inf
        markers = self._entries(spec, "markers", {"name": (str,), "joint": (str,)})
        for m in markers:
            rgb = m.get("rgb")
            if not (isinstance(rgb, list) and len(rgb) == 3 and all(
                    isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255
                    for c in rgb)):
                self._fail(f"marker {m['name']!r} rgb = {short_repr(rgb)}, expected 3 integers "
                           "0-255")
        self.markers = [Marker(m["name"], m["joint"],
                               tuple(self._numbers(m.get("offset"), 3,
                                                   f"marker {m['name']!r} offset")),
                               tuple(m["rgb"]))
                        for m in markers]
        for m in self.markers:
            if m.joint not in index:
                self._fail(f"marker {m.name!r} on unknown joint {m.joint!r}")
        self.marker_joints = np.array([index[m.joint] for m in self.markers], dtype=int)
        self.marker_offsets = np.array([m.offset for m in self.markers], dtype=float).reshape(-1, 3)

    # ------------------------------------------------------------------ accessors
    @property
    def n_dof(self):
        """Number of DoF (22 for the default body)."""
        return len(self.dofs)

    @property
    def n_joints(self):
        """Number of joints."""
        return len(self.joint_names)

    @property
    def dof_names(self):
        """DoF names in DoF order."""
        return [d.name for d in self.dofs]

    def group_indices(self, group):
        """Indices of the DoF of one group (``torso``, ``upper`` or ``lower``)."""
        if group not in GROUPS:
            raise InputError(f"group {group!r} not one of {GROUPS}")
        return np.array([i for i, d in enumerate(self.dofs) if d.group == group], dtype=int)

    def rotation_blocks(self):
        """Joint name, DoF slice and role of every rotational joint (``expmap`` or ``hinge``)."""
        blocks = []
        for name, kind, sl in zip(self.joint_names, self.kinds, self.dof_slices, strict=True):
            if kind == "free":
                blocks.append((name, slice(sl.start + 3, sl.stop), "expmap"))
            elif kind == "ball":
                blocks.append((name, sl, "expmap"))
            elif kind == "hinge":
                blocks.append((name, sl, "hinge"))
        return blocks

    def joint_index(self, name):
        """Index of a joint by name."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise InputError(f"{self.source}: no joint {name!r}; joints: "
                             f"{', '.join(self.joint_names)}") from None

    # ------------------------------------------------------------------ kinematics
    def local_rotations(self, angles):
        """Rotation of every joint relative to its parent.

        Parameters
        ----------
        angles : np.ndarray [shape=(..., n_dof)]

        Returns
        -------
        R : np.ndarray [shape=(..., n_joints, 3, 3)]
        """
        angles = self._check_angles(angles)
        lead = angles.shape[:-1]
        R = np.broadcast_to(np.eye(3), lead + (self.n_joints, 3, 3)).copy()
        for i, (kind, sl) in enumerate(zip(self.kinds, self.dof_slices, strict=True)):
            if kind == "free":
                R[..., i, :, :] = expmap_to_matrix(angles[..., sl.start + 3:sl.stop])
            elif kind == "ball":
                R[..., i, :, :] = expmap_to_matrix(angles[..., sl])
            elif kind == "hinge":
                R[..., i, :, :] = expmap_to_matrix(angles[..., sl] * self.axes[i])
        return R

    def fk(self, angles, *, return_rotations=False):
        """World positions of every joint.

        Parameters
        ----------
        angles : np.ndarray [shape=(..., n_dof)]
            DoF values (m, rad) in DoF order.
        return_rotations : bool
            Also return each joint's world rotation.

        Returns
        -------
        positions : np.ndarray [shape=(..., n_joints, 3)]
            Joint centres in metres, world frame.
        rotations : np.ndarray [shape=(..., n_joints, 3, 3)], optional
        """
        angles = self._check_angles(angles)
        local = self.local_rotations(angles)
        pos = np.empty(angles.shape[:-1] + (self.n_joints, 3))
        rot = np.empty_like(local)
        root = self.dof_slices[0]
        pos[..., 0, :] = angles[..., root.start:root.start + 3] + self.offsets[0]
        rot[..., 0, :, :] = local[..., 0, :, :]
        for i in range(1, self.n_joints):
            p = self.parents[i]
            pos[..., i, :] = pos[..., p, :] + rot[..., p, :, :] @ self.offsets[i]
            rot[..., i, :, :] = rot[..., p, :, :] @ local[..., i, :, :]
        return (pos, rot) if return_rotations else pos

    def marker_positions(self, angles):
        """World positions of the markers.

        Parameters
        ----------
        angles : np.ndarray [shape=(..., n_dof)]

        Returns
        -------
        markers : np.ndarray [shape=(..., n_markers, 3)]
        """
        pos, rot = self.fk(angles, return_rotations=True)
        j = self.marker_joints
        return pos[..., j, :] + np.einsum("...mij,mj->...mi", rot[..., j, :, :],
                                          self.marker_offsets)

    def clip(self, angles):
        """Re-normalise the exponential maps, then project into the joint limits.

        The root rotation is re-normalised to an angle of at most pi
        (:func:`dancebench.rotations.normalise_expmap`) and never clipped: a box on the
        components of an exponential map is no limit on a heading, and clipping it puts
        a wall at the seam where a turning dancer crosses pi. A ball joint's exponential
        map is re-normalised where the re-normalised one lies within its box (the same
        rotation), then every other DoF is box-projected into its limits.

        Parameters
        ----------
        angles : np.ndarray [shape=(..., n_dof)]

        Returns
        -------
        angles : np.ndarray [shape=(..., n_dof)]
        """
        angles = np.array(self._check_angles(angles), dtype=float)
        rot = self.root_rotation
        angles[..., rot] = normalise_expmap(angles[..., rot])
        for kind, sl in zip(self.kinds, self.dof_slices, strict=True):
            if kind == "ball":
                v = normalise_expmap(angles[..., sl])
                inside = np.all((v >= self.lower[sl]) & (v <= self.upper[sl]), axis=-1)
                angles[..., sl] = np.where(inside[..., None], v, angles[..., sl])
        return np.clip(angles, self.clip_lower, self.clip_upper)

    def within_limits(self, angles):
        """Whether each pose lies within the limits :meth:`clip` enforces."""
        return np.all((angles >= self.clip_lower) & (angles <= self.clip_upper), axis=-1)

    def rest_pose(self):
        """All rotations zero, the root at the spec's ``rest_root`` (m) or the origin."""
        pose = np.zeros(self.n_dof)
        pose[:3] = self.spec.get("rest_root", (0.0, 0.0, 0.0))
        return self.clip(pose)

    def random_poses(self, n, *, rng=None):
        """Poses drawn uniformly within the joint limits, shape ``(n, n_dof)``."""
        rng = np.random.default_rng(rng)
        return rng.uniform(self.lower, self.upper, size=(n, self.n_dof))

    def _check_angles(self, angles):
        angles = np.asarray(angles, dtype=float)
        if angles.ndim == 0 or angles.shape[-1] != self.n_dof:
            raise InputError(f"angles of shape {angles.shape} do not match the "
                             f"{self.n_dof} DoF of {self.source}")
        return angles

    # ------------------------------------------------------------------ I/O
    def to_dict(self):
        """The JSON-ready spec."""
        return self.spec

    @classmethod
    def load(cls, path):
        """Read and validate ``body.json``."""
        return cls(read_json(path, "body file"), source=path)

    def __repr__(self):
        return f"Body({self.name!r}, {self.n_joints} joints, {self.n_dof} DoF)"
