"""pyrender scene pieces of the studio's renderer (:mod:`synth_data.render`).

Importing pyrender headless (EGL), the studio's directional lights and materials, and
scene nodes whose order in pyrender's sets is the order in which they were added
(:func:`ranked_node`). pyrender keeps a scene's mesh and light nodes in sets, draws the
meshes in set order (after a stable sort by distance, equal for nodes at the origin)
and binds the lights to the shader's uniform slots in set order. A node's default hash
is its memory address, so that order, and with it the rounding of the shader's sum
over the lights and which of two equally near surfaces wins the depth test, would
change from one process to the next.

This module offers :func:`import_pyrender`, :func:`ranked_node`, :func:`light_pose`,
:func:`skin_material`, :func:`composite` (a body pass laid over the backdrop) and
:func:`linear_mean` (an exposure's samples averaged).
"""

from __future__ import annotations

import functools
import os

import cv2
import numpy as np

from synth_data.errors import WorldError


def import_pyrender():
    """The pyrender and trimesh modules, imported for headless EGL rendering.

    Returns
    -------
    pyrender, trimesh : module
    """
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if not hasattr(np, "infty"):  # numpy 2 removed the alias pyrender 0.1.45 still uses
        setattr(np, "infty", np.inf)  # noqa: B010 (an attribute ruff would rewrite)
    try:
        import pyrender
        import trimesh
    except ImportError as err:
        raise WorldError(f"cannot import pyrender ({err}); set PYOPENGL_PLATFORM=egl "
                         "and install the Debian packages libegl1 libegl-mesa0 libgl1 "
                         "libgl1-mesa-dri libopengl0 (make setup does)") from None
    _cache_uniform_locations(pyrender.shader_program)
    return pyrender, trimesh


@functools.cache
def _cache_uniform_locations(shader_program):
    """Look each shader uniform's location up once per program, not once per draw.

    pyrender's ``ShaderProgram.set_uniform`` asks GL for the location of the uniform by
    name (``glGetUniformLocation``) every time it sets one: dozens of calls per draw, a
    noticeable share of a small frame's time on llvmpipe. A location is fixed once a
    program is linked (OpenGL 4.6 core profile, section 7.6), so the module's lookup is
    memoised per (program, name); the memo is cleared whenever a program is linked or
    deleted, since GL may give a new program a deleted one's id. The values set, and so
    the pixels, are unchanged.
    """
    lookup = shader_program.glGetUniformLocation
    memo = {}

    def location(program_id, name):
        key = (int(program_id), name)
        if key not in memo:
            memo[key] = lookup(program_id, name)
        return memo[key]

    def clearing(method):
        @functools.wraps(method)
        def run(self, *args, **kwargs):
            memo.clear()
            return method(self, *args, **kwargs)
        return run

    cls = shader_program.ShaderProgram
    cls._add_to_context = clearing(cls._add_to_context)
    cls._remove_from_context = clearing(cls._remove_from_context)
    shader_program.glGetUniformLocation = location


@functools.cache
def ranked_node(pyrender):
    """The ``Node`` class of pyrender, hashed by a rank given at construction.

    CPython keeps a set of small distinct integer hashes one per slot and iterates it in
    ascending order, so the scene's sets of mesh and light nodes -- and pyrender's draw
    order and light slots with them -- follow the ranks, whatever the nodes' addresses
    and whichever process builds the scene. Equality stays identity; a scene's ranks
    must be distinct.

    Parameters
    ----------
    pyrender : module

    Returns
    -------
    type
        ``RankedNode(rank, **node)``, ``node`` being ``pyrender.Node``'s keywords.
    """

    class RankedNode(pyrender.Node):
        def __init__(self, rank, **node):
            super().__init__(**node)
            self.rank = int(rank)

        def __hash__(self):
            return self.rank

    return RankedNode


def skin_material(pyrender, rgba):
    """A matte material of colour ``rgba`` (the studio's Lambert shader reads its colour)."""
    return pyrender.MetallicRoughnessMaterial(baseColorFactor=tuple(rgba), metallicFactor=0.0,
                                              roughnessFactor=0.8)


