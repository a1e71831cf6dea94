import cv2
import numpy as np
import pytest

from dancebench.capture.cameras import CameraGroup
from dancebench.io import load_take
from dancebench.metrics.truth import load_truth
from synth_data.bodies import default_body_spec
from synth_data.errors import InputError
from synth_data.humanoid import Humanoid
from synth_data.render import (
    BACKGROUND_RGB,
    CROP_MARGIN_PX,
    DEPTH_TOLERANCE_M,
    Z_NEAR_M,
    CameraRenderer,
    marker_visibility,
)
from synth_data.rig import Camera, Rig, gl_intrinsics, gl_pose, look_at, make_rig
from synth_data.scenarios import generate
from synth_data.skeleton import Skeleton
from synth_data.videos import render_views

#: cv2.projectPoints of cameras.toml vs rendered marker centroids (issue 2 target).
PROJECTION_MEDIAN_PX = 0.5
#: The cropped body pass may differ from the full-frame one by float rounding of the
#: interpolated depth (a few steps of the 24-bit depth buffer): far below the 1 cm
#: visibility tolerance, so no marker's visibility can change.
CROP_DEPTH_TOLERANCE_M = 1e-3
#: Pixels within this distance of a projected centre count towards its centroid.
CENTROID_WINDOW_PX = 6


@pytest.fixture(scope="module")
def take_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rig") / "take"
    return generate("random", preset="smoke", seed=3, out=out, workers=1, progress=False,
                    duration_s=0.3, n_cameras=3, lossless=True)


def test_rig_is_configurable_and_sees_the_volume():
    rig = make_rig(n_cameras=6, width=640, height=480)
    assert rig.names == [f"cam{i:02d}" for i in range(6)]
    heights = {round(c.center[2], 2) for c in rig}
    assert len(heights) == 3  # varied heights
    # a cylinder of radius 0.9 m up to 2.2 m (the dancer within the root range, arms up)
    t, z = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0.0, 2.2, 12))
    pts = np.stack([0.9 * np.cos(t), 0.9 * np.sin(t), z], axis=-1).reshape(-1, 3)
    uv = rig.project(pts)
    assert np.all((uv >= 0) & (uv <= [639, 479]))
    small = make_rig(n_cameras=4, width=160, height=120, positions=[[3, 0, 1], [0, 3, 2],
                                                                    [-3, 0, 1], [0, -3, 2]])
    assert len(small) == 4 and small[0].size == (160, 120)
    assert np.allclose(small[1].center, [0, 3, 2])


def test_default_rig_is_todays_rig():
    rig = make_rig()
    assert len(rig) == 6 and rig[0].size == (640, 480)
    az = np.deg2rad(20.0 + 60.0 * np.arange(6))
    heights = [1.3, 2.4, 1.8, 1.3, 2.4, 1.8]
    centres = np.column_stack([3.5 * np.cos(az), 3.5 * np.sin(az), heights])
    assert np.allclose([c.center for c in rig], centres, atol=1e-12)
    f = 320.0 / np.tan(np.deg2rad(32.5))
    assert np.allclose(rig[3].matrix, [[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]])
    assert not np.any([c.distortions for c in rig])


def test_rig_takes_per_camera_radius_height_fov_and_azimuth():
    rig = make_rig(radius_m=[2.5, 4.0, 5.0, 3.0], heights_m=[0.8, 3.0, 1.5, 2.0],
                   fov_deg=[45.0, 80.0, 60.0, 70.0], azimuths_deg=[0.0, 90.0, 200.0, 300.0],
                   width=160, height=120)
    assert rig.names == ["cam00", "cam01", "cam02", "cam03"]  # count from the sequences
    assert np.allclose(rig[1].center, [0.0, 4.0, 3.0], atol=1e-12)
    assert np.isclose(rig[2].center[0], 5.0 * np.cos(np.deg2rad(200.0)))
    assert np.isclose(rig[0].matrix[0, 0], 80.0 / np.tan(np.deg2rad(22.5)))
    assert np.isclose(rig[1].matrix[0, 0], 80.0 / np.tan(np.deg2rad(40.0)))
    # every camera still sees the volume's centre at its image centre
    uv = rig.project(np.array([0.0, 0.0, 1.05]))
    assert np.allclose(uv, [79.5, 59.5], atol=1e-9)
    with pytest.raises(InputError, match="fov_deg has 2 values for 4 cameras"):
        make_rig(n_cameras=4, fov_deg=[50.0, 60.0])
    with pytest.raises(InputError, match="different lengths"):
        make_rig(radius_m=[3.0, 4.0], azimuths_deg=[0.0, 90.0, 180.0])


