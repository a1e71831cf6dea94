"""The take writer: a performance or a track on disk, atomically, with its ground truth.

Layout (docs/take-format.md; the contract between the world, the system and the metrics)::

    TAKE/  take.json body.json cameras.toml video/camNN.{mp4,mkv} audio.wav segments.csv
           truth/ angles.npy joints3d.npy markers3d.npy markers2d.npz beats.csv
                  tempo.csv genre.csv keyposes.json world.json
    TRACK/ track.json audio.wav truth/ beats.csv tempo.csv genre.csv world.json

``take.json`` holds only what a real recording has: ``schema``, ``kind`` (``"take"``),
``fps``, ``sample_rate``, ``n_frames``, ``n_samples``, ``size`` ([w, h]), ``cameras``
(names), ``videos`` (camera name -> relative path) and ``files`` (relative path ->
sha256 of every other file). ``track.json`` holds ``schema``, ``kind`` (``"track"``),
``sample_rate``, ``n_samples`` and ``files``. How the world made it is truth, in
``truth/world.json``: ``schema``, ``generator`` (package and version), ``scenario``,
``card`` (``"family"``, ``"paper"`` or null), ``preset`` (all fields), ``seed``,
``config`` (the scenario's options) and ``world`` (the world card drawn for the seed).
Audio is 16-bit PCM mono WAV. The dancer is the performance's ``body_spec`` (the
default body when None) and the studio its ``rig_options`` (:func:`synth_data.rig.make_rig`;
the preset's camera count and image size when None); joint and marker truth come from
MuJoCo (:class:`synth_data.humanoid.Humanoid`). ``markers2d.npz`` holds ``uv``
(C, T, M, 2), the projections of MuJoCo's marker centres by ``cv2.projectPoints`` of the
world's rig (NaN behind a camera), ``visible`` (C, T, M) from the rendered depth and the
drawing (see :mod:`synth_data.videos`) and ``dropped`` (C, T, M), the drawings painted
as body.

Atomicity follows the project's output-folder contract (docs/outputs.md): everything is
written into a hidden sibling folder ``.NAME.tmp-PID-RANDOM`` holding the marker file
``.dancebench`` and renamed into place only when complete; on any error, a full disk or
Ctrl-C the hidden folder is removed and the target is untouched, and the marked
leftovers of a killed run are removed by the next run beside them. An existing
non-empty target is replaced whole only with ``force=True`` and only if it holds the
marker (renamed aside first, deleted after the swap).

This module offers :func:`write_take` and :func:`write_track`.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import secrets
import shutil
import signal
import zipfile
from contextlib import contextmanager, suppress
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np
import soundfile as sf

import synth_data
from synth_data import realism
from synth_data.bodies import default_body_spec
from synth_data.calibration import write_calibration
from synth_data.errors import InputError, WorldError
from synth_data.humanoid import Humanoid
from synth_data.lens import distort_rig
from synth_data.lighting import add_head
from synth_data.rig import make_rig
from synth_data.skeleton import Skeleton
from synth_data.videos import render_views, video_name

TAKE_SCHEMA = 1
WORLD_SCHEMA = 1
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


#: Marker file inside every folder the project writes (docs/outputs.md): ``force``
#: replaces only a folder that holds it.
MARKER = ".dancebench"
_HIDDEN = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)-[0-9a-f]{8}$")


def _dead(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def _remove_stale(parent):
    """Delete (or, for a swap killed halfway, put back) marked leftovers of dead runs."""
    for path in parent.iterdir():
        match = _HIDDEN.match(path.name)
        if match and _dead(int(match["pid"])) and (path / MARKER).is_file():
            target = parent / match["name"]
            if match["kind"] == "old" and not target.exists():
                with suppress(OSError):  # another run may have put it back
                    os.replace(path, target)
            else:
                shutil.rmtree(path, ignore_errors=True)


def _check_target(out, force):
    """Refuse a non-empty ``out`` without ``force``, and one the project did not make."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise InputError(f"{out} exists and is not a folder; choose another output folder")
    if not out.exists() or not [p for p in out.iterdir() if p.name != MARKER]:
        return
    if not force:
        raise InputError(f"{out} already exists and is not empty; pass --force (force=True) "
                         "to replace it whole")
    if not (out / MARKER).is_file():
        raise InputError(f"{out} was not made by dancebench (no {MARKER} file inside), so "
                         "force does not delete it; move it away yourself")


