"""A validated take as the system sees it (:class:`Take`), read by :func:`load_take`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2

from dancebench.body import Body
from dancebench.capture.cameras import CameraGroup
from dancebench.errors import TakeError
from dancebench.io.meta import N_DOF, listed_files, read_meta, refuse_outside, verify_hash
from dancebench.io.parts import check_audio, check_video, read_body, read_rig, read_segments


@dataclass
class Take:
    """A validated take, as the system sees it.

    Attributes
    ----------
    path : Path
    meta : dict
        The documented fields of ``take.json`` (:data:`TAKE_FIELDS`) it has.
    fps : float
    n_frames : int
    sample_rate : int
    body : dancebench.body.Body
    cameras : CameraGroup
        In the order of ``take.json``'s ``cameras``.
    video_paths : dict of str to Path
        Camera name to its video file.
    audio_path : Path
    segments : list of tuple
        ``(figure, genre, start_frame, end_frame)``, end exclusive; empty without labels.
    """

    path: Path
    meta: dict
    fps: float
    n_frames: int
    sample_rate: int
    body: Body
    cameras: CameraGroup
    video_paths: dict
    audio_path: Path
    segments: list

    def frames(self, camera_name):
        """Decode one camera's video frame by frame.

        Parameters
        ----------
        camera_name : str

        Yields
        ------
        frame : np.ndarray [shape=(H, W, 3), dtype=uint8]
            BGR.

        Raises
        ------
        TakeError
            The video ends before ``n_frames`` frames.
        """
        if camera_name not in self.video_paths:
            raise TakeError(f"{self.path}: no camera {camera_name!r}; cameras: "
                            f"{', '.join(self.video_paths)}")
        path = self.video_paths[camera_name]
        capture = cv2.VideoCapture(str(path))
        try:
            for k in range(self.n_frames):
                ok, frame = capture.read()
                if not ok:
                    raise TakeError(f"{path}: decoding stopped after {k} frames, take.json says "
                                    f"{self.n_frames} (is the video truncated?)")
                yield frame
        finally:
            capture.release()


def load_take(path, *, n_dof=N_DOF, verify=False, allow_outside=False):
    """Read and validate a take directory (everything but ``truth/``).

    Parameters
    ----------
    path : str or Path
    n_dof : int or None
        Expected DoF count of ``body.json`` (22 for the paper's body); None accepts any.
    verify : bool
        Also check the sha256 of every file listed in ``take.json``.
    allow_outside : bool
        Read files that symbolic links inside the take lead to outside it (by default
        such a take is refused, :func:`dancebench.io.meta.refuse_outside`).

    Returns
    -------
    Take

    Raises
    ------
    TakeError
        A file is missing or disagrees with ``take.json``, or an entry leads outside the
        take (without ``allow_outside``).
    InputError
        ``body.json`` or ``cameras.toml`` is malformed.
    """
    path = Path(path)
    if not allow_outside and path.is_dir():
        refuse_outside(path)
    meta = read_meta(path, "take")
    body = read_body(path, n_dof)
    rig = read_rig(path, meta)
    videos = {cam.name: check_video(path, meta, cam) for cam in rig}
    audio_path = check_audio(path, meta)
    segments = read_segments(path / "segments.csv", meta["n_frames"])
    if verify:
        for rel, digest in listed_files(meta):
            verify_hash(path, rel, digest)
    return Take(path=path, meta=meta, fps=float(meta["fps"]), n_frames=meta["n_frames"],
                sample_rate=meta["sample_rate"], body=body, cameras=rig,
                video_paths=videos, audio_path=audio_path, segments=segments)
