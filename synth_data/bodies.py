"""The world's dancers: a 1.75 m default humanoid and a family of proportions, 22 DoF each.

The layout follows docs/take-format.md: torso = root translation (3) + root exp-map (3); upper =
left/right shoulder exp-map (3) + elbow hinge (1); lower = left/right hip exp-map (3) +
knee hinge (1). Spine, neck and head are rigid to the pelvis. Markers sit on the 15
joint centres; left and right markers of a pair share a colour (the tracker resolves
sides), the three midline markers have colours of their own. Colours are saturated
hues spread around the CbCr plane, far from the grey of skin, floor and background.

Dancers of the family differ in proportions, never in layout, joint limits or
markers: :func:`body_spec` scales every segment by ``height_m / 1.75`` and each limb by
its own ratio (:data:`LIMBS`), then lengthens or shortens the trunk so the standing
height is ``height_m`` exactly. :func:`draw_body_spec` draws a dancer uniformly from
:data:`HEIGHT_RANGE_M` and :data:`LIMB_SCALE_RANGE` (anthropometric tables put the
middle 95 % of adult statures within about 1.50-1.95 m, and segment-to-stature ratios
within about +-10 % of their means; Winter, *Biomechanics and Motor Control of Human
Movement*, 4th ed., 2009, ch. 4).

This module offers :func:`default_body_spec`, :func:`body_spec`, :func:`draw_body_spec`
and :func:`limb_radii`.
"""

import numpy as np

from synth_data.errors import InputError

# Segment lengths (m) for a subject of about 1.75 m.
PELVIS_HEIGHT = 0.98
NECK_ABOVE_PELVIS = 0.50
HEAD_ABOVE_NECK = 0.17
SHOULDER_HALF_WIDTH = 0.19
SHOULDER_BELOW_NECK = 0.03
UPPER_ARM = 0.30
FOREARM = 0.26
HIP_HALF_WIDTH = 0.10
HIP_BELOW_PELVIS = 0.06
THIGH = 0.43
SHIN = 0.42
#: Height of the ankle joint above the floor at rest (m, default body).
ANKLE_HEIGHT = PELVIS_HEIGHT - HIP_BELOW_PELVIS - THIGH - SHIN
#: Standing height of the default body (m): pelvis, trunk, head and the crown above it.
DEFAULT_HEIGHT_M = PELVIS_HEIGHT + NECK_ABOVE_PELVIS + HEAD_ABOVE_NECK + 0.10

#: The dancer family: standing height (m) and the ratio of each limb to its length in a
#: body of that height.
HEIGHT_RANGE_M = (1.50, 1.95)
LIMB_SCALE_RANGE = (0.9, 1.1)
#: The limbs whose ratios vary: segment lengths and the shoulder and hip half-widths.
LIMBS = ("upper_arm", "forearm", "thigh", "shin", "shoulder_width", "hip_width")

#: Marker colours (RGB 0-255), one per marker pair; 9 hues 40 degrees apart.
MARKER_COLOURS = {
    "head": (255, 0, 0),
    "neck": (255, 170, 0),
    "pelvis": (170, 255, 0),
    "shoulder": (0, 255, 0),
    "elbow": (0, 255, 170),
    "wrist": (0, 170, 255),
    "hip": (0, 0, 255),
    "knee": (170, 0, 255),
    "ankle": (255, 0, 170),
}

_EXP = ("x", "y", "z")


def _expmap_dofs(prefix, joint, group, limits):
    return [{"name": f"{prefix}_r{a}", "group": group, "joint": joint, "role": "expmap",
             "limits": list(lim)} for a, lim in zip(_EXP, limits, strict=True)]


def default_body_spec():
    """The default body as a ``body.json`` dict (schema 1)."""
    return body_spec()


def _check_range(name, value, allowed):
    lo, hi = allowed
    if not lo <= value <= hi:
        raise InputError(f"dancer {name}={value!r} outside the family's range {lo:g}-{hi:g}")


