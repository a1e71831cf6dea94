"""Calibrating the rig from a take's ChArUco session (``calib/``), as a lab does it.

Input (docs/take-format.md, ``calib/``): ``calib/board.toml`` describes the printed board
(``[board]``: ``squares``, ``square_length_m``, ``marker_length_m``, ``dictionary``) and the
protocol (``[protocol] floor_frames``: the first frames show the board lying face up on
the floor where the lab's origin is); ``calib/NAME.*`` is one video per camera of
``take.json``, all filmed at once.

Method:

1. **Detection.** ``cv2.aruco.CharucoDetector`` finds the board's inner corners in every
   frame; a frame narrower than :data:`UPSAMPLE_BELOW_PX` is enlarged twice (bicubic)
   first, as ArUco's bit sampling needs a few pixels per bit. A view counts with at
   least :data:`MIN_CORNERS` corners.
2. **Intrinsics.** Zhang's method per camera (``cv2.calibrateCamera`` on the board's
   planar views; Zhang, "A flexible new technique for camera calibration", PAMI 2000),
   with k3 held at zero.
3. **Extrinsics.** Each view's board pose (``cv2.solvePnP``) gives, for two cameras
   seeing the same frame, their relative pose; the pairs sharing the most frames form a
   spanning tree from the first camera, and each edge takes the median of its
   estimates (rotations by their chordal mean). The board's pose per frame follows
   from the cameras that see it.
4. **Bundle adjustment.** Every camera's intrinsics (fx, fy, cx, cy), distortion (k1, k2,
   p1, p2) and pose, and every board pose, are refined together by minimising the
   corners' reprojection error (``scipy.optimize.least_squares``, Triggs et al.,
   "Bundle adjustment -- a modern synthesis", 1999) with a sparse Jacobian and a
   soft-L1 loss of 1 px scale; the first camera's pose is held (the gauge) and the
   floor frames share one board pose.
5. **World frame.** The lab's convention: the board lying on the floor defines the
   world, its origin corner the origin, its x axis the world's x and its printed face's
   normal (board -z) the world's z, up.

This module offers :func:`load_board`, :func:`detect_views` and :func:`calibrate`.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from dancebench.capture.calibrate_ba import adjust, relative_poses
from dancebench.capture.cameras import Camera, CameraGroup
from dancebench.errors import InputError, TakeError
from dancebench.files import read_toml

#: Frames narrower than this are enlarged twice before detection (pixels).
UPSAMPLE_BELOW_PX = 800
#: Fewest ChArUco corners for a view to count.
MIN_CORNERS = 6
_BOARD_KEYS = ("squares", "square_length_m", "marker_length_m", "dictionary")


def load_board(path):
    """The ChArUco board and floor-frame count of ``calib/board.toml``.

    Returns
    -------
    board : cv2.aruco.CharucoBoard
    floor_frames : int

    Raises
    ------
    InputError
        The file is missing, or a field is absent or of the wrong type.
    """
    data = read_toml(path, "calibration board file")
    spec = data.get("board", {})
    missing = [k for k in _BOARD_KEYS if k not in spec]
    if missing:
        raise InputError(f"{path}: [board] lacks {missing}; expected {list(_BOARD_KEYS)}")
    floor = data.get("protocol", {}).get("floor_frames")
    if not isinstance(floor, int) or isinstance(floor, bool) or floor < 1:
        raise InputError(f"{path}: [protocol] floor_frames = {floor!r}, expected an integer "
                         ">= 1 (frames showing the board on the floor at the origin)")
    name = spec["dictionary"]
    if not isinstance(name, str) or not hasattr(cv2.aruco, name):
        raise InputError(f"{path}: [board] dictionary = {name!r}, expected an OpenCV ArUco "
                         "dictionary name such as 'DICT_4X4_50'")
    try:
        board = cv2.aruco.CharucoBoard(
            tuple(int(n) for n in spec["squares"]), float(spec["square_length_m"]),
            float(spec["marker_length_m"]),
            cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)))
    except (TypeError, ValueError, cv2.error) as exc:
        raise InputError(f"{path}: [board] {spec} is not a ChArUco board: {exc}") from None
    return board, floor


def detect_views(path, board):
    """The board's corners in every frame of one calibration video.

    Returns
    -------
    views : dict
        Frame index -> (object points (N, 3), image points (N, 2)) for frames with at
        least :data:`MIN_CORNERS` corners.
    size : tuple of int
        Frame width and height.
    """
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise TakeError(f"{path}: OpenCV cannot open this calibration video")
    detector = cv2.aruco.CharucoDetector(board)
    views, size, k = {}, None, 0
    try:
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            size = (grey.shape[1], grey.shape[0])
            scale = 2 if size[0] < UPSAMPLE_BELOW_PX else 1
            if scale > 1:
                grey = cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
            corners, ids, _, _ = detector.detectBoard(grey)
            if ids is not None and len(ids) >= MIN_CORNERS:
                obj, img = board.matchImagePoints(corners, ids)
                # bicubic enlargement maps pixel centre u to scale * u + (scale - 1) / 2
                img = (img.reshape(-1, 2) - (scale - 1) / 2) / scale
                views[k] = (obj.reshape(-1, 3).astype(np.float64), img.astype(np.float64))
            k += 1
    finally:
        capture.release()
    if size is None:
        raise TakeError(f"{path}: no frame could be decoded")
    return views, size


def _calib_videos(take):
    """Camera names of ``take.json`` and their ``calib/`` videos."""
    meta_path = take / "take.json"
    try:
        names = json.loads(meta_path.read_text())["cameras"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise TakeError(f"{meta_path}: cannot read the camera names ({exc})") from None
    videos = {}
    for name in names:
        found = sorted(p for p in (take / "calib").glob(f"{name}.*") if p.suffix != ".toml")
        if not found:
            raise TakeError(f"{take / 'calib'}: no calibration video {name}.* for camera "
                            f"{name!r} of take.json")
        videos[name] = found[0]
    return videos


def _intrinsics(name, views, size):
    """Zhang's calibration of one camera from its board views: K and 5 distortions."""
    if len(views) < 3:
        raise InputError(f"camera {name!r}: the board is seen in {len(views)} frames of its "
                         "calibration video, expected at least 3 for its intrinsics")
    obj = [v[0].astype(np.float32) for v in views.values()]
    img = [v[1].astype(np.float32) for v in views.values()]
    _, K, dist, _, _ = cv2.calibrateCamera(obj, img, size, None, None,
                                           flags=cv2.CALIB_FIX_K3)
    return K, dist.reshape(-1)[:5]