def test_world_cameras_toml_loads_in_the_system_and_projects_alike(tmp_path):
    """The world writes cameras.toml itself; the system's reader must agree with it."""
    rig = make_rig(radius_m=[2.5, 4.5, 3.0], heights_m=[0.9, 2.8, 1.6], fov_deg=[48, 77, 62],
                   azimuths_deg=[10, 130, 250], width=320, height=240)
    rig.dump(tmp_path / "cameras.toml")
    group = CameraGroup.load(tmp_path / "cameras.toml")
    assert group.names == rig.names
    pts = np.random.default_rng(0).uniform([-1, -1, 0], [1, 1, 2], size=(200, 3))
    world_uv = rig.project(pts)
    for c, cam in enumerate(group):
        cv_uv = cv2.projectPoints(pts, cam.rotation, cam.translation, cam.matrix,
                                  cam.distortions)[0].reshape(-1, 2)
        assert np.allclose(world_uv[c], cv_uv, atol=1e-9)
    assert np.allclose(group.project(pts), world_uv, atol=1e-9)
    group.dump(tmp_path / "again.toml")  # byte-compatible with the system's own writer
    assert (tmp_path / "again.toml").read_bytes() == (tmp_path / "cameras.toml").read_bytes()


def test_projection_behind_the_camera_is_nan():
    cam = Camera("c", (64, 48), np.diag([50.0, 50.0, 1.0]), rvec=np.zeros(3), tvec=np.zeros(3))
    uv = Rig([cam]).project(np.array([[[0.0, 0.0, 2.0], [0.1, 0.0, -1.0]]]))
    assert uv.shape == (1, 1, 2, 2)
    assert np.allclose(uv[0, 0, 0], [0.0, 0.0]) and np.isnan(uv[0, 0, 1]).all()
    with pytest.raises(InputError, match="camera names are not unique"):
        Rig([cam, cam])


def test_look_at_is_a_rotation_facing_the_target():
    R = look_at([3.0, 1.0, 2.0], [0.0, 0.0, 1.0])
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    forward = np.array([-3.0, -1.0, -1.0]) / np.sqrt(11)
    assert np.allclose(R[2], forward)
    assert R[1, 2] < 0  # image y points down, away from world up


def test_gl_pose_converts_the_opencv_convention():
    cam = make_rig(n_cameras=1)[0]
    pose = gl_pose(cam)
    assert np.allclose(pose[:3, 3], cam.center)
    assert np.allclose(-pose[:3, 2], cam.R[2])  # OpenGL looks along -z
    assert np.allclose(pose[:3, 1], -cam.R[1])  # OpenGL y up = -OpenCV y
    fx, fy, cx, cy = gl_intrinsics(cam)
    assert (cx, cy) == (cam.matrix[0, 2] + 0.5, cam.matrix[1, 2] + 0.5)


def test_rig_rejects_bad_arguments():
    with pytest.raises(InputError, match=r"positions of shape \(2, 3\), expected \(3, 3\)"):
        make_rig(n_cameras=3, positions=np.zeros((2, 3)))
    with pytest.raises(InputError, match="0 < fov_deg < 180"):
        make_rig(fov_deg=200)
    with pytest.raises(InputError, match="looks straight along up"):
        look_at([0, 0, 3], [0, 0, 1])


