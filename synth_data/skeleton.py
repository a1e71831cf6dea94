"""The world's reading of ``body.json``: the dancer's joint tree, DoF layout and markers.

The world builds its dancer from the same ``body.json`` the system reads, but shares no
code with the system's reading of it (:mod:`dancebench.body`), so a mistake in either
shows up in the scores instead of cancelling out. A :class:`Skeleton` only parses and
validates the spec; it has no kinematics of its own: joint and marker positions come
from MuJoCo (:meth:`synth_data.humanoid.Humanoid.kinematics`).

The spec (docs/take-format.md, schema 1) is a tree of joints listed parents first, each with a
``kind``: ``free`` (the root only: translation then exponential map, 6 DoF), ``ball``
(exponential map, 3 DoF), ``hinge`` (one angle about a unit ``axis``, 1 DoF) or
``fixed`` (0 DoF); an ``offset`` (m) in the parent's frame at rest; a list of DoF in
joint order, each with a ``name``, a ``group`` (:data:`GROUPS`), its ``joint``, a
``role`` (``translation``, ``expmap`` or ``hinge``) and box ``limits``; and coloured
``markers`` rigid to a joint (``offset`` in the joint frame, ``rgb`` 0-255).

This module offers :class:`Skeleton` and :data:`GROUPS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth_data.errors import InputError

BODY_SCHEMA = 1
#: The DoF groups of a body, each modelled apart by the paper's HMMs.
GROUPS = ("torso", "upper", "lower")
#: Joint kind -> number of DoF (and the DoF roles it carries, in order).
KIND_ROLES = {"free": ("translation",) * 3 + ("expmap",) * 3, "ball": ("expmap",) * 3,
              "hinge": ("hinge",), "fixed": ()}


@dataclass(frozen=True)
class Dof:
    """One degree of freedom: name, body group, joint, role and limits (m or rad)."""

    name: str
    group: str
    joint: str
    role: str
    limits: tuple[float, float]


@dataclass(frozen=True)
class Marker:
    """A coloured marker rigid to a joint: offset in the joint frame (m), RGB 0-255."""

    name: str
    joint: str
    offset: tuple[float, float, float]
    rgb: tuple[int, int, int]


def _vector(value, n, what):
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InputError(f"{what}: {value!r} is not {n} finite numbers")
    return v


class Skeleton:
    """A dancer as the world reads ``body.json``: joints, DoF and markers, validated.

    Parameters
    ----------
    spec : dict
        The parsed ``body.json`` (see the module docstring).
    source : str
        Where the spec came from, named in error messages.

    Attributes
    ----------
    name : str
    joint_names : list of str
    parents : np.ndarray [shape=(J,)]
        Parent index of every joint, -1 for the root.
    offsets : np.ndarray [shape=(J, 3)]
        Offset of every joint in its parent's frame (m).
    kinds : list of str
    axes : np.ndarray [shape=(J, 3)]
        Hinge axes (zero for other kinds).
    dofs : list of Dof
    dof_slices : list of slice
        The DoF of every joint in the DoF vector.
    markers : list of Marker
    lower, upper : np.ndarray [shape=(n_dof,)]
        Box limits of the DoF.

    Raises
    ------
    InputError
        A key is missing or malformed; the message names the key and what was expected.
    """

    def __init__(self, spec, *, source="body spec"):
        self.source = str(source)
        self.spec = spec
        self._parse(spec)

    def _fail(self, what):
        raise InputError(f"{self.source}: {what}")

    def _get(self, table, key, where):
        if not isinstance(table, dict) or key not in table:
            self._fail(f"{where} lacks key {key!r}")
        return table[key]

    def _parse(self, spec):
        if not isinstance(spec, dict) or spec.get("schema") != BODY_SCHEMA:
            got = spec.get("schema") if isinstance(spec, dict) else type(spec).__name__
            self._fail(f"key 'schema' is {got!r}, expected {BODY_SCHEMA}")
        self.name = str(spec.get("name", "body"))
        joints = self._get(spec, "joints", "the spec")
        if not isinstance(joints, list) or not joints:
            self._fail("key 'joints' must be a non-empty list")
        self.joint_names = [str(self._get(j, "name", f"joints[{i}]"))
                            for i, j in enumerate(joints)]
        index = {n: i for i, n in enumerate(self.joint_names)}
        if len(index) != len(joints):
            self._fail(f"key 'joints' has duplicate names: {self.joint_names}")
        J = len(joints)
        self.parents = np.full(J, -1, dtype=int)
        self.offsets = np.zeros((J, 3))
        self.axes = np.zeros((J, 3))
        self.kinds = []
        for i, j in enumerate(joints):
            where = f"joint {self.joint_names[i]!r}"
            kind = self._get(j, "kind", where)
            if kind not in KIND_ROLES or (kind == "free") != (i == 0):
                self._fail(f"{where}: key 'kind' is {kind!r}, expected one of "
                           f"{sorted(KIND_ROLES)} ('free' for the first joint only)")
            parent = j.get("parent")
            if i == 0 and parent is not None:
                self._fail(f"{where}: key 'parent' is {parent!r}, expected null for the root")
            if i > 0:
                if index.get(parent, J) >= i:
                    self._fail(f"{where}: key 'parent' is {parent!r}, expected a joint "
                               "listed before it")
                self.parents[i] = index[parent]
            self.offsets[i] = _vector(j.get("offset", (0.0, 0.0, 0.0)), 3,
                                      f"{self.source}: {where} key 'offset'")
            self.kinds.append(kind)
            if kind == "hinge":
                axis = _vector(self._get(j, "axis", where), 3,
                               f"{self.source}: {where} key 'axis'")
                if abs(np.linalg.norm(axis) - 1.0) > 1e-9:
                    self._fail(f"{where}: key 'axis' {axis.tolist()} is not a unit vector")
                self.axes[i] = axis
        self._parse_dofs(self._get(spec, "dofs", "the spec"))
        self.markers = []
        for k, m in enumerate(spec.get("markers", [])):
            where = f"markers[{k}]"
            joint = self._get(m, "joint", where)
            if joint not in index:
                self._fail(f"{where}: key 'joint' is {joint!r}, expected one of "
                           f"{self.joint_names}")
            offset = _vector(self._get(m, "offset", where), 3, f"{self.source}: {where} offset")
            rgb = _vector(self._get(m, "rgb", where), 3, f"{self.source}: {where} rgb")
            if np.any((rgb < 0) | (rgb > 255)):
                self._fail(f"{where}: key 'rgb' {rgb.tolist()} is not within 0-255")
            self.markers.append(Marker(str(self._get(m, "name", where)), joint,
                                       tuple(offset.tolist()), tuple(int(c) for c in rgb)))

    def _parse_dofs(self, dofs):
        roles = [r for kind in self.kinds for r in KIND_ROLES[kind]]
        owners = [n for n, kind in zip(self.joint_names, self.kinds, strict=True)
                  for _ in KIND_ROLES[kind]]
        if not isinstance(dofs, list) or len(dofs) != len(roles):
            n = len(dofs) if isinstance(dofs, list) else dofs
            self._fail(f"key 'dofs' lists {n} DoF, the joint kinds need {len(roles)}")
        self.dofs = []
        for k, (d, role, joint) in enumerate(zip(dofs, roles, owners, strict=True)):
            where = f"dofs[{k}]"
            fields = {key: self._get(d, key, where)
                      for key in ("name", "group", "joint", "role", "limits")}
            if fields["group"] not in GROUPS:
                self._fail(f"{where}: key 'group' is {fields['group']!r}, expected one of "
                           f"{GROUPS}")
            if fields["joint"] != joint or fields["role"] != role:
                self._fail(f"{where}: joint {fields['joint']!r} role {fields['role']!r}, "
                           f"expected joint {joint!r} role {role!r} (DoF in joint order)")
            limits = _vector(fields["limits"], 2, f"{self.source}: {where} key 'limits'")
            if not limits[0] < limits[1]:
                self._fail(f"{where}: key 'limits' {limits.tolist()} is not increasing")
            self.dofs.append(Dof(str(fields["name"]), fields["group"], joint, role,
                                 (float(limits[0]), float(limits[1]))))
        sizes = np.cumsum([0] + [len(KIND_ROLES[k]) for k in self.kinds])
        self.dof_slices = [slice(int(a), int(b)) for a, b in zip(sizes[:-1], sizes[1:],
                                                                   strict=True)]
        self.lower = np.array([d.limits[0] for d in self.dofs])
        self.upper = np.array([d.limits[1] for d in self.dofs])

    @property
    def n_dof(self):
        """Number of DoF."""
        return len(self.dofs)

    @property
    def dof_names(self):
        """DoF names in DoF order."""
        return [d.name for d in self.dofs]

    def group_indices(self, group):
        """Indices of the DoF of one group of :data:`GROUPS`."""
        if group not in GROUPS:
            raise InputError(f"group {group!r} not one of {GROUPS}")
        return np.array([i for i, d in enumerate(self.dofs) if d.group == group], dtype=int)

    def joint_index(self, name):
        """Index of a joint by name."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise InputError(f"{self.source}: no joint {name!r}; joints: "
                             f"{', '.join(self.joint_names)}") from None

    def clip(self, angles):
        """DoF values projected into the box limits, shape of ``angles`` (..., n_dof)."""
        return np.clip(angles, self.lower, self.upper)

    def rest_pose(self):
        """All rotations zero, the root at the spec's ``rest_root`` (m) or the origin."""
        pose = np.zeros(self.n_dof)
        pose[:3] = self.spec.get("rest_root", (0.0, 0.0, 0.0))
        return self.clip(pose)

    def to_dict(self):
        """The ``body.json`` dict it was read from."""
        return self.spec

    def __repr__(self):
        return f"Skeleton({self.name!r}, {len(self.joint_names)} joints, {self.n_dof} DoF)"
