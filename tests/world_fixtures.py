"""Helpers of the world's render tests: the default humanoid at rest."""

from synth_data.bodies import default_body_spec
from synth_data.humanoid import Humanoid
from synth_data.skeleton import Skeleton


def rest_humanoid():
    """The default body's humanoid, its rest pose's geom poses and its marker geoms.

    Returns ``(humanoid, poses, marker_geoms)``: the MuJoCo humanoid, the geom poses of
    the rest pose (one frame) and the geom index of each of the body's markers.
    """
    body = Skeleton(default_body_spec(), source="default")
    humanoid = Humanoid(body)
    _, _, poses = humanoid.kinematics(body.rest_pose()[None])
    marker_geoms = [humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers]
    return humanoid, poses[0], marker_geoms