def _check_seen(observations):
    """Every camera sees the board, and in frames shared with another camera."""
    unseen = [n for n, v in observations.items() if not v]
    if unseen:
        raise InputError(f"cameras {unseen}: the board is never seen in their calibration "
                         "videos (calib/); they cannot be calibrated")
    linked, frontier = {next(iter(observations))}, [next(iter(observations))]
    while frontier:
        a = frontier.pop()
        for b, views in observations.items():
            if b not in linked and set(views) & set(observations[a]):
                linked.add(b)
                frontier.append(b)
    alone = [n for n in observations if n not in linked]
    if alone:
        raise InputError(f"cameras {alone}: never see the board in the same frame as cameras "
                         f"{sorted(linked)}; at least two cameras must see it at once to relate "
                         "them")


def calibrate(take):
    """Calibrate a take's rig from its ``calib/`` session.

    Parameters
    ----------
    take : str or Path
        The take folder (``take.json`` names the cameras).

    Returns
    -------
    cameras : CameraGroup
        In the lab's world frame (the floor board), ``take.json``'s camera order.
    report : dict
        ``reprojection_px`` (RMS over all corners), per camera ``reprojection_px`` and
        ``views``, ``board_frames`` and ``world_frame``.

    Raises
    ------
    InputError
        The board is unseen by a camera, never seen by two at once, or not on the floor.
    """
    take = Path(take)
    board, floor_frames = load_board(take / "calib" / "board.toml")
    observations, sizes = {}, {}
    for name, path in _calib_videos(take).items():
        observations[name], sizes[name] = detect_views(path, board)
    _check_seen(observations)
    names = list(observations)
    intrinsics = {n: _intrinsics(n, observations[n], sizes[n]) for n in names}
    floor = [(n, k) for n in names for k in observations[n] if k < floor_frames]
    if not floor:
        raise InputError(f"cameras {names}: none sees the board on the floor (the first "
                         f"{floor_frames} frames of calib/); the world frame cannot be fixed")
    poses = relative_poses(names, observations, intrinsics)
    result = adjust(names, observations, intrinsics, poses, floor_frames=floor_frames)
    cameras = [Camera(n, sizes[n], result["K"][n], *result["world"][n], result["dist"][n])
               for n in names]
    for camera in cameras:
        values = np.concatenate([camera.matrix.ravel(), camera.distortions, camera.rotation,
                                 camera.translation])
        if not np.all(np.isfinite(values)):
            raise InputError(f"camera {camera.name!r}: calibration did not converge (non-"
                             "finite parameters); film more board views")
    report = {"reprojection_px": result["rms_px"],
              "cameras": {n: {"reprojection_px": result["rms_by_camera"][n],
                              "views": len(observations[n])} for n in names},
              "board_frames": result["n_frames"],
              "world_frame": "board lying on the floor: origin at its origin corner, x along "
                             "its squares' rows, z up"}
    return CameraGroup(cameras), report