def test_projectpoints_lands_on_rendered_marker_centroids(take_dir):
    take = load_take(take_dir)
    truth = load_truth(take_dir)
    rig = CameraGroup.load(take_dir / "cameras.toml")
    errors = []
    for c, cam in enumerate(rig):
        uv, _ = cv2.projectPoints(truth["markers3d"].reshape(-1, 3), cam.rotation,
                                  cam.translation, cam.matrix, cam.distortions)
        uv = uv.reshape(take.n_frames, -1, 2)
        assert np.allclose(uv, truth["uv"][c], atol=1e-6)
        for t, frame in enumerate(take.frames(cam.name)):
            rgb = frame[..., ::-1].astype(int)
            for k, marker in enumerate(take.body.markers):
                if not truth["visible"][c, t, k]:
                    continue
                close = np.linalg.norm(uv[t] - uv[t, k], axis=1) < 2 * CENTROID_WINDOW_PX
                if close.sum() > 1:
                    continue  # another marker nearby would bias the centroid
                ys, xs = np.nonzero(np.abs(rgb - marker.rgb).max(axis=-1) < 40)
                near = np.hypot(xs - uv[t, k, 0], ys - uv[t, k, 1]) < CENTROID_WINDOW_PX
                if near.sum() >= 5:
                    errors.append(np.hypot(xs[near].mean() - uv[t, k, 0],
                                           ys[near].mean() - uv[t, k, 1]))
    assert len(errors) > 50
    assert np.median(errors) < PROJECTION_MEDIAN_PX


def test_lossless_marker_colours_are_exact_where_visible(take_dir):
    take, truth = load_take(take_dir), load_truth(take_dir)
    exact, hidden_shows = [], []
    for c, name in enumerate(take.cameras.names):
        for t, frame in enumerate(take.frames(name)):
            for k, marker in enumerate(take.body.markers):
                u, v = np.round(truth["uv"][c, t, k]).astype(int)
                if not (0 <= u < frame.shape[1] and 0 <= v < frame.shape[0]):
                    continue
                hit = np.array_equal(frame[v, u, ::-1], marker.rgb)
                (exact if truth["visible"][c, t, k] else hidden_shows).append(hit)
    # The centre pixel of a visible ball has its exact RGB, unless an occluder's
    # antialiased edge passes over it (partial occlusion, a few percent of cases).
    assert np.mean(exact) > 0.85
    assert len(hidden_shows) > 0  # self-occlusion happens in this take ...
    assert np.mean(hidden_shows) < 0.2  # ... and an occluded centre shows something else


def test_marker_visibility_reads_the_depth_buffer():
    cam = make_rig(n_cameras=1, width=64, height=48, positions=[[0.0, -3.0, 1.0]],
                   fov_deg=60)[0]
    depth = np.full((48, 64), 2.0)  # a wall 2 m in front of the camera
    r = 0.035
    markers = np.array([[0.0, 1.0, 1.0],  # 4 m away: behind the wall
                        [0.0, -1.0 + r + 0.5 * DEPTH_TOLERANCE_M, 1.0],  # its front on it
                        [0.0, -3.5, 1.0],  # behind the camera
                        [5.0, -1.0, 1.0]])  # outside the image
    assert marker_visibility(depth, cam, markers, r).tolist() == [False, True, False, False]


def test_dropout_paints_markers_as_body_and_noise_is_seeded(tmp_path):
    opts = dict(preset="smoke", workers=1, progress=False, duration_s=0.1, width=320,
                height=240, n_cameras=1, lossless=True)
    clean = generate("random", seed=5, out=tmp_path / "clean", **opts)
    gone = generate("random", seed=5, out=tmp_path / "gone", marker_dropout=1.0, **opts)
    noisy = generate("random", seed=5, out=tmp_path / "noisy", noise_sigma=4.0, **opts)
    frames = {p.name: np.stack(list(load_take(p).frames("cam00"))).astype(int)
              for p in (clean, gone, noisy)}
    truth = load_truth(gone)
    assert truth["dropped"].all() and not truth["visible"].any()
    assert load_truth(clean)["visible"].any()
    colours = {tuple(m.rgb) for m in load_take(clean).body.markers}
    def n_marker_pixels(f):
        return sum(np.all(f == c[::-1], axis=-1).sum() for c in colours)
    assert n_marker_pixels(frames["clean"]) > 50 and n_marker_pixels(frames["gone"]) == 0
    residual = frames["noisy"] - frames["clean"]
    assert abs(residual.std() - 4.0) < 0.3  # clipping at 0/255 barely matters here
    again = generate("random", seed=5, out=tmp_path / "again", noise_sigma=4.0, **opts)
    assert np.array_equal(np.stack(list(load_take(again).frames("cam00"))), frames["noisy"])


