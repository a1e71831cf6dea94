"""The default subject: a 1.75 m humanoid with 22 DoF and 15 coloured markers.

The layout follows DESIGN.md: torso = root translation (3) + root exp-map (3); upper =
left/right shoulder exp-map (3) + elbow hinge (1); lower = left/right hip exp-map (3) +
knee hinge (1). Spine, neck and head are rigid to the pelvis. Markers sit on the 15
joint centres; left and right markers of a pair share a colour (the tracker resolves
sides), the three midline markers have colours of their own. Colours are saturated
hues spread around the CbCr plane, far from the grey of skin, floor and background.
"""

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
    joints = [
        {"name": "pelvis", "parent": None, "kind": "free", "offset": [0.0, 0.0, 0.0]},
        {"name": "neck", "parent": "pelvis", "kind": "fixed",
         "offset": [0.0, 0.0, NECK_ABOVE_PELVIS]},
        {"name": "head", "parent": "neck", "kind": "fixed", "offset": [0.0, 0.0, HEAD_ABOVE_NECK]},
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
             "offset": [0.0, sign * SHOULDER_HALF_WIDTH, -SHOULDER_BELOW_NECK]},
            {"name": f"{side}_elbow", "parent": f"{side}_shoulder", "kind": "hinge",
             "offset": [0.0, 0.0, -UPPER_ARM], "axis": [0.0, -1.0, 0.0]},
            {"name": f"{side}_wrist", "parent": f"{side}_elbow", "kind": "fixed",
             "offset": [0.0, 0.0, -FOREARM]},
        ]
        dofs += _expmap_dofs(f"{side}_shoulder", f"{side}_shoulder", "upper",
                             ((-2.6, 2.6), (-2.6, 1.2), (-1.6, 1.6)))
        dofs.append({"name": f"{side}_elbow", "group": "upper", "joint": f"{side}_elbow",
                     "role": "hinge", "limits": [0.0, 2.5]})
    for side, sign in (("l", 1.0), ("r", -1.0)):
        joints += [
            {"name": f"{side}_hip", "parent": "pelvis", "kind": "ball",
             "offset": [0.0, sign * HIP_HALF_WIDTH, -HIP_BELOW_PELVIS]},
            {"name": f"{side}_knee", "parent": f"{side}_hip", "kind": "hinge",
             "offset": [0.0, 0.0, -THIGH], "axis": [0.0, 1.0, 0.0]},
            {"name": f"{side}_ankle", "parent": f"{side}_knee", "kind": "fixed",
             "offset": [0.0, 0.0, -SHIN]},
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
        "name": "default",
        "height_m": PELVIS_HEIGHT + NECK_ABOVE_PELVIS + HEAD_ABOVE_NECK + 0.10,
        "rest_root": [0.0, 0.0, PELVIS_HEIGHT],
        "marker_radius_m": 0.035,
        "joints": joints,
        "dofs": dofs,
        "markers": markers,
    }


def limb_radii():
    """Capsule radius (m) of the segment ending at each joint, by joint-name suffix."""
    return {"neck": 0.13, "head": 0.10, "shoulder": 0.06, "elbow": 0.045, "wrist": 0.035,
            "hip": 0.08, "knee": 0.06, "ankle": 0.045}