@contextmanager
def _atomic_dir(out, *, force):
    """Yield a fresh hidden folder beside ``out``; rename it to ``out`` on success."""
    out = Path(os.path.abspath(out))
    _check_target(out, force)
    parent, tag = out.parent, f"{os.getpid()}-{secrets.token_hex(4)}"
    partial, trash = parent / f".{out.name}.tmp-{tag}", parent / f".{out.name}.old-{tag}"
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(parent)
        partial.mkdir()
        (partial / MARKER).write_text('{"made_by": "synth_data"}\n')
    except OSError as err:
        shutil.rmtree(partial, ignore_errors=True)
        raise InputError(f"cannot write under {parent}: {err.strerror}; "
                         "is the output folder writable?") from None
    try:
        yield partial
        _check_target(out, force)
        old = signal.pthread_sigmask(signal.SIG_BLOCK, (signal.SIGINT, signal.SIGTERM))
        try:
            if out.exists():
                os.replace(out, trash)
            os.replace(partial, out)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        shutil.rmtree(trash, ignore_errors=True)
    except OSError as err:
        shutil.rmtree(partial, ignore_errors=True)
        if trash.exists() and not out.exists():
            os.replace(trash, out)
        raise WorldError(f"writing {out} failed ({err}); nothing was kept "
                              "(is the disk full?)") from err
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise


def _write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _float_rows(array, columns):
    array = np.asarray(array, dtype=float).reshape(-1, columns)
    return [[repr(float(x)) for x in row] for row in array]


def _save_npz(path, **arrays):
    """``np.savez`` with fixed zip timestamps, so equal arrays give equal bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, array in arrays.items():
            with archive.open(zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH), "w",
                              force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(array), allow_pickle=False)


def _write_audio(path, track):
    audio = np.asarray(track.audio, dtype=float)
    if audio.ndim != 1 or not np.all(np.isfinite(audio)):
        raise InputError(f"scenario {track.scenario!r}: audio of shape {audio.shape} must be "
                         "1-D finite samples (mono)")
    sf.write(path, np.clip(audio, -1.0, 1.0), int(track.sample_rate), subtype="PCM_16")


def _write_music_truth(truth, track):
    _write_csv(truth / "beats.csv", ["time_s", "bar_position"], _float_rows(track.beats, 2))
    _write_csv(truth / "tempo.csv", ["time_s", "bpm"], _float_rows(track.tempo, 2))
    _write_csv(truth / "genre.csv", ["start_s", "end_s", "genre"],
               [[repr(float(a)), repr(float(b)), g] for a, b, g in track.genres])


def _sha256(path):
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _finish(folder, meta_name, meta):
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name != MARKER)
    meta["files"] = {p.relative_to(folder).as_posix(): _sha256(p) for p in files}
    (folder / meta_name).write_text(json.dumps(meta, indent=2, default=str) + "\n")


def _meta(made, *, kind):
    """What a real recording's metadata has: schema, kind, sample rate and length."""
    return {"schema": TAKE_SCHEMA, "kind": kind, "sample_rate": int(made.sample_rate),
            "n_samples": int(np.asarray(made.audio).shape[0])}


def _write_world(truth, made, preset, seed, effects=None):
    """``truth/world.json``: how the world made this take or track (and its realism)."""
    card = dict(made.card or {})
    world = {"schema": WORLD_SCHEMA,
             "generator": {"package": "synth_data", "version": synth_data.__version__},
             "scenario": made.scenario,
             "card": card.get("card", made.config.get("card")) if card else None,
             "preset": asdict(preset), "seed": int(seed), "config": made.config,
             "world": card}
    if effects is not None:
        world["realism"] = effects
    (truth / "world.json").write_text(json.dumps(world, indent=2, default=str) + "\n")


