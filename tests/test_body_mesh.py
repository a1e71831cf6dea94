import numpy as np
import pytest

from synth_data.body_mesh import (
    BALL_FAN_SEGMENTS,
    CHORD_GAP_M,
    Tessellation,
    ball_fans,
    sections,
    tangent_extent,
)
from synth_data.errors import InputError
from synth_data.gl_scene import import_pyrender
from synth_data.render import BACKGROUND_RGB, CameraRenderer
from synth_data.rig import make_rig

#: The fan's polygon has the circle's area; the rendered disc's may differ by the
#: quantisation of antialiased coverage and the perspective of the tangent plane.
DISC_AREA_TOLERANCE = 0.02


def test_sections_keep_every_chord_within_the_gap_and_no_more():
    for radius in (0.01, 0.035, 0.06, 0.13, 0.5):
        n = sections(radius)
        assert n % 2 == 0 and n >= 8
        assert radius * (1 - np.cos(np.pi / n)) <= CHORD_GAP_M
        if n > 8:  # the next even count down would leave a chord too far inside
            assert radius * (1 - np.cos(np.pi / (n - 2))) > CHORD_GAP_M


def test_ball_fan_rim_rays_are_tangent_and_the_apex_is_on_the_line_of_sight():
    rng = np.random.default_rng(0)
    eye = np.array([3.0, -1.0, 1.5])
    right = np.array([0.3, 0.9, 0.0]) / np.linalg.norm([0.3, 0.9, 0.0])
    centres = rng.uniform([-1, -1, 0], [1, 1, 2], size=(5, 3))
    radii = rng.uniform(0.02, 0.2, size=5)
    positions, faces, outside = ball_fans(centres, radii, eye=eye, right=right)
    n = BALL_FAN_SEGMENTS
    assert positions.shape == (5 * (n + 1), 3) and faces.shape == (5 * n, 3) and outside.all()
    fans = positions.astype(float).reshape(5, n + 1, 3)
    for centre, radius, fan in zip(centres, radii, fans, strict=True):
        sight = (centre - eye) / np.linalg.norm(centre - eye)
        apex = fan[0] - eye
        assert np.allclose(apex / np.linalg.norm(apex), sight, atol=1e-6)
        assert np.isclose(np.linalg.norm(fan[0] - centre), radius, rtol=1e-5)
        rays = (fan[1:] - eye) / np.linalg.norm(fan[1:] - eye, axis=1)[:, None]
        # distance from the ball's centre to each rim ray: the radius of the tangent cone,
        # scaled by the factor that gives the rim polygon the tangent circle's area
        offsets = (centre - eye) - ((centre - eye) @ rays.T)[:, None] * rays
        equal_area = np.sqrt(2 * np.pi / (n * np.sin(2 * np.pi / n)))
        assert np.allclose(np.linalg.norm(offsets, axis=1), equal_area * radius, rtol=1e-4)
    _, _, outside = ball_fans(eye[None] + 0.01, np.array([0.05]), eye=eye, right=right)
    assert not outside.any()  # the eye inside a ball: its fan is left out


def test_tessellation_stacks_geoms_and_rejects_unknown_types():
    _, trimesh = import_pyrender()
    geoms = [{"name": "a", "type": "capsule", "size": [0.05, 0.1, 0], "rgba": [1, 1, 1, 1]},
             {"name": "b", "type": "sphere", "size": [0.03, 0, 0], "rgba": [1, 1, 1, 1]}]
    stack = Tessellation(trimesh, geoms, [1, 0])
    assert set(stack.owner) == {0, 1} and len(stack.owner) == len(stack.vertices)
    assert stack.faces.max() < len(stack.vertices) and len(stack.face_owner) == len(stack.faces)
    pose = np.broadcast_to(np.eye(4), (2, 4, 4)).copy()
    pose[0, :3, 3] = [1.0, 2.0, 3.0]
    positions, normals = stack.posed(pose)
    ball = stack.owner == 1
    assert np.allclose(np.linalg.norm(positions[ball], axis=1), 0.03, atol=1e-6)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    assert np.all(np.abs(positions[~ball, :2] - [1.0, 2.0]).max(axis=0) <= 0.05 + 1e-6)
    with pytest.raises(InputError, match="geom 'c': type 'box' cannot be rendered"):
        Tessellation(trimesh, [{"name": "c", "type": "box", "size": [1, 1, 1]}], [0])


def test_a_marker_ball_renders_as_a_round_disc_of_its_exact_colour():
    """The fan's image is the ball's: the area of the exact image ellipse, centred on it."""
    r = 0.2
    ball = {"name": "m", "type": "sphere", "size": [r, 0, 0], "rgba": [0.0, 1.0, 170 / 255, 1],
            "group": 0}
    camera = make_rig(n_cameras=1, width=160, height=120, positions=[[0.0, -3.0, 1.05]])[0]
    renderer = CameraRenderer([ball], width=160, height=120, marker_geoms=[0])
    try:
        renderer.set_camera(camera)
        pose = np.eye(4)
        pose[:3, 3] = camera.center + 1.5 * camera.R[2] + 0.25 * camera.R[0]
        rgb, depth = renderer.render(pose[None])
    finally:
        renderer.close()
    # coverage of each pixel from its blend of the marker colour over the background
    colour, background = np.array([0, 255, 170]), np.round(np.array(BACKGROUND_RGB) * 255)
    step = colour - background
    coverage = np.clip((rgb - background) @ step / (step @ step), 0.0, 1.0)
    # a cone of half-angle a about a line of sight at angle t to the optical axis meets
    # the image plane in an ellipse of semi-axes f sin a cos a / (cos^2 t - sin^2 a) and
    # f sin a / sqrt(cos^2 t - sin^2 a)
    sight = pose[:3, 3] - camera.center
    sin_a, cos_t = r / np.linalg.norm(sight), sight @ camera.R[2] / np.linalg.norm(sight)
    cos_a, f = np.sqrt(1 - sin_a ** 2), camera.matrix[0, 0]
    area = np.pi * f ** 2 * sin_a ** 2 * cos_a / (cos_t ** 2 - sin_a ** 2) ** 1.5
    assert abs(coverage.sum() / area - 1) < DISC_AREA_TOLERANCE
    # the ellipse's centre lies between the images of its two tangent planes (the ball is
    # level with the camera, off to the right: beyond the image of its own centre)
    x, _, z = camera.R @ sight
    (left, right), = tangent_extent(np.array([x]), np.array([z]), np.array([r])).T
    centre = (camera.matrix[0, 0] * (left + right) / 2 + camera.matrix[0, 2], camera.matrix[1, 2])
    ys, xs = np.mgrid[:120, :160]
    assert abs((coverage * xs).sum() / coverage.sum() - centre[0]) < 0.1
    assert abs((coverage * ys).sum() / coverage.sum() - centre[1]) < 0.1
    u, v = camera.project(pose[:3, 3])
    exact = np.all(rgb == colour, axis=2)
    assert exact[int(round(v)), int(round(u))] and exact.sum() > 0.85 * coverage.sum()
    # depth at the centre's pixel: the ball's front (the apex, along the optical axis),
    # deeper only by the fan's slope over that pixel's offset (under a pixel of ~17)
    front = sight @ camera.R[2] - r * cos_t
    assert front - 1e-3 <= depth[int(round(v)), int(round(u))] <= front + 0.1 * r