def test_a_worker_error_reaches_the_caller(tmp_path):
    geoms = [{"name": "odd", "type": "box", "size": [1, 1, 1], "rgba": [1, 1, 1, 1], "group": 0}]
    poses = np.broadcast_to(np.eye(4), (2, 1, 4, 4))
    rig = make_rig(n_cameras=2, width=32, height=24)
    with pytest.raises(InputError, match="geom 'odd': type 'box' cannot be rendered"):
        render_views(geoms, poses, np.zeros((2, 0, 3)), rig, tmp_path, fps=30.0, marker_geoms=[],
                     radius_m=0.035, workers=2, progress=False)


def test_body_over_the_prerendered_floor_matches_one_pass():
    """The floor is rendered once per camera; the composite equals a one-pass render."""
    body = Skeleton(default_body_spec(), source="default")
    humanoid = Humanoid(body)
    angles = np.random.default_rng(1).uniform(body.lower, body.upper, size=(2, body.n_dof))
    angles[:, :3] = body.rest_pose()[:3]
    _, _, poses = humanoid.kinematics(angles)
    marker_geoms = [humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers]
    renderer = CameraRenderer(humanoid.geoms(), width=320, height=240, marker_geoms=marker_geoms,
                              crop=False)
    try:
        renderer.set_camera(make_rig(width=320, height=240)[0])
        rgb, depth = renderer.render(poses[1])
        renderer.floor_node.mesh.is_visible = True
        renderer.scene.bg_color = (*BACKGROUND_RGB, 1.0)
        ref_rgb, ref_depth = renderer.renderer.render(renderer.scene)
    finally:
        renderer.close()
    diff = np.abs(rgb.astype(int) - ref_rgb).max(axis=2)
    assert np.array_equal(depth, ref_depth)
    assert np.mean(diff <= 2) > 0.9995  # rounding of the blend; a few foot-floor contacts
    assert np.median(diff[diff > 0]) <= 1


def _shifted(poses, offset):
    moved = poses.copy()
    moved[..., :3, 3] += offset
    return moved


