"""The MuJoCo humanoid: an MJCF model built from ``body.json``, the world's kinematics.

The ground truth of every take comes from MuJoCo: the world has no forward kinematics
of its own, and shares none with the system's NumPy exp-map kinematics
(:mod:`dancebench.body`); a test checks that both agree on the same ``body.json``.
The body is read by :class:`synth_data.skeleton.Skeleton`. One MuJoCo body per joint,
placed at the joint's offset in its parent, with

- the root as a free joint: ``qpos = (x, y, z) + offset, quaternion``;
- ball joints: a unit quaternion ``(w, x, y, z)`` converted exactly from the exp-map
  ``v``: ``(cos(|v|/2), sin(|v|/2) v/|v|)``;
- hinge joints about their ``axis`` with the DoF's limits as joint range;
- fixed joints: no MuJoCo joint.

Visual geoms (no collisions, ``contype = conaffinity = 0``): one sphere of radius
``marker_radius_m`` per marker, in the marker's colour (geom group 1, with a site of the
same name at its centre), and one capsule per segment (group 0, skin grey) from parent
to child joint, shortened at each end that carries a marker by the capsule radius plus
the marker radius plus a small gap, so every marker ball shows from all sides and is
hidden only by other limbs. Segments too short for that have no capsule. Capsule radii
come from :func:`synth_data.bodies.limb_radii` by joint-name suffix. A grey floor plane
lies at z = 0.

This module offers :func:`build_mjcf` and :class:`Humanoid` (``qpos``, ``positions``,
``kinematics``, ``geoms``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from synth_data.bodies import limb_radii
from synth_data.errors import InputError

SKIN_RGBA = (0.62, 0.60, 0.58, 1.0)
FLOOR_RGBA = (0.45, 0.45, 0.47, 1.0)
MARKER_GAP_M = 0.005
DEFAULT_LIMB_RADIUS_M = 0.05


def expmap_to_quat(v):
    """Unit quaternions ``(w, x, y, z)`` from exponential maps, vectorised.

    Parameters
    ----------
    v : np.ndarray [shape=(..., 3)]

    Returns
    -------
    q : np.ndarray [shape=(..., 4)]
    """
    v = np.asarray(v, dtype=float)
    theta = np.linalg.norm(v, axis=-1)
    half = theta / 2
    small = theta < 1e-8
    # sin(theta/2)/theta -> 1/2 - theta^2/48 near zero
    s = np.where(small, 0.5 - theta**2 / 48.0, np.sin(half) / np.where(small, 1.0, theta))
    return np.concatenate([np.cos(half)[..., None], s[..., None] * v], axis=-1)


def _fmt(values):
    return " ".join(repr(float(x)) for x in values)


def _limb_radius(joint_name):
    return limb_radii().get(joint_name.split("_")[-1], DEFAULT_LIMB_RADIUS_M)


def build_mjcf(body):
    """The MJCF XML of a body.

    Parameters
    ----------
    body : synth_data.skeleton.Skeleton

    Returns
    -------
    xml : str
    """
    marker_r = float(body.spec.get("marker_radius_m", 0.035))
    marked = {m.joint for m in body.markers}
    root = ET.Element("mujoco", model=f"dancebench_{body.name}")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", gravity="0 0 0")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "geom", name="floor", type="plane", size="6 6 0.1",
                  rgba=_fmt(FLOOR_RGBA), contype="0", conaffinity="0", group="2")
    elements = {}
    limits = {d.name: d.limits for d in body.dofs}
    for i, name in enumerate(body.joint_names):
        parent = world if i == 0 else elements[body.joint_names[body.parents[i]]]
        pos = (0.0, 0.0, 0.0) if i == 0 else body.offsets[i]
        el = ET.SubElement(parent, "body", name=name, pos=_fmt(pos))
        elements[name] = el
        kind = body.kinds[i]
        dofs = body.dofs[body.dof_slices[i]]
        if kind == "free":
            ET.SubElement(el, "freejoint", name=name)
        elif kind == "ball":
            ET.SubElement(el, "joint", name=name, type="ball")
        elif kind == "hinge":
            ET.SubElement(el, "joint", name=name, type="hinge", axis=_fmt(body.axes[i]),
                          range=_fmt(limits[dofs[0].name]))
        if i > 0:
            _add_segment(parent, name, body.offsets[i],
                         start_marked=body.joint_names[body.parents[i]] in marked,
                         end_marked=name in marked, marker_r=marker_r)
    for m in body.markers:
        el = elements[m.joint]
        rgba = [c / 255 for c in m.rgb] + [1.0]
        ET.SubElement(el, "geom", name=f"marker_{m.name}", type="sphere", size=repr(marker_r),
                      pos=_fmt(m.offset), rgba=_fmt(rgba), contype="0", conaffinity="0",
                      group="1")
        ET.SubElement(el, "site", name=m.name, pos=_fmt(m.offset), size=repr(marker_r))
    return ET.tostring(root, encoding="unicode")


def _add_segment(parent_el, name, offset, *, start_marked, end_marked, marker_r):
    radius = _limb_radius(name)
    length = float(np.linalg.norm(offset))
    trim = radius + marker_r + MARKER_GAP_M
    a, b = start_marked * trim, length - end_marked * trim
    if b - a <= 1e-6:
        return
    direction = np.asarray(offset, dtype=float) / length
    ET.SubElement(parent_el, "geom", name=f"limb_{name}", type="capsule", size=repr(radius),
                  fromto=_fmt(np.concatenate([a * direction, b * direction])),
                  rgba=_fmt(SKIN_RGBA), contype="0", conaffinity="0", group="0")


class Humanoid:
    """A body as a MuJoCo model: ground-truth joint, marker and geom poses.

    Parameters
    ----------
    body : synth_data.skeleton.Skeleton

    Attributes
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    geom_names : list of str
        Every geom, in MuJoCo order.
    """

    def __init__(self, body):
        self.body = body
        self.xml = build_mjcf(body)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.geom_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
                           for g in range(m.ngeom)]
        self._body_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
                          for n in body.joint_names]
        self._site_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, mk.name)
                          for mk in body.markers]
        self._qpos_adr = []
        for name, kind in zip(body.joint_names, body.kinds, strict=True):
            if kind == "fixed":
                self._qpos_adr.append(None)
            else:
                jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
                self._qpos_adr.append(int(m.jnt_qposadr[jid]))

    def qpos(self, angles):
        """MuJoCo generalised coordinates from DoF values.

        Parameters
        ----------
        angles : np.ndarray [shape=(T, n_dof)]

        Returns
        -------
        qpos : np.ndarray [shape=(T, nq)]
        """
        angles = np.asarray(angles, dtype=float)
        if angles.ndim != 2 or angles.shape[1] != self.body.n_dof:
            raise InputError(f"angles of shape {angles.shape}: expected (T, {self.body.n_dof})")
        q = np.zeros((len(angles), self.model.nq))
        for i, (kind, sl) in enumerate(zip(self.body.kinds, self.body.dof_slices, strict=True)):
            adr = self._qpos_adr[i]
            if kind == "free":
                q[:, adr:adr + 3] = angles[:, sl.start:sl.start + 3] + self.body.offsets[0]
                q[:, adr + 3:adr + 7] = expmap_to_quat(angles[:, sl.start + 3:sl.stop])
            elif kind == "ball":
                q[:, adr:adr + 4] = expmap_to_quat(angles[:, sl])
            elif kind == "hinge":
                q[:, adr] = angles[:, sl.start]
        return q

    def positions(self, angles):
        """Ground-truth joint and marker positions by ``mj_kinematics``, frame by frame.

        Parameters
        ----------
        angles : np.ndarray [shape=(T, n_dof)]

        Returns
        -------
        joints : np.ndarray [shape=(T, J, 3)]
            Joint centres (m, world frame).
        markers : np.ndarray [shape=(T, M, 3)]
            Marker centres (the sites).
        """
        joints, markers, _ = self._run(angles, poses=False)
        return joints, markers

    def kinematics(self, angles):
        """Ground-truth positions and geom poses by ``mj_kinematics``, frame by frame.

        Parameters
        ----------
        angles : np.ndarray [shape=(T, n_dof)]

        Returns
        -------
        joints : np.ndarray [shape=(T, J, 3)]
            Joint centres (m, world frame).
        markers : np.ndarray [shape=(T, M, 3)]
            Marker centres (the sites).
        geom_poses : np.ndarray [shape=(T, G, 4, 4)]
            World pose of every geom, in :attr:`geom_names` order.
        """
        return self._run(angles, poses=True)

    def _run(self, angles, *, poses):
        q = self.qpos(angles)
        T, m, d = len(q), self.model, self.data
        joints = np.empty((T, len(self._body_ids), 3))
        markers = np.empty((T, len(self._site_ids), 3))
        geom_poses = np.broadcast_to(np.eye(4), (T, m.ngeom, 4, 4)).copy() if poses else None
        for t in range(T):
            d.qpos[:] = q[t]
            mujoco.mj_kinematics(m, d)
            joints[t] = d.xpos[self._body_ids]
            markers[t] = d.site_xpos[self._site_ids]
            if poses:
                geom_poses[t, :, :3, :3] = d.geom_xmat.reshape(-1, 3, 3)
                geom_poses[t, :, :3, 3] = d.geom_xpos
        return joints, markers, geom_poses

    def geoms(self):
        """Shape of every geom for a renderer.

        Returns
        -------
        list of dict
            ``{"name", "type" ("plane", "sphere", "capsule"), "size" (MuJoCo geom_size),
            "rgba", "group"}`` in :attr:`geom_names` order.
        """
        types = {mujoco.mjtGeom.mjGEOM_PLANE: "plane", mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
                 mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule"}
        m = self.model
        return [{"name": self.geom_names[g], "type": types[int(m.geom_type[g])],
                 "size": m.geom_size[g].tolist(), "rgba": m.geom_rgba[g].tolist(),
                 "group": int(m.geom_group[g])} for g in range(m.ngeom)]
