"""The body's meshes for the renderer: tessellations, marker fans and bounding spheres.

The renderer (:mod:`synth_data.render`) draws the body as a few meshes rebuilt each
frame. Curved geoms are tessellated no finer than their image needs: the chords of a
capsule's circles stay within :data:`CHORD_GAP_M` of the surface (:func:`sections`), a
shaded ball is an icosphere of :data:`BALL_SUBDIVISIONS`. A marker ball, one flat
colour, is a camera-facing fan with the ball's exact outline (:func:`ball_fans`). For
the body's screen box, every geom lies inside a few spheres (:func:`bounding_spheres`),
whose image extents :func:`tangent_extent` gives.

Conventions: geoms are the dicts of :meth:`synth_data.humanoid.Humanoid.geoms`; a
capsule's axis is its local z, centred on the origin (MuJoCo); lengths in metres.

This module offers :func:`tessellate`, :class:`Tessellation`, :func:`sections`,
:func:`ball_fans`, :func:`bounding_spheres` and :func:`tangent_extent`.
"""

from __future__ import annotations

import numpy as np

from synth_data.errors import InputError

#: Largest gap between a curved surface and the chords of its tessellation (m): half a
#: pixel 3 m from the default 640-pixel, 65-degree camera.
CHORD_GAP_M = 0.003
#: Icosphere subdivisions of a shaded (non-marker) ball: 80 faces.
BALL_SUBDIVISIONS = 1
#: Rim segments of the fan that draws a marker ball (see :func:`ball_fans`).
BALL_FAN_SEGMENTS = 12