def _check_videos(folder, rig, n_frames, *, lossless):
    """OpenCV's writer fails silently (a full disk, say): count what reached the files."""
    for name in rig.names:
        path = folder / video_name(name, lossless=lossless)
        capture = cv2.VideoCapture(str(path))
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else 0
        capture.release()
        if count != n_frames:
            raise WorldError(f"{path}: {count} frames written, expected {n_frames} "
                                  "(is the disk full?)")


def _rig_options(options, preset):
    """``make_rig`` arguments: the preset's rig, or the performance's studio at its size."""
    if options is None:
        return {"n_cameras": preset.n_cameras, "width": preset.width, "height": preset.height}
    return {"width": preset.width, "height": preset.height, **options}


def write_track(track, out, *, preset, seed, force=False):
    """Write a music track (``track.json``, ``audio.wav``, ``truth/``).

    Parameters
    ----------
    track : synth_data.performance.Track
    out : str or Path
    preset : Preset
    seed : int
    force : bool
        Replace an existing folder.

    Returns
    -------
    Path
    """
    with _atomic_dir(out, force=force) as folder:
        _write_audio(folder / "audio.wav", track)
        (folder / "truth").mkdir()
        _write_music_truth(folder / "truth", track)
        _write_world(folder / "truth", track, preset, seed)
        _finish(folder, "track.json", _meta(track, kind="track"))
    return Path(out)


def _checked_angles(performance, body, preset):
    """The performance's angles (T, n_dof), checked against the body and the preset."""
    angles = np.asarray(performance.angles, dtype=float)
    if angles.ndim != 2 or angles.shape[1] != body.n_dof or not np.all(np.isfinite(angles)):
        raise InputError(f"scenario {performance.scenario!r}: angles of shape {angles.shape} "
                         f"must be finite (T, {body.n_dof})")
    if float(performance.fps) != float(preset.fps) or performance.sample_rate != preset.sample_rate:
        raise InputError(f"scenario {performance.scenario!r}: fps {performance.fps} and sample "
                         f"rate {performance.sample_rate} differ from the preset's {preset.fps} "
                         f"and {preset.sample_rate}")
    return angles


def _filmed_scene(humanoid, body, angles, poses, effects, fps):
    """The geoms and poses the cameras film: the humanoid's, with a head and blur if asked.

    Returns
    -------
    geoms : list of dict
    poses : np.ndarray [shape=(T, G, 4, 4)]
    exposure : tuple of np.ndarray or None
        Sub-frame marker centres (T, S, M, 3) and geom poses (T, S, G, 4, 4) of motion
        blur (:func:`synth_data.videos.render_views`).
    """
    T, M = len(angles), len(body.markers)
    exposure = None
    if effects["shutter_s"] > 0:
        sub = realism.subframe_angles(angles, fps, effects["shutter_s"])
        _, sub_markers, sub_poses = humanoid.kinematics(sub.reshape(-1, body.n_dof))
        exposure = (sub_markers.reshape(T, -1, M, 3), sub_poses.reshape(T, -1, *poses.shape[1:]))
    geoms, names = humanoid.geoms(), humanoid.geom_names
    if effects["head"] > 0 and {"marker_head", "marker_neck"} <= set(names):
        head = {"head_marker": names.index("marker_head"),
                "neck_marker": names.index("marker_neck"),
                "marker_radius_m": float(body.spec.get("marker_radius_m", 0.035))}
        if exposure is not None:
            exposure = (exposure[0], add_head(geoms, exposure[1], **head)[1])
        geoms, poses = add_head(geoms, poses, **head)
    return geoms, poses, exposure