def test_cropped_body_pass_matches_the_full_frame_pass():
    """Rasterising only the body's box changes no pixel beyond rounding, at any placement."""
    body = Skeleton(default_body_spec(), source="default")
    humanoid = Humanoid(body)
    angles = np.random.default_rng(4).uniform(body.lower, body.upper, size=(4, body.n_dof))
    angles[:, :3] = body.rest_pose()[:3]
    _, _, poses = humanoid.kinematics(angles)
    marker_geoms = [humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers]
    camera = make_rig(width=320, height=240)[0]
    right, down, forward = camera.R  # image axes and optical axis in the world frame
    placements = {"centre": (poses[0], "crop"), "posed": (poses[1], "crop"),
                  "off the right edge": (_shifted(poses[2], 2.3 * right), "crop"),
                  "off the top and left": (_shifted(poses[3], -1.4 * down - 2.2 * right), "crop"),
                  "far away (tiny)": (_shifted(poses[0], 14.0 * forward), "tiny"),
                  "wholly outside": (_shifted(poses[1], 20.0 * right), "none"),
                  "cut by the near plane": (_shifted(poses[2], camera.center + Z_NEAR_M * forward
                                                     - poses[2][marker_geoms[0], :3, 3]), "full")}
    renderer = CameraRenderer(humanoid.geoms(), width=320, height=240, marker_geoms=marker_geoms)
    try:
        renderer.set_camera(camera)
        floor_rgb, floor_depth = renderer.render(_shifted(poses[0], -20.0 * forward))
        for name, (pose, expected) in placements.items():
            box = renderer.body_box(pose)
            renderer.crop = True
            rgb, depth = renderer.render(pose)
            renderer.crop = False
            ref_rgb, ref_depth = renderer.render(pose)
            if expected == "none":
                assert box is None, name
                assert np.array_equal(rgb, floor_rgb) and np.array_equal(depth, floor_depth)
            else:
                x0, y0, x1, y1 = box
                area = (x1 - x0) * (y1 - y0)
                limit = {"tiny": 40 * 60, "crop": 0.5 * 320 * 240, "full": 320 * 240}[expected]
                assert (area <= limit) and (expected != "full" or area == limit), (name, box)
                # everything the full pass drew on the floor lies inside the box
                drawn = np.any(ref_rgb != floor_rgb, axis=2) | (ref_depth != floor_depth)
                inside = np.zeros_like(drawn)
                inside[y0:y1, x0:x1] = True
                assert drawn.any() and not np.any(drawn & ~inside), name
            diff = np.abs(rgb.astype(int) - ref_rgb).max(axis=2)
            assert np.mean(diff <= 2) >= 0.999, name
            close = np.abs(depth - ref_depth) <= CROP_DEPTH_TOLERANCE_M
            assert np.mean(close) >= 0.999 and np.array_equal(depth > 0, ref_depth > 0), name
    finally:
        renderer.close()


def test_body_box_is_the_exact_image_of_a_ball():
    """A ball on the optical axis at distance d spans fx tan(asin(r / d)) either side."""
    ball = {"name": "ball", "type": "sphere", "size": [0.2, 0, 0], "rgba": [1, 0, 0, 1],
            "group": 0}
    camera = make_rig(n_cameras=1, width=160, height=120, positions=[[0.0, -3.0, 1.05]])[0]
    renderer = CameraRenderer([ball], width=160, height=120, marker_geoms=[])
    try:
        renderer.set_camera(camera)
        pose = np.eye(4)
        for distance in (3.0, 10.0):
            pose[:3, 3] = camera.center + distance * camera.R[2]
            half = camera.matrix[0, 0] * np.tan(np.arcsin(0.2 / distance))
            (cx, cy) = camera.matrix[:2, 2]
            expected = (int(np.floor(cx - half + 0.5)) - CROP_MARGIN_PX,
                        int(np.floor(cy - half + 0.5)) - CROP_MARGIN_PX,
                        int(np.floor(cx + half + 0.5)) + 1 + CROP_MARGIN_PX,
                        int(np.floor(cy + half + 0.5)) + 1 + CROP_MARGIN_PX)
            assert renderer.body_box(pose[None]) == expected
        pose[:3, 3] = camera.center - 1.0 * camera.R[2]  # behind the camera
        assert renderer.body_box(pose[None]) is None
        pose[:3, 3] = camera.center + 0.1 * camera.R[2]  # the near plane cuts it
        assert renderer.body_box(pose[None]) == (0, 0, 160, 120)
        pose[:3, 3] = camera.center + 3.0 * camera.R[2] + 1.9 * camera.R[0]  # off the right
        x0, y0, x1, y1 = renderer.body_box(pose[None])
        assert x1 == 160 and 100 < x0 < 160
        # sub-frames (a blurred frame): the box covers the ball at both ends of its path
        path = np.stack([np.eye(4), np.eye(4)])[:, None]
        path[:, 0, :3, 3] = [camera.center + 3.0 * camera.R[2] + dx * camera.R[0]
                             for dx in (-0.5, 0.5)]
        left, right = (renderer.body_box(p) for p in path)
        assert renderer.body_box(path) == (left[0], left[1], right[2], right[3])
    finally:
        renderer.close()
