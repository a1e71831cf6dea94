"""aniposelib's triangulation on our marker detections, then our inverse kinematics.

The anipose ecosystem (Karashchuk et al. 2021) calibrates a rig and triangulates
labelled 2D keypoints. These trackers hand it the system's own detections
(``markers2d.npz`` of the capture stage) and the take's ``cameras.toml``, which is
already in aniposelib's ``CameraGroup.dump`` layout, so only the triangulation differs
from our baseline (:mod:`dancebench.capture.triangulate`):

- :class:`AniposeDLT` (``aniposelib``) -- ``CameraGroup.triangulate``: one DLT over
  every camera that sees the point;
- :class:`AniposeRansac` (``aniposelib-ransac``) -- ``CameraGroup.triangulate_ransac``:
  per point, every subset of at least two cameras is triangulated and the one with the
  least reprojection error kept (aniposelib's ``triangulate_possible`` with one
  candidate per camera).

aniposelib triangulates *labelled* points. Our detections are labelled by colour only:
two markers sharing a colour (left and right) fill that colour's slots in an order that
may differ between cameras. :func:`label_pairs` makes the order agree first: per frame,
the camera-pair order of each colour pair that is consistent with the epipolar geometry
(Hartley & Zisserman 2004, section 9.2) of a reference camera seeing both -- in every
other camera the order whose summed point-to-epipolar-line distances is smaller. The
inverse kinematics of the baseline (:class:`~dancebench.capture.ik.PoseFitter`, which
assigns points to markers within a colour) then fits the 22 DoF per frame. The
trackers write ``angles.npy`` and the triangulated ``markers3d.npy`` (slot order of the
detections). Without detections (a take outside the bench) our detector runs first.

aniposelib 0.7.2 is the version used: 0.8 triangulates through jax. It is installed
with ``--no-deps`` (``scripts/setup.sh``): its requirement ``opencv-contrib-python``
would replace the headless OpenCV build dancebench uses. Its per-point DLT,
``triangulate_simple``, is a numba function compiled with ``parallel=True``, so each
of its thousands of calls per take starts numba's thread pool. :func:`_serial_dlt`
recompiles the same Python function serial, cached on disk (plugin processes that run
side by side compile under one lock, :mod:`dancebench.compile_lock`); the arithmetic is
unchanged.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from dancebench.capture.markers import MarkerDetections
from dancebench.capture.triangulate import TriangulationTracker
from dancebench.files import atomic_write
from dancebench.io import load_take
from dancebench.plugins.base import Tracker


def _line_distance(lines, uv):
    """Distance (px) of pixels ``(..., 2)`` to lines ``(..., 3)``; NaN stays NaN."""
    num = np.abs(lines[..., 0] * uv[..., 0] + lines[..., 1] * uv[..., 1] + lines[..., 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / np.hypot(lines[..., 0], lines[..., 1])


def label_pairs(cameras, uv, colour):
    """Reorder the two slots of every shared colour so they mean one marker in all cameras.

    Parameters
    ----------
    cameras : dancebench.capture.cameras.CameraGroup
        In the order of the detections.
    uv : np.ndarray [shape=(C, T, S, 2)]
        Raw detections (NaN where none).
    colour : np.ndarray [shape=(S,), dtype=int]

    Returns
    -------
    np.ndarray [shape=(C, T, S, 2)]
        ``uv`` with the two slots of a colour swapped in the cameras and frames where the
        other order agrees better with the reference camera's epipolar lines.
    """
    out = np.array(uv, dtype=float)
    und = np.stack([cam.undistort(out[c]) for c, cam in enumerate(cameras)])
    F = cameras.fundamental_matrices()
    T = out.shape[1]
    for c0 in np.unique(colour):
        slots = np.flatnonzero(colour == c0)
        if len(slots) != 2:
            continue
        pair = und[:, :, slots]                                     # (C, T, 2, 2)
        both = np.all(np.isfinite(pair[..., 0]), axis=2)            # (C, T)
        if not both.any():
            continue
        ref = np.argmax(both, axis=0)                               # first camera seeing both
        ok = both[ref, np.arange(T)]
        x_ref = np.concatenate([pair[ref, np.arange(T)], np.ones((T, 2, 1))], axis=-1)
        for c in range(len(cameras)):
            lines = np.einsum("tij,tkj->tki", F[ref, c], x_ref)    # (T, 2 ref points, 3)
            d = np.nan_to_num(_line_distance(lines[:, None], pair[c][:, :, None]), nan=0.0)
            swap = ok & (ref != c) & (d[:, 0, 1] + d[:, 1, 0] < d[:, 0, 0] + d[:, 1, 1])
            sl = out[c][:, slots]
            out[c, swap, slots[0]], out[c, swap, slots[1]] = sl[swap, 1], sl[swap, 0]
    return out


class AniposeDLT(Tracker):
    """aniposelib ``triangulate`` (one DLT over every camera) per detection slot, then IK."""

    name = "aniposelib"

    def available(self):
        """True when aniposelib (without jax) imports."""
        try:
            from aniposelib.cameras import CameraGroup  # noqa: F401
        except ImportError as err:
            return False, (f"aniposelib is not installed ({err}; pip install --no-deps "
                           "aniposelib==0.7.2 toml pandas)")
        return True, ""

    def warm_up(self):
        """Import aniposelib and compile its DLT on one point seen by two cameras."""
        from aniposelib.cameras import Camera, CameraGroup

        matrix = [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]]
        group = CameraGroup([Camera(matrix=matrix, size=(640, 480), tvec=(x, 0.0, 3.0))
                             for x in (-0.5, 0.5)])
        self.triangulate(group, np.array([[[300.0, 240.0]], [[340.0, 240.0]]]))

    def triangulate(self, group, uv):
        """``(C, N, 2)`` raw pixels -> ``(N, 3)`` metres by one DLT per point."""
        _serial_dlt()
        return group.triangulate(uv, undistort=True)

    def track(self, take, out, *, detections=None):
        """Triangulate every frame's detections with aniposelib, fit the pose by our IK."""
        from aniposelib.cameras import CameraGroup

        take, out = load_take(take), Path(out)
        with tempfile.TemporaryDirectory() as tmp:
            if detections is None:
                from dancebench.capture.run import capture_take

                capture_take(take, Path(tmp) / "capture", tracker="triangulate",
                             progress=False)
                detections = Path(tmp) / "capture" / "markers2d.npz"
            found = MarkerDetections.load(detections)
        group = CameraGroup.load(str(take.path / "cameras.toml"))
        group = group.subset_cameras_names(found.cameras)
        cameras = take.cameras.subset(found.cameras)
        uv = label_pairs(cameras, found.uv, found.colour)
        C, T, S, _ = uv.shape
        points = np.asarray(self.triangulate(group, uv.reshape(C, T * S, 2)),
                            dtype=float).reshape(T, S, 3)
        tracker = TriangulationTracker(take.body, cameras, found.colour)
        angles = np.stack([tracker._fit(p)[0] for p in points])
        atomic_write(out / "markers3d.npy", lambda f: np.save(f, points))
        atomic_write(out / "angles.npy", lambda f: np.save(f, angles))


def _serial_dlt():
    """Replace aniposelib's ``triangulate_simple`` by a serial build (module docstring)."""
    import numba
    from aniposelib import cameras

    if not getattr(cameras.triangulate_simple, "_dancebench_serial", False):
        serial = numba.njit(cache=True)(cameras.triangulate_simple.py_func)
        serial._dancebench_serial = True
        cameras.triangulate_simple = serial


class AniposeRansac(AniposeDLT):
    """aniposelib ``triangulate_ransac`` (at least two cameras) per detection slot, then IK.

    Not run by a bench unless asked for (``in_bench``): aniposelib searches every subset
    of cameras per point in Python, minutes per take with eight cameras.
    """

    name = "aniposelib-ransac"
    in_bench = False

    def triangulate(self, group, uv):
        """``(C, N, 2)`` raw pixels -> ``(N, 3)`` metres, NaN where not triangulated."""
        _serial_dlt()
        return group.triangulate_ransac(uv, undistort=True, min_cams=2)[0]