def write_take(performance, out, *, preset, seed, rng, force=False, workers=None,
               progress=True):
    """Render and write a complete take with its ground truth.

    Parameters
    ----------
    performance : synth_data.performance.Performance
        ``angles`` (T, n_dof) at ``preset.fps``, audio at ``preset.sample_rate``; its
        ``body_spec`` (None: the default body) sets the dancer and its ``rig_options``
        the studio: :func:`synth_data.rig.make_rig` arguments filmed at the preset's
        image size (the rig's own camera count, not the preset's), or None for the
        preset's ``n_cameras``, ``width`` and ``height``.
    out : str or Path
    preset : Preset
        Resolution, camera count, codec and degradations.
    seed : int
        Recorded in ``truth/world.json``.
    rng : np.random.Generator
        The studio's stream: marker dropout and per-camera noise seeds.
    force : bool
        Replace an existing take.
    workers : int, optional
        Render processes (see :func:`synth_data.videos.render_views`).
    progress : bool

    Returns
    -------
    Path
    """
    body = Skeleton(performance.body_spec or default_body_spec(),
                    source=f"scenario {performance.scenario!r} body spec")
    angles = _checked_angles(performance, body, preset)
    humanoid = Humanoid(body)
    joints, markers, poses = humanoid.kinematics(angles)
    rig = make_rig(**_rig_options(performance.rig_options, preset))
    T, M, C = len(angles), len(body.markers), len(rig)
    effects = realism.settings(preset, seed)
    distort_rig(rig, effects["lens_distortion"], realism.draws(seed, "lens"))
    geoms, poses, exposure = _filmed_scene(humanoid, body, angles, poses, effects, preset.fps)
    dropped = rng.random((C, T, M)) < preset.marker_dropout
    noise_seed = np.random.SeedSequence(int(rng.integers(2**63)))
    with _atomic_dir(out, force=force) as folder:
        (folder / "body.json").write_text(json.dumps(body.to_dict(), indent=2) + "\n")
        rig.dump(folder / "cameras.toml")
        (folder / "video").mkdir()
        visible = render_views(
            geoms, poses, markers, rig, folder / "video", fps=preset.fps,
            marker_geoms=[humanoid.geom_names.index(f"marker_{m.name}") for m in body.markers],
            radius_m=float(body.spec.get("marker_radius_m", 0.035)), lossless=preset.lossless,
            noise_sigma=preset.noise_sigma, dropped=dropped, seed=noise_seed, workers=workers,
            progress=progress, effects=effects, exposure=exposure)
        _check_videos(folder / "video", rig, T, lossless=preset.lossless)
        _write_audio(folder / "audio.wav", performance)
        _write_csv(folder / "segments.csv", ["figure", "genre", "start_frame", "end_frame"],
                   [[f, g, int(a), int(b)] for f, g, a, b in performance.segments])
        truth = folder / "truth"
        truth.mkdir()
        np.save(truth / "angles.npy", angles)
        np.save(truth / "joints3d.npy", joints)
        np.save(truth / "markers3d.npy", markers)
        _save_npz(truth / "markers2d.npz", uv=rig.project(markers), visible=visible,
                  dropped=dropped)
        _write_music_truth(truth, performance)
        _write_world(truth, performance, preset, seed, effects)
        (truth / "keyposes.json").write_text(json.dumps(performance.keyposes, indent=2) + "\n")
        if preset.calibration:
            write_calibration(folder, rig, np.random.default_rng(rng.integers(2**63)),
                              n_frames=preset.calibration_frames, fps=preset.fps,
                              lossless=preset.lossless, noise_sigma=preset.noise_sigma)
        meta = _meta(performance, kind="take")
        meta.update({"fps": float(preset.fps), "n_frames": T, "size": list(rig[0].size),
                     "cameras": rig.names,
                     "videos": {n: f"video/{video_name(n, lossless=preset.lossless)}"
                                for n in rig.names}})
        _finish(folder, "take.json", meta)
    return Path(out)