def body_spec(*, height_m=DEFAULT_HEIGHT_M, limb_scale=None):
    """A dancer as a ``body.json`` dict (schema 1): the default layout in other proportions.

    Every length of the default body is scaled by ``s = height_m / 1.75``; the limbs of
    ``limb_scale`` are scaled once more by their ratio (left and right alike); the trunk
    (pelvis to neck) then absorbs the change of leg length so that the standing height
    stays ``height_m``. The rest root height puts the ankles at ``s`` times the default
    ankle height. Joint limits, markers and their colours are those of the default body.

    Parameters
    ----------
    height_m : float
        Standing height, within :data:`HEIGHT_RANGE_M`.
    limb_scale : dict of str to float, optional
        Ratio per limb of :data:`LIMBS`, each within :data:`LIMB_SCALE_RANGE`; missing
        limbs keep ratio 1.

    Returns
    -------
    spec : dict
        JSON-ready ``body.json`` dict; ``name`` is ``default`` for the default body and
        ``dancer`` otherwise.

    Raises
    ------
    InputError
        A height or ratio outside its range, or an unknown limb.
    """
    _check_range("height_m", height_m, HEIGHT_RANGE_M)
    limb_scale = dict(limb_scale or {})
    unknown = sorted(set(limb_scale) - set(LIMBS))
    if unknown:
        raise InputError(f"dancer: unknown limbs {unknown}; known: {', '.join(LIMBS)}")
    for limb, ratio in limb_scale.items():
        _check_range(f"limb_scale[{limb!r}]", ratio, LIMB_SCALE_RANGE)
    default = height_m == DEFAULT_HEIGHT_M and all(r == 1.0 for r in limb_scale.values())
    s = height_m / DEFAULT_HEIGHT_M
    ratio = {k: limb_scale.get(k, 1.0) for k in LIMBS}
    length = {"upper_arm": s * UPPER_ARM * ratio["upper_arm"],
              "forearm": s * FOREARM * ratio["forearm"],
              "thigh": s * THIGH * ratio["thigh"], "shin": s * SHIN * ratio["shin"],
              "shoulder_half_width": s * SHOULDER_HALF_WIDTH * ratio["shoulder_width"],
              "hip_half_width": s * HIP_HALF_WIDTH * ratio["hip_width"],
              "hip_below_pelvis": s * HIP_BELOW_PELVIS,
              "shoulder_below_neck": s * SHOULDER_BELOW_NECK,
              "head_above_neck": s * HEAD_ABOVE_NECK}
    if default:  # the default body's own numbers, free of rounding
        length["pelvis_height"], length["neck_above_pelvis"] = PELVIS_HEIGHT, NECK_ABOVE_PELVIS
    else:
        length["pelvis_height"] = (s * ANKLE_HEIGHT + length["hip_below_pelvis"]
                                   + length["thigh"] + length["shin"])
        length["neck_above_pelvis"] = (height_m - length["pelvis_height"]
                                       - length["head_above_neck"] - s * 0.10)
    return _spec("default" if default else "dancer", height_m, length)


def draw_body_spec(rng):
    """A dancer of the family: height and limb ratios drawn uniformly from their ranges.

    Parameters
    ----------
    rng : None, int or np.random.Generator

    Returns
    -------
    spec : dict
        See :func:`body_spec`.
    """
    rng = np.random.default_rng(rng)
    height = float(rng.uniform(*HEIGHT_RANGE_M))
    ratios = rng.uniform(*LIMB_SCALE_RANGE, size=len(LIMBS))
    return body_spec(height_m=height,
                     limb_scale={k: float(r) for k, r in zip(LIMBS, ratios, strict=True)})