def tessellate(trimesh, geom):
    """Vertices, vertex normals and faces of a ball or capsule in its own frame.

    A capsule's axis is its local z, centred on the origin, as in MuJoCo.
    """
    radius = geom["size"][0]
    if geom["type"] == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=BALL_SUBDIVISIONS, radius=radius)
    elif geom["type"] == "capsule":
        around = sections(radius)
        mesh = trimesh.creation.capsule(height=2 * geom["size"][1], radius=radius,
                                        count=(around // 2, around))
    else:
        raise InputError(f"geom {geom['name']!r}: type {geom['type']!r} cannot be rendered")
    return mesh.vertices, mesh.vertex_normals, mesh.faces


def ball_fans(centres, radii, *, eye, right):
    """Fans of triangles whose images are those of the balls, for an eye at ``eye``.

    The image of a ball of radius ``r`` at distance ``d`` from the centre of projection
    is bounded by the cone of rays tangent to it; they touch it on a circle of radius
    ``r sqrt(1 - r^2 / d^2)`` centred ``r^2 / d`` in front of the ball's centre, in the
    plane normal to the line of sight. A fan from the ball's nearest point (its apex,
    which projects onto the centre's image) to a regular polygon of that circle's area,
    centred on it in that plane, therefore covers the ball's image up to the polygon's
    corners and chords (its outline crosses the circle's twice per side, so area and
    centroid are unbiased) -- in any pinhole camera at ``eye``, whatever its orientation
    -- with depth exact at the apex and, inside the ball's outline, never nearer than
    its surface (the fan lies inside the ball there). A constant-colour ball is drawn so
    with one triangle per rim segment and none facing away; only a surface passing
    between the ball's front and the fan (through the ball) shows where the ball would
    have hidden it.

    Parameters
    ----------
    centres : np.ndarray [shape=(M, 3)]
    radii : np.ndarray [shape=(M,)]
    eye : np.ndarray [shape=(3,)]
        Centre of projection (world frame).
    right : np.ndarray [shape=(3,)]
        A unit direction off every line of sight that matters (the camera's image
        x-axis), from which the rim's in-plane axes are built.

    Returns
    -------
    positions : np.ndarray [shape=(M * (BALL_FAN_SEGMENTS + 1), 3), dtype=float32]
        Each ball's apex, then its rim.
    faces : np.ndarray [shape=(M * BALL_FAN_SEGMENTS, 3), dtype=int]
        Ball by ball.
    outside : np.ndarray [shape=(M,), dtype=bool]
        The eye is outside the ball (else its fan is meaningless: leave it out).
    """
    n = BALL_FAN_SEGMENTS
    sight = centres - eye
    distance = np.linalg.norm(sight, axis=1)
    ahead = sight / distance[:, None]
    across = right - (ahead @ right)[:, None] * ahead
    across /= np.maximum(np.linalg.norm(across, axis=1), 1e-12)[:, None]
    up = np.cross(ahead, across)
    ratio = np.minimum(radii / distance, 1.0)
    rim_centre = centres - (radii * ratio)[:, None] * ahead
    angle = 2.0 * np.pi * np.arange(n) / n
    # the polygon of the circle's area: its outline crosses the circle's, unbiased
    rim_radius = radii * np.sqrt(1.0 - ratio ** 2) * np.sqrt(2.0 * np.pi / (n * np.sin(angle[1])))
    rim = rim_centre[:, None] + rim_radius[:, None, None] * (
        np.cos(angle)[:, None] * across[:, None] + np.sin(angle)[:, None] * up[:, None])
    apex = centres - radii[:, None] * ahead
    positions = np.concatenate([apex[:, None], rim], axis=1).reshape(-1, 3)
    k = np.arange(n)
    fan = np.column_stack([np.zeros(n, dtype=int), 1 + k, 1 + (k + 1) % n])
    faces = (fan[None] + (n + 1) * np.arange(len(centres))[:, None, None]).reshape(-1, 3)
    return positions.astype(np.float32), faces, distance > radii


def sections(radius_m, *, least=8):
    """Sides of the polygon whose chords stay within :data:`CHORD_GAP_M` of a circle.

    A chord spanning ``2 pi / n`` of a circle of radius ``r`` lies ``r (1 - cos(pi / n))``
    inside it at its middle; the smallest even ``n`` (at least ``least``) that keeps this
    within the gap.
    """
    n = np.pi / np.arccos(max(1.0 - CHORD_GAP_M / radius_m, -1.0))
    return max(least, 2 * int(np.ceil(n / 2)))


class Tessellation:
    """Some geoms' tessellations in their own frames, stacked for one draw.

    Parameters
    ----------
    trimesh : module
    geoms : list of dict
    members : list of int
        Indices into ``geoms`` of the geoms to stack.

    Attributes
    ----------
    vertices, normals : np.ndarray [shape=(V, 3)]
        In each vertex's own geom frame.
    faces : np.ndarray [shape=(F, 3), dtype=int]
        Into the stacked vertices.
    owner : np.ndarray [shape=(V,), dtype=int]
    face_owner : np.ndarray [shape=(F,), dtype=int]
        Geom index of each vertex and face.
    """

    def __init__(self, trimesh, geoms, members):
        parts = [tessellate(trimesh, geoms[g]) for g in members]
        n_vertices = [len(v) for v, _, _ in parts]
        offsets = np.cumsum([0, *n_vertices])[:-1]
        self.vertices = np.concatenate([v for v, _, _ in parts] or [np.zeros((0, 3))])
        self.normals = np.concatenate([n for _, n, _ in parts] or [np.zeros((0, 3))])
        self.faces = np.concatenate([f + o for (_, _, f), o in zip(parts, offsets, strict=True)]
                                    or [np.zeros((0, 3), dtype=int)])
        self.owner = np.repeat(np.asarray(members, dtype=int), n_vertices)
        self.face_owner = np.repeat(np.asarray(members, dtype=int), [len(f) for _, _, f in parts])

    def posed(self, poses):
        """World positions and normals (float32) under ``poses`` (G, 4, 4)."""
        pose = poses[self.owner]
        rotation = pose[:, :3, :3]
        positions = np.einsum("vij,vj->vi", rotation, self.vertices) + pose[:, :3, 3]
        normals = np.einsum("vij,vj->vi", rotation, self.normals)
        return positions.astype(np.float32), normals.astype(np.float32)


def bounding_spheres(geoms):
    """Spheres that hold every body geom: ``(geom index, offset along local z, radius)``.

    A capsule is the union of the balls along its axis, so its two end-cap spheres bound
    its image (the image of a convex hull is the hull of the images); a sphere is its own
    bound. The tessellations lie inside these shapes; a marker fan's outline strays past
    its ball's image by no more than the equal-area polygon's corners, a small fraction
    of the image's radius (the renderer's crop margin covers it). The floor is not the
    body's.
    """
    rows = []
    for g, geom in enumerate(geoms):
        radius = geom["size"][0]
        if geom["type"] == "capsule":
            rows += [(g, -geom["size"][1], radius), (g, geom["size"][1], radius)]
        elif geom["type"] == "sphere":
            rows.append((g, 0.0, radius))
    geom, offset, radius = zip(*rows, strict=True) if rows else ((), (), ())
    return np.array(geom, dtype=int), np.array(offset, dtype=float), np.array(radius, dtype=float)


def tangent_extent(lateral, depth, radius):
    """``tan`` of the two angles a ball's tangent planes make with the optical axis.

    For a ball in front of the camera (``depth > radius``), seen in the plane of the
    optical axis and one image axis: ``atan2(lateral, depth) -+ asin(radius / distance)``.

    Returns
    -------
    np.ndarray [shape=(2, N)]
        Lower and upper bounds of ``lateral / depth`` over the ball.
    """
    centre = np.arctan2(lateral, depth)
    half = np.arcsin(radius / np.hypot(lateral, depth))
    return np.tan(np.stack([centre - half, centre + half]))
