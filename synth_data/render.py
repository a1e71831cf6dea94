"""The studio's renderer: pyrender offscreen (headless EGL), one camera's frames.

A camera of the rig films the humanoid's geoms
(:meth:`synth_data.humanoid.Humanoid.geoms` and their per-frame world poses) against a
plain background over a grey floor, through the studio's own shaders
(:data:`SHADER_DIR`, handed to pyrender's shader program cache in place of its
physically based ones). The body and floor are Lambertian (one key and one fill
directional light from above, ambient light; the diffuse term of pyrender's shader
without its specular lobe, whose per-pixel cost dominated the frame on llvmpipe).
Markers are unlit, coloured per vertex with ``(rgb / 255) ** 2.2``, which the shader's
1/2.2 output gamma turns into exactly the requested RGB, antialiased only at their edges;
or, lit (``lab``, ``field``), shaded per pixel as painted balls (``mesh.frag``).
A camera with lens distortion is drawn as the ideal view of a wider canvas and remapped
(:class:`synth_data.lens.LensMap`); crops, boxes and backdrops are the canvas's.

The body is two meshes refilled every frame from the geoms' poses
(:mod:`synth_data.body_mesh`, :func:`synth_data.gl_scene.refill`): the skin (capsules and
shaded balls, tessellated no finer than their image needs) and the markers. A marker
ball, being one flat colour, is drawn as a fan of triangles facing the camera whose
outline is the ball's exact image up to its chords (:func:`~synth_data.body_mesh.ball_fans`);
where another geom passes through the ball's front half (no collisions: limbs may
interpenetrate) the fan shows it where the ball's surface would have hidden it.

The floor and background are static, so each camera renders them once (its backdrop);
every frame then renders the body alone over a transparent background and lays it over
the backdrop by its antialiased coverage (premultiplied "over"), with the floor's depth
kept where it is nearer. This matches a one-pass render to within 2 grey levels on all
but a few foot-floor contact pixels, and the depth exactly.

Only what changes is rasterised: the body pass covers the body's screen bounding box
alone (:meth:`CameraRenderer.body_box`). Every body geom lies inside a few spheres (a
capsule inside the two spheres of its end caps, a marker ball is one), and the image of
a sphere in a pinhole camera is bounded exactly by its two tangent planes through the
centre of projection along each image axis; the union of those extents, grown by
:data:`CROP_MARGIN_PX`, is the box. The crop is rendered as its own off-axis image --
the same focal lengths, the principal point shifted by the crop origin, a viewport of
the crop size (the "window" of a larger frustum, as in OpenGL's ``glFrustum`` with
asymmetric bounds) -- so its pixels and multisample positions are those of the full
frame, and it is composited into the backdrop exactly as a full-frame body pass would
be. Only float rounding differs (the projection matrix and viewport transform change
with the crop): an odd edge pixel, and the interpolated depth by a few steps of the
24-bit depth buffer, far below ``DEPTH_TOLERANCE_M``. A body partly outside the image
is clipped to it, one wholly outside skips the body pass, and one that crosses the near
plane falls back to the full frame. Crop sizes are rounded up to multiples of
:data:`CROP_STEP_PX` (shifted back inside the image), so that pyrender, which
reallocates its offscreen framebuffer whenever the viewport size changes, seldom has to;
each frame's crop depends on that frame's poses alone.

A frame's pixels depend on its poses and camera alone, in whichever process and after
whichever frames: the crop is a function of the frame's poses, and the scene's nodes are
drawn and lit in the order they were added (:func:`synth_data.gl_scene.ranked_node`:
floor, key light, fill light, camera, skin, markers), not in the order of their memory
addresses.

A motion-blurred frame (:mod:`synth_data.realism`) renders the body pass once per
sub-frame inside one crop holding them all, and averages the composited passes in
linear light; its depth is that of the frame's own instant.

Visibility is read from the rendered depth (:func:`marker_visibility`): a marker is
visible when its centre projects inside the image and the depth buffer at that pixel is
no nearer than the marker's front surface (minus ``DEPTH_TOLERANCE_M``) -- so
self-occlusion by other limbs is real. :mod:`synth_data.videos` films every camera of a
performance with this renderer.

This module offers :class:`CameraRenderer` and :func:`marker_visibility`.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from synth_data.body_mesh import (
    BALL_FAN_SEGMENTS,
    Tessellation,
    ball_fans,
    bounding_spheres,
    tangent_extent,
)
from synth_data.errors import InputError
from synth_data.gl_scene import (
    composite,
    import_pyrender,
    light_pose,
    linear_mean,
    ranked_node,
    refill,
    skin_material,
)
from synth_data.lens import LensMap
from synth_data.rig import gl_intrinsics, gl_pose

BACKGROUND_RGB = (0.80, 0.82, 0.86)
DEPTH_TOLERANCE_M = 0.01
#: Pixels added on every side of the body's projected bounds (antialiased edges, rounding).
CROP_MARGIN_PX = 3
#: Crop widths and heights are multiples of this (or the image size), so that the size --
#: and with it pyrender's offscreen framebuffer -- changes only now and then.
CROP_STEP_PX = 32
Z_NEAR_M, Z_FAR_M = 0.05, 30.0
#: The studio's shaders (``mesh.vert``, ``mesh.frag``), used in place of pyrender's.
SHADER_DIR = Path(__file__).with_name("shaders")
FLOOR_SIZE_M = 12.0


class CameraRenderer:
    """One offscreen GL context with the humanoid's scene.

    The body is drawn as two meshes refilled every frame from the geoms' poses: the skin
    (every capsule and non-marker ball, plus the body-coloured twin of each dropped
    marker; :class:`synth_data.body_mesh.Tessellation`) and the marker fans, coloured
    per vertex. Two draws per frame instead of one per geom keep pyrender's per-draw
    work (shader uniforms, lights, state) small.

    Parameters
    ----------
    geoms : list of dict
        From :meth:`synth_data.humanoid.Humanoid.geoms`.
    width, height : int
        Image size in pixels.
    marker_geoms : list of int
        Geom index of each marker, in marker order.
    crop : bool
        Rasterise the body pass in its bounding box only (default), or the whole frame.
    lit_markers : bool
        Shade the marker balls under the lights (``mesh.frag``), not in flat colour.
    key_rgb : tuple of float
        Colour of the key light (linear RGB; :func:`synth_data.lighting.kelvin_rgb`).
    """

    def __init__(self, geoms, *, width, height, marker_geoms, crop=True, lit_markers=False,
                 key_rgb=(1.0, 1.0, 1.0)):
        pyrender, trimesh = import_pyrender()
        self._pyrender = pyrender
        self.scene = pyrender.Scene(bg_color=(*BACKGROUND_RGB, 1.0),
                                    ambient_light=(0.35, 0.35, 0.35))
        self._ranks = itertools.count(1)
        planes = [g for g, geom in enumerate(geoms) if geom["type"] == "plane"]
        floor = trimesh.creation.box(extents=(FLOOR_SIZE_M, FLOOR_SIZE_M, 0.02))
        floor.apply_translation((0.0, 0.0, -0.01))  # top face at z = 0
        self.floor_node = self._add(mesh=pyrender.Mesh.from_trimesh(
            floor, material=skin_material(pyrender, geoms[planes[0]]["rgba"]), smooth=True,
            is_visible=False)) if planes else None
        self.marker_geoms = list(marker_geoms)
        body = [g for g, geom in enumerate(geoms) if geom["type"] != "plane"]
        skin = [g for g in body if g not in self.marker_geoms]
        # one skin mesh per colour (the body's first, with the marker twins that join the
        # skin when their drawing is dropped; a head's)
        colours = list(dict.fromkeys(tuple(geoms[g]["rgba"]) for g in skin)) or [(1.0,) * 4]
        groups = [[g for g in skin if tuple(geoms[g]["rgba"]) == rgba] for rgba in colours]
        groups[0] = groups[0] + self.marker_geoms
        self._skins = [(Tessellation(trimesh, geoms, group), skin_material(pyrender, rgba))
                       for group, rgba in zip(groups, colours, strict=True)]
        self._skin_geoms = np.isin(np.arange(len(geoms)), skin)
        # Markers are unlit and coloured per vertex: mesh.frag applies the 1/2.2 output
        # gamma to a vertex colour, so rgb ** 2.2 renders exactly rgb. It reads no normal,
        # but pyrender's program expects the attribute.
        self._marker_material = pyrender.MetallicRoughnessMaterial(doubleSided=True)
        rgb = np.array([geoms[g]["rgba"][:3] for g in self.marker_geoms], dtype=float)
        colours = np.column_stack([rgb ** 2.2, np.ones(len(rgb))])
        self._fan_colours = np.repeat(colours, BALL_FAN_SEGMENTS + 1, axis=0).astype(np.float32)
        self._fan_normals = np.zeros((len(rgb) * (BALL_FAN_SEGMENTS + 1), 3), dtype=np.float32)
        self._ball_radii = np.array([geoms[g]["size"][0] for g in self.marker_geoms], dtype=float)
        self._fan_radii = np.repeat(np.column_stack([self._ball_radii, 0 * self._ball_radii]),
                                    BALL_FAN_SEGMENTS + 1, axis=0).astype(np.float32)  # lit
        self._lit_markers = bool(lit_markers)
        self.body_nodes = []  # the skin and the marker fans, added at the first frame
        for power, elevation, azimuth, rgb in ((2.5, 55, 30, key_rgb), (1.0, 25, 210, (1,) * 3)):
            light = pyrender.DirectionalLight(color=np.asarray(rgb, float), intensity=power)
            self._add(light=light, matrix=light_pose(elevation_deg=elevation, azimuth_deg=azimuth))
        self.camera_node = self._add(camera=pyrender.IntrinsicsCamera(
            1.0, 1.0, 0.0, 0.0, znear=Z_NEAR_M, zfar=Z_FAR_M))
        self.renderer = pyrender.OffscreenRenderer(width, height)
        # pyrender's documented-by-use hook for own shaders: its program cache, pointed at
        # SHADER_DIR (mesh.vert, mesh.frag) instead of pyrender's physically based ones
        self.renderer._renderer._program_cache = pyrender.shader_program.ShaderProgramCache(
            shader_dir=str(SHADER_DIR))
        self.size = (width, height)
        self.crop = bool(crop)
        self._bounds = bounding_spheres(geoms)

    def _add(self, **node):
        """Add a node (``mesh=``, ``light=`` or ``camera=``, ``matrix=``), ranked next."""
        node = ranked_node(self._pyrender)(next(self._ranks), **node)
        self.scene.add_node(node)
        return node

    def _body_meshes(self, poses, dropped=None):
        """The skin and marker meshes of one frame.

        Parameters
        ----------
        poses : np.ndarray [shape=(G, 4, 4)]
        dropped : np.ndarray [shape=(M,), dtype=bool], optional
            Markers drawn as body (their twin joins the skin, their ball is left out).

        Returns
        -------
        list of pyrender.Mesh
            The skin (if the body has any) and the marker fans (if it has markers); a mesh
            with no face to draw in this frame keeps its faces but is hidden.
        """
        in_skin = self._skin_geoms.copy()
        if dropped is not None:
            in_skin[np.asarray(self.marker_geoms, dtype=int)[np.asarray(dropped, bool)]] = True
        meshes = []
        for tessellation, material in self._skins:
            if tessellation.faces.size:
                positions, normals = tessellation.posed(poses)
                meshes.append(self._mesh(len(meshes), tessellation.faces,
                                         in_skin[tessellation.face_owner], positions=positions,
                                         normals=normals, material=material))
        if self.marker_geoms:
            centres = poses[self.marker_geoms, :3, 3]
            positions, faces, outside = ball_fans(centres, self._ball_radii,
                                                  eye=self._camera.center, right=self._camera.R[0])
            shown = outside & ~in_skin[self.marker_geoms]
            ball = {"normals": self._fan_normals} if not self._lit_markers else {  # the ball
                "normals": np.repeat(centres, BALL_FAN_SEGMENTS + 1, axis=0).astype(np.float32),
                "texcoord_0": self._fan_radii}
            meshes.append(self._mesh(len(meshes), faces,
                                     shown[np.arange(len(faces)) // BALL_FAN_SEGMENTS],
                                     positions=positions, color_0=self._fan_colours,
                                     material=self._marker_material, **ball))
        return meshes

    def _mesh(self, slot, faces, keep, **arrays):
        """Body mesh ``slot`` of this frame: the last frame's, refilled, or a new one."""
        shown = faces[keep]
        indices = shown if len(shown) else faces
        mesh = (refill(self.renderer, self.body_nodes[slot].mesh, indices, **arrays)
                if slot < len(self.body_nodes) else
                self._pyrender.Mesh([self._pyrender.Primitive(indices=indices, **arrays)]))
        mesh.is_visible = len(shown) > 0
        return mesh

    def set_camera(self, camera):
        """Aim the renderer's camera like a :class:`~synth_data.rig.Camera`."""
        if tuple(camera.size) != self.size:
            raise InputError(f"camera {camera.name}: size {camera.size} differs from the "
                             f"renderer's {self.size}")
        self._lens = LensMap(camera) if np.any(camera.distortions) else None
        camera = camera if self._lens is None else self._lens.pinhole  # its ideal canvas
        cam = self.camera_node.camera
        cam.fx, cam.fy, cam.cx, cam.cy = gl_intrinsics(camera)
        self._camera = camera
        self._canvas = tuple(camera.size)
        self._principal = (cam.cx, cam.cy)
        self.scene.set_pose(self.camera_node, gl_pose(camera))
        self.renderer.viewport_width, self.renderer.viewport_height = self._canvas
        self._backdrop = self._render_backdrop()

    def _render_backdrop(self):
        """The static floor and background seen by this camera, rendered once."""
        for node in self.body_nodes:
            node.mesh.is_visible = False
        if self.floor_node is not None:
            self.floor_node.mesh.is_visible = True
        self.scene.bg_color = (*BACKGROUND_RGB, 1.0)
        try:
            return self.renderer.render(self.scene)
        finally:
            if self.floor_node is not None:
                self.floor_node.mesh.is_visible = False
            self.scene.bg_color = (0.0, 0.0, 0.0, 0.0)

    def render(self, poses, *, dropped=None):
        """Render one frame, instantaneous or exposed over sub-frame poses.

        Parameters
        ----------
        poses : np.ndarray [shape=(G, 4, 4) or (S, G, 4, 4)]
            World pose of every geom; with ``S`` sub-frames (an odd number, evenly spaced
            over the exposure), the body's passes are averaged in linear light (motion
            blur, :mod:`synth_data.realism`) inside one crop holding them all.
        dropped : np.ndarray [shape=(M,)], optional
            Markers drawn as body in this frame.

        Returns
        -------
        rgb : np.ndarray [shape=(H, W, 3), dtype=uint8]
        depth : np.ndarray [shape=(H, W)]
            Distance along the optical axis (m) at the frame's own (middle) instant; 0
            where nothing was drawn.
        """
        exposure = np.asarray(poses)
        exposure = exposure.reshape(-1, *exposure.shape[-3:])
        floor_rgb, floor_depth = self._backdrop
        rgb, depth = floor_rgb.copy(), floor_depth.copy()
        box = self.body_box(exposure) if self.crop else (0, 0, *self._canvas)
        if box is not None:  # else the body is wholly outside this camera's view
            x0, y0, w, h = self._crop(box)
            window = np.s_[y0:y0 + h, x0:x0 + w]
            passes = [composite(*self._body_pass(sub, dropped, (x0, y0, w, h)),
                                floor_rgb[window], floor_depth[window]) for sub in exposure]
            rgb[window] = (passes[0][0] if len(passes) == 1
                           else linear_mean([p[0] for p in passes]))
            depth[window] = passes[len(passes) // 2][1]
        return (rgb, depth) if self._lens is None else self._lens.remap(rgb, depth)

    def _body_pass(self, poses, dropped, crop):
        """The body alone over a transparent background, rendered in ``crop``."""
        meshes = self._body_meshes(poses, dropped)
        if not self.body_nodes:  # later frames refill these meshes (:func:`refill`)
            self.body_nodes = [self._add(mesh=mesh) for mesh in meshes]
        x0, y0, w, h = crop
        cam = self.camera_node.camera
        cam.cx, cam.cy = self._principal[0] - x0, self._principal[1] - y0
        self.renderer.viewport_width, self.renderer.viewport_height = w, h
        try:
            return self.renderer.render(self.scene, flags=self._pyrender.RenderFlags.RGBA)
        finally:
            cam.cx, cam.cy = self._principal

    def body_box(self, poses):
        """Pixels the body's geoms can cover in the current camera.

        Each geom's bounding spheres (:func:`_bounding_spheres`) are projected with the
        pinhole model the renderer uses (no lens distortion): a sphere of radius ``r``
        centred at ``(X, Z)`` in a camera's x-z plane spans the angles ``atan2(X, Z) +-
        asin(r / hypot(X, Z))`` about the optical axis, so ``u = fx tan(angle) + cx``
        bounds its image exactly, and likewise ``v`` in the y-z plane.

        Parameters
        ----------
        poses : np.ndarray [shape=(..., G, 4, 4)]
            World pose of every geom; with leading axes (sub-frames of a motion-blurred
            frame, say) the box covers them all.

        Returns
        -------
        tuple of int or None
            ``(x0, y0, x1, y1)``, half-open pixel bounds grown by :data:`CROP_MARGIN_PX`
            and clipped to the image; the whole image if a sphere crosses the near plane;
            None if the box is empty (the body is outside the view).
        """
        geom, offset, radius = self._bounds
        poses = np.asarray(poses)[..., geom, :, :]
        centres = poses[..., :3, 3] + poses[..., :3, 2] * offset[:, None]
        camera = self._camera
        x, y, z = np.moveaxis(centres @ camera.R.T + camera.tvec, -1, 0)
        radius = np.broadcast_to(radius, z.shape)
        if np.any((z - radius <= Z_NEAR_M) & (z + radius >= Z_NEAR_M)):
            return (0, 0, *self._canvas)  # the near plane cuts a sphere: no finite bound
        front = z - radius > Z_NEAR_M
        if not np.any(front):
            return None
        x, y, z, radius = x[front], y[front], z[front], radius[front]
        (fx, _, cx), (_, fy, cy) = camera.matrix[:2]
        u = fx * tangent_extent(x, z, radius) + cx
        v = fy * tangent_extent(y, z, radius) + cy
        # pixel i covers [i - 0.5, i + 0.5) in OpenCV image coordinates
        x0, y0 = np.floor(np.array([u[0].min(), v[0].min()]) + 0.5).astype(int) - CROP_MARGIN_PX
        x1, y1 = np.floor(np.array([u[1].max(), v[1].max()]) + 0.5).astype(int) + (
            1 + CROP_MARGIN_PX)
        width, height = self._canvas
        x0, x1 = max(int(x0), 0), min(int(x1), width)
        y0, y1 = max(int(y0), 0), min(int(y1), height)
        if x0 >= x1 or y0 >= y1:
            return None
        return x0, y0, x1, y1

    def _crop(self, box):
        """Origin and size ``(x0, y0, w, h)`` of the rendered crop holding ``box``."""
        x0, y0, x1, y1 = box
        width, height = self._canvas
        w = min(width, -(-(x1 - x0) // CROP_STEP_PX) * CROP_STEP_PX)
        h = min(height, -(-(y1 - y0) // CROP_STEP_PX) * CROP_STEP_PX)
        return min(x0, width - w), min(y0, height - h), w, h

    def close(self):
        """Release the GL context."""
        self.renderer.delete()


def marker_visibility(depth, camera, markers, radius_m):
    """Which markers the depth buffer shows unoccluded.

    Parameters
    ----------
    depth : np.ndarray [shape=(H, W)]
    camera : synth_data.rig.Camera
    markers : np.ndarray [shape=(M, 3)]
        Marker centres (m, world frame).
    radius_m : float

    Returns
    -------
    visible : np.ndarray [shape=(M,), dtype=bool]
    """
    z = markers @ camera.R[2] + camera.tvec[2]
    uv = camera.project(markers)
    h, w = depth.shape
    inside = np.all(np.isfinite(uv), axis=1) & (z > 0)
    px = np.where(inside[:, None], np.round(np.nan_to_num(uv)).astype(int), 0)
    inside &= (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    d = depth[np.clip(px[:, 1], 0, h - 1), np.clip(px[:, 0], 0, w - 1)]
    return inside & (d > 0) & (d >= z - radius_m - DEPTH_TOLERANCE_M)
