"""A frame's pixels depend on its poses and camera only (decision 0012, known issue).

Two ways they could depend on more: state a renderer carries from frame to frame (its
crop, pyrender's framebuffer re-allocated when the crop's size changes), and the order
in which pyrender draws meshes and binds lights, which is the order of a set -- by
memory address unless the nodes are ranked (:func:`synth_data.gl_scene.ranked_node`),
so different in every process: two outcomes of the shader's sum over the lights, one
grey level apart on a few pixels, which mp4v spread over the frames to the next key
frame (``generate salsa-train --preset default --seed 10001`` with 1 and 2 workers).
"""

import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from synth_data.bodies import default_body_spec
from synth_data.humanoid import Humanoid
from synth_data.render import CameraRenderer
from synth_data.rig import make_rig
from synth_data.skeleton import Skeleton

N_PROCESSES = 4


def _world(n_frames, seed):
    body = Skeleton(default_body_spec(), source="default")
    humanoid = Humanoid(body)
    angles = np.random.default_rng(seed).uniform(body.lower, body.upper,
                                                 size=(n_frames, body.n_dof))
    angles[:, :3] = body.rest_pose()[:3]
    _, _, poses = humanoid.kinematics(angles)
    marker_geoms = [humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers]
    return humanoid.geoms(), poses, marker_geoms


def _render(geoms, poses, marker_geoms, frames, size):
    """Frames ``{t: (rgb, depth)}`` and the viewport (crop) sizes rendered, in order."""
    renderer = CameraRenderer(geoms, width=size[0], height=size[1], marker_geoms=marker_geoms)
    views, viewports = {}, []
    try:
        renderer.set_camera(make_rig(width=size[0], height=size[1])[0])
        for t in frames:
            views[t] = renderer.render(poses[t])
            viewports.append((renderer.renderer.viewport_width, renderer.renderer.viewport_height))
        return views, viewports
    finally:
        renderer.close()


def test_frames_do_not_depend_on_the_frames_drawn_before():
    """In order, split in two chunks or backwards: the same bytes, at the default size."""
    geoms, poses, marker_geoms = _world(16, seed=5)
    size = (640, 480)
    whole, viewports = _render(geoms, poses, marker_geoms, range(16), size)
    second_half, _ = _render(geoms, poses, marker_geoms, range(8, 16), size)
    backwards, _ = _render(geoms, poses, marker_geoms, range(15, -1, -1), size)
    assert len(set(viewports)) >= 4  # the crop's size (pyrender's framebuffer) kept changing
    for t, (rgb, depth) in whole.items():
        for other in (second_half, backwards):
            if t in other:
                assert np.array_equal(other[t][0], rgb) and np.array_equal(other[t][1], depth), t


_CHILD = """
import hashlib, json, sys
import numpy as np
sys.path.insert(0, {root!r})
from tests.test_render_determinism import _world
from synth_data.render import CameraRenderer
from synth_data.rig import make_rig
geoms, poses, marker_geoms = _world(3, seed=6)
r = CameraRenderer(geoms, width=160, height=120, marker_geoms=marker_geoms)
r.set_camera(make_rig(width=160, height=120)[0])
rgb = [hashlib.sha1(r.render(p)[0].tobytes()).hexdigest() for p in poses]
names = {{id(r.floor_node): "floor", id(r.body_nodes[0]): "skin", id(r.body_nodes[1]): "markers"}}
meshes = [names[id(n)] for n in r.renderer._renderer._sorted_mesh_nodes(r.scene)]
lights = [n.light.intensity for n in r.scene.light_nodes]
r.close()
print(json.dumps({{"meshes": meshes, "lights": lights, "rgb": rgb}}))
"""


@pytest.mark.skipif(sys.platform != "linux", reason="headless EGL")
def test_every_process_draws_and_lights_the_scene_in_the_same_order():
    """Fresh processes (fresh memory addresses) draw, light and render alike."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "LP_NUM_THREADS": "0"}
    children = [subprocess.Popen([sys.executable, "-c", _CHILD.format(root=root)], env=env,
                                 stdout=subprocess.PIPE, text=True)
                for _ in range(N_PROCESSES)]
    results = [json.loads(child.communicate(timeout=120)[0]) for child in children]
    assert all(child.returncode == 0 for child in children)
    # the order of adding: floor, skin, markers; the key light (2.5) before the fill (1.0)
    assert all(r["meshes"] == ["floor", "skin", "markers"] for r in results), results
    assert all(r["lights"] == [2.5, 1.0] for r in results), results
    assert len({hashlib.sha1(json.dumps(r["rgb"]).encode()).hexdigest() for r in results}) == 1