def light_pose(*, elevation_deg, azimuth_deg):
    """Pose of a directional light shining down from ``elevation_deg`` at ``azimuth_deg``.

    Returns
    -------
    np.ndarray [shape=(4, 4)]
        A pyrender light shines along its -z axis.
    """
    el, az = np.deg2rad(elevation_deg), np.deg2rad(azimuth_deg)
    direction = -np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    z = -direction
    x = np.cross((0.0, 0.0, 1.0), z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return pose


#: A primitive's vertex attributes in the order pyrender interleaves them in its buffer.
_ATTRIBUTES = ("positions", "normals", "tangents", "texcoord_0", "texcoord_1", "color_0")


def refill(renderer, mesh, indices, **arrays):
    """Give the one primitive of a mesh new vertices and faces, in its GL buffers.

    pyrender uploads a mesh new to the scene into a new vertex array object -- buffers
    generated, attribute pointers set, the last frame's arrays deleted -- which on
    llvmpipe costs more than the frame's body pass draws. A mesh that keeps its vertex
    attributes and only changes their values (the posed body, every frame) can instead
    keep its vertex array and rewrite the contents of its buffers, laid out exactly as
    pyrender's ``Primitive._add_to_context`` lays them (the attributes of
    :data:`_ATTRIBUTES` interleaved as float32, the faces as uint32), so the pixels are
    those of a new mesh.

    Parameters
    ----------
    renderer : pyrender.OffscreenRenderer
        The renderer that drew the mesh.
    mesh : pyrender.Mesh
        A mesh of one primitive.
    indices : np.ndarray [shape=(F, 3)]
    **arrays
        New values of the primitive's vertex attributes (every attribute it was made
        with); ``material`` is ignored (it stays).

    Returns
    -------
    pyrender.Mesh
        ``mesh``.
    """
    from OpenGL import GL

    [primitive] = mesh.primitives
    primitive.positions = arrays["positions"]
    for name in _ATTRIBUTES[1:]:
        if name in arrays:
            setattr(primitive, name, arrays[name])
    primitive.indices = indices
    if primitive._vaid is None:  # not drawn yet: pyrender uploads it at the next render
        return mesh
    columns = [a for a in (getattr(primitive, n) for n in _ATTRIBUTES) if a is not None]
    vertices = np.ascontiguousarray(np.hstack(columns).flatten().astype(np.float32))
    faces = np.ascontiguousarray(primitive.indices.flatten().astype(np.uint32))
    renderer._platform.make_current()
    GL.glBindVertexArray(primitive._vaid)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, primitive._buffers[0])
    GL.glBufferData(GL.GL_ARRAY_BUFFER, vertices.nbytes, vertices, GL.GL_STATIC_DRAW)
    GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, primitive._buffers[-1])
    GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, faces.nbytes, faces, GL.GL_STATIC_DRAW)
    GL.glBindVertexArray(0)
    return mesh


def composite(rgba, depth, floor_rgb, floor_depth):
    """Lay the body (premultiplied by its coverage) over the backdrop.

    Parameters
    ----------
    rgba : np.ndarray [shape=(H, W, 4), dtype=uint8]
        The body pass, premultiplied by its coverage (alpha).
    depth : np.ndarray [shape=(H, W)]
        The body pass's depth (m), 0 where it drew nothing.
    floor_rgb : np.ndarray [shape=(H, W, 3), dtype=uint8]
    floor_depth : np.ndarray [shape=(H, W)]
        The same pixels of the backdrop.

    Returns
    -------
    rgb : np.ndarray [shape=(H, W, 3), dtype=uint8]
    depth : np.ndarray [shape=(H, W)]
        The nearer of the body and the floor.
    """
    uncovered = cv2.cvtColor(255 - rgba[..., 3], cv2.COLOR_GRAY2RGB)
    rgb = cv2.add(cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB),
                  cv2.multiply(floor_rgb, uncovered, scale=1 / 255))
    under_floor = (depth > 0) & (floor_depth > 0) & (floor_depth < depth)
    np.copyto(rgb, floor_rgb, where=under_floor[..., None])
    np.copyto(depth, floor_depth, where=under_floor | (depth == 0))
    return rgb, depth


#: 8-bit code value -> linear light, by the shaders' 2.2 output gamma.
_LINEAR = ((np.arange(256) / 255.0) ** 2.2).astype(np.float32)


def linear_mean(images):
    """The mean of 8-bit images in linear light (an exposure's samples), 8-bit again."""
    mean = np.mean(_LINEAR[np.stack(images)], axis=0)
    return np.round(255.0 * mean ** (1 / 2.2)).astype(np.uint8)