def _spec(name, height_m, length):
    """The ``body.json`` dict of the 22-DoF layout with the given segment lengths (m)."""
    joints = [
        {"name": "pelvis", "parent": None, "kind": "free", "offset": [0.0, 0.0, 0.0]},
        {"name": "neck", "parent": "pelvis", "kind": "fixed",
         "offset": [0.0, 0.0, length["neck_above_pelvis"]]},
        {"name": "head", "parent": "neck", "kind": "fixed",
         "offset": [0.0, 0.0, length["head_above_neck"]]},
    ]
    dofs = [
        {"name": f"root_t{a}", "group": "torso", "joint": "pelvis", "role": "translation",
         "limits": list(lim)}
        for a, lim in zip(_EXP, ((-2.0, 2.0), (-2.0, 2.0), (0.6, 1.3)), strict=True)
    ]
    dofs += _expmap_dofs("root", "pelvis", "torso", ((-0.7, 0.7), (-0.7, 0.7), (-3.1, 3.1)))
    for side, sign in (("l", 1.0), ("r", -1.0)):
        joints += [
            {"name": f"{side}_shoulder", "parent": "neck", "kind": "ball",
             "offset": [0.0, sign * length["shoulder_half_width"],
                        -length["shoulder_below_neck"]]},
            {"name": f"{side}_elbow", "parent": f"{side}_shoulder", "kind": "hinge",
             "offset": [0.0, 0.0, -length["upper_arm"]], "axis": [0.0, -1.0, 0.0]},
            {"name": f"{side}_wrist", "parent": f"{side}_elbow", "kind": "fixed",
             "offset": [0.0, 0.0, -length["forearm"]]},
        ]
        dofs += _expmap_dofs(f"{side}_shoulder", f"{side}_shoulder", "upper",
                             ((-2.6, 2.6), (-2.6, 1.2), (-1.6, 1.6)))
        dofs.append({"name": f"{side}_elbow", "group": "upper", "joint": f"{side}_elbow",
                     "role": "hinge", "limits": [0.0, 2.5]})
    for side, sign in (("l", 1.0), ("r", -1.0)):
        joints += [
            {"name": f"{side}_hip", "parent": "pelvis", "kind": "ball",
             "offset": [0.0, sign * length["hip_half_width"], -length["hip_below_pelvis"]]},
            {"name": f"{side}_knee", "parent": f"{side}_hip", "kind": "hinge",
             "offset": [0.0, 0.0, -length["thigh"]], "axis": [0.0, 1.0, 0.0]},
            {"name": f"{side}_ankle", "parent": f"{side}_knee", "kind": "fixed",
             "offset": [0.0, 0.0, -length["shin"]]},
        ]
        dofs += _expmap_dofs(f"{side}_hip", f"{side}_hip", "lower",
                             ((-0.9, 0.9), (-1.9, 0.6), (-0.9, 0.9)))
        dofs.append({"name": f"{side}_knee", "group": "lower", "joint": f"{side}_knee",
                     "role": "hinge", "limits": [0.0, 2.3]})
    # Reorder so each joint's DoF follow joint order (root, l arm, r arm, l leg, r leg).
    order = [j["name"] for j in joints]
    dofs.sort(key=lambda d: order.index(d["joint"]))
    markers = []
    for j in joints:
        kind = j["name"].split("_")[-1]
        markers.append({"name": j["name"], "joint": j["name"], "offset": [0.0, 0.0, 0.0],
                        "rgb": list(MARKER_COLOURS[kind])})
    return {
        "schema": 1,
        "name": name,
        "height_m": height_m,
        "rest_root": [0.0, 0.0, length["pelvis_height"]],
        "marker_radius_m": 0.035,
        "joints": joints,
        "dofs": dofs,
        "markers": markers,
    }


def limb_radii():
    """Capsule radius (m) of the segment ending at each joint, by joint-name suffix."""
    return {"neck": 0.13, "head": 0.10, "shoulder": 0.06, "elbow": 0.045, "wrist": 0.035,
            "hip": 0.08, "knee": 0.06, "ankle": 0.045}

