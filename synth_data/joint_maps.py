"""Joint maps: which joint of a motion-capture skeleton stands where a body joint stands.

A *joint map* names, for every joint of the default body that the retargeting reads
(:data:`MAPPED_JOINTS`: pelvis, neck, head, shoulders, elbows, wrists, hips, knees,
ankles), the BVH joint at the same anatomical place: the joint whose *origin* is that
body joint's centre (for CMU the upper-arm joint ``lShldr`` is ``l_shoulder``, the
forearm joint ``lForeArm`` is ``l_elbow``). A map says nothing about axes or rest
frames: those come from the file (:mod:`synth_data.retarget`).

Built-in maps (:data:`BUILTIN_MAPS`):

- ``cmu``: the CMU Graphics Lab database in its common BVH conversion (``hip``,
  ``abdomen``, ``lShldr``, ``lForeArm``, ``lThigh``, ``lShin``, ``lFoot``, ...).
- ``bandai``: the Bandai-Namco-Research-Motiondataset (``Hips``, ``Spine``, ``Chest``,
  ``Neck``, ``Head``, ``UpperArm_L``, ``LowerArm_L``, ``Hand_L``, ``UpperLeg_L``,
  ``LowerLeg_L``, ``Foot_L``; under a ``joint_Root``).
- ``mixamo``: Adobe Mixamo rigs (``mixamorig:Hips``, ``LeftArm``, ``LeftForeArm``,
  ``LeftUpLeg``, ``LeftLeg``, ``LeftFoot``, ...); the same names without the
  ``mixamorig:`` namespace are used by other datasets (e.g. LAFAN1).

Names match exactly, or else after dropping a namespace prefix (everything up to the
last ``:``) on both sides, if that leaves exactly one candidate. ``auto`` picks the
built-in map all of whose joints the file has.

A user map is a TOML file with a ``[joints]`` table, body joint = BVH joint::

    [joints]
    pelvis = "Hips"
    neck = "Neck"
    head = "Head"
    l_shoulder = "LeftArm"   # the joint at the left shoulder (upper arm's origin)
    ...

This module offers :class:`JointMap`, :data:`BUILTIN_MAPS`, :data:`MAPPED_JOINTS`,
:func:`load_joint_map`, :func:`choose_joint_map` and :func:`map_template`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from synth_data.errors import InputError

#: Body joints a map must name, in the order of :func:`map_template`.
MAPPED_JOINTS = ("pelvis", "neck", "head",
                 "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist",
                 "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle")


@dataclass(frozen=True)
class JointMap:
    """Body joint -> BVH joint name (see the module docstring).

    Attributes
    ----------
    name : str
        ``cmu``, ``bandai``, ``mixamo`` or the TOML file's path.
    joints : dict
        Every name of :data:`MAPPED_JOINTS` -> a BVH joint name.
    """

    name: str
    joints: dict

    def resolve(self, clip):
        """Body joint -> joint index in ``clip``; an error naming what the file lacks.

        Parameters
        ----------
        clip : synth_data.bvh.BvhClip

        Returns
        -------
        dict
            Body joint name -> index into ``clip.joints``.

        Raises
        ------
        InputError
            The map names a joint the file lacks (all such joints are listed).
        """
        found, missing = {}, []
        for body_joint, name in self.joints.items():
            index = _find(clip.joints, name)
            if index is None:
                missing.append(f"{body_joint} = {name!r}")
            else:
                found[body_joint] = index
        if missing:
            raise InputError(f"{clip.source}: joint map {self.name!r} names joints the file "
                             f"lacks: {', '.join(missing)}; joints in the file: "
                             f"{', '.join(clip.joints)}")
        return found


def _short(name):
    return name.rsplit(":", 1)[-1]


def _find(names, name):
    if name in names:
        return names.index(name)
    hits = [i for i, n in enumerate(names) if _short(n) == _short(name)]
    return hits[0] if len(hits) == 1 else None


def _sided(common, **limbs):
    """A full map: the unsided joints, and a name pattern per sided body joint.

    The patterns hold ``{s}`` (``l``/``r``), ``{S}`` (``L``/``R``) or ``{Side}``
    (``Left``/``Right``) for the side.
    """
    joints = dict(common)
    for s, S, Side in (("l", "L", "Left"), ("r", "R", "Right")):
        joints.update({f"{s}_{j}": name.format(s=s, S=S, Side=Side) for j, name in limbs.items()})
    return joints


#: The built-in maps (see the module docstring).
BUILTIN_MAPS = {
    "cmu": JointMap("cmu", _sided(
        {"pelvis": "hip", "neck": "neck", "head": "head"}, shoulder="{s}Shldr",
        elbow="{s}ForeArm", wrist="{s}Hand", hip="{s}Thigh", knee="{s}Shin", ankle="{s}Foot")),
    "bandai": JointMap("bandai", _sided(
        {"pelvis": "Hips", "neck": "Neck", "head": "Head"}, shoulder="UpperArm_{S}",
        elbow="LowerArm_{S}", wrist="Hand_{S}", hip="UpperLeg_{S}", knee="LowerLeg_{S}",
        ankle="Foot_{S}")),
    "mixamo": JointMap("mixamo", _sided(
        {"pelvis": "mixamorig:Hips", "neck": "mixamorig:Neck", "head": "mixamorig:Head"},
        shoulder="mixamorig:{Side}Arm", elbow="mixamorig:{Side}ForeArm",
        wrist="mixamorig:{Side}Hand", hip="mixamorig:{Side}UpLeg", knee="mixamorig:{Side}Leg",
        ankle="mixamorig:{Side}Foot")),
}


def map_template():
    """A TOML joint-map template listing every body joint to fill in."""
    lines = ["[joints]"] + [f'{j} = "..."' for j in MAPPED_JOINTS]
    return "\n".join(lines)


def load_joint_map(path):
    """Read a user joint map (TOML, see the module docstring).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    JointMap

    Raises
    ------
    InputError
        Missing or unreadable file, no ``[joints]`` table, a body joint missing or
        unknown, a value that is not a string.
    """
    path = Path(path)
    try:
        spec = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: joint map not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a TOML joint map ({exc})") from None
    table = spec.get("joints")
    if not isinstance(table, dict):
        raise InputError(f"{path}: expected a [joints] table of body joint = BVH joint, "
                         f"like:\n{map_template()}")
    unknown = sorted(set(table) - set(MAPPED_JOINTS))
    missing = [j for j in MAPPED_JOINTS if j not in table]
    bad = [k for k, v in table.items() if not isinstance(v, str)]
    if unknown or missing or bad:
        raise InputError(f"{path}: [joints] must name every body joint once as a string; "
                         f"unknown: {unknown}, missing: {missing}, not strings: {bad}; "
                         f"expected the keys {', '.join(MAPPED_JOINTS)}")
    return JointMap(str(path), {j: table[j] for j in MAPPED_JOINTS})


def choose_joint_map(clip, *, skeleton="auto", joint_map=None):
    """The joint map to retarget ``clip`` with.

    Parameters
    ----------
    clip : synth_data.bvh.BvhClip
    skeleton : str
        ``auto`` (the built-in map whose joints the file has), ``cmu``, ``bandai`` or
        ``mixamo``; ignored when ``joint_map`` is given.
    joint_map : str or Path, optional
        A user TOML map (:func:`load_joint_map`).

    Returns
    -------
    JointMap

    Raises
    ------
    InputError
        An unknown skeleton name; ``auto`` with no complete built-in map (the message
        lists the file's joints and how to write a map).
    """
    if joint_map is not None:
        return load_joint_map(joint_map)
    if skeleton in BUILTIN_MAPS:
        return BUILTIN_MAPS[skeleton]
    if skeleton != "auto":
        raise InputError(f"skeleton {skeleton!r}: expected auto, {', '.join(BUILTIN_MAPS)}, "
                         "or a user map with --joint-map MAP.toml")
    complete = [m for m in BUILTIN_MAPS.values()
                if all(_find(clip.joints, n) is not None for n in m.joints.values())]
    if complete:
        return complete[0]
    raise InputError(
        f"{clip.source}: unknown skeleton; its joints are not those of any built-in map "
        f"({', '.join(BUILTIN_MAPS)}). Joints in the file: {', '.join(clip.joints)}. "
        "Write a joint map naming, for each body joint, the file's joint at that place "
        "(the shoulder is the upper arm's joint, the elbow the forearm's, the hip the "
        f"thigh's, ...; docs/bvh.md) and pass it with --joint-map MAP.toml:\n{map_template()}")
