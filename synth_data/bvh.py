"""BVH motion capture: import and resampling.

**Format.** Biovision Hierarchy: a ``HIERARCHY`` of ``ROOT``/``JOINT`` blocks with an
``OFFSET`` (parent frame, file units) and ``CHANNELS`` (``Xposition`` ... ``Zrotation``,
angles in degrees), ``End Site`` leaves, then ``MOTION`` with ``Frames: F``,
``Frame Time: dt`` and F lines of channel values. A joint's local rotation is the
product of its rotation channels in file order (``Zrotation Xrotation Yrotation`` gives
``Rz @ Rx @ Ry``, scipy's intrinsic ``"ZXY"``); its local translation is its offset, each
axis with a position channel replaced by that channel (as Blender's importer reads them:
files that give every joint position channels, like the Bandai-Namco dataset, repeat the
offset there; a root with a zero offset, the common case, reads the same either way). In
the *zero pose* (all channels zero, :meth:`BvhClip.rest_positions`) every joint frame is
aligned with the world and the figure is the offsets alone. Truncated files, frame lines
whose value count differs from the declared channels, malformed or non-finite numbers,
zero frames and a frame time that is not positive raise
:class:`~synth_data.errors.InputError` naming the file and line.

**Resampling** (:func:`resample`): rotations by spherical linear interpolation per joint,
positions linearly, onto ``t = k / fps`` within the clip.

Retargeting onto the body is :mod:`synth_data.retarget`.

This module offers :class:`BvhClip`, :func:`load_bvh`, :func:`parse_bvh` and
:func:`resample`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from synth_data.errors import InputError

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file.

    Attributes
    ----------
    source : str
        File name, for messages.
    joints : list of str
        Joint names in file order (End Sites excluded).
    parents : np.ndarray [shape=(J,)]
        Parent index of every joint, -1 for the root.
    offsets : np.ndarray [shape=(J, 3)]
        Offsets in the parent frame (file units).
    channels : list of tuple of str
        Channel names of every joint, in file order.
    motion : np.ndarray [shape=(F, C)]
        Channel values per frame (degrees for rotations).
    fps : float
        Frames per second.
    """

    source: str
    joints: list
    parents: np.ndarray
    offsets: np.ndarray
    channels: list
    motion: np.ndarray
    fps: float

    @property
    def n_frames(self):
        """Number of frames F."""
        return int(self.motion.shape[0])

    def _columns(self):
        start, cols = 0, []
        for ch in self.channels:
            cols.append(np.arange(start, start + len(ch)))
            start += len(ch)
        return cols

    def local_transforms(self):
        """Local rotations ``(F, J, 3, 3)`` and translations ``(F, J, 3)`` of every joint."""
        F, J = self.n_frames, len(self.joints)
        rot = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
        trans = np.broadcast_to(self.offsets, (F, J, 3)).copy()
        for j, (names, cols) in enumerate(zip(self.channels, self._columns(), strict=True)):
            r = [(n[0], c) for n, c in zip(names, cols, strict=True) if n.endswith("rotation")]
            if r:
                order = "".join(a for a, _ in r)
                rot[:, j] = Rotation.from_euler(order, self.motion[:, [c for _, c in r]],
                                                degrees=True).as_matrix()
            for n, c in zip(names, cols, strict=True):
                if n.endswith("position"):
                    trans[:, j, "XYZ".index(n[0])] = self.motion[:, c]
        return rot, trans

    def rest_positions(self):
        """Joint positions ``(J, 3)`` of the zero pose: the offsets summed down the tree."""
        pos = np.zeros((len(self.joints), 3))
        for j, p in enumerate(self.parents):
            pos[j] = self.offsets[j] + (pos[p] if p >= 0 else 0.0)
        return pos

    def world(self):
        """World positions ``(F, J, 3)`` (file units and axes) and rotations ``(F, J, 3, 3)``."""
        local, trans = self.local_transforms()
        pos, rot = np.empty_like(trans), np.empty_like(local)
        for j, p in enumerate(self.parents):
            if p < 0:
                pos[:, j], rot[:, j] = trans[:, j], local[:, j]
            else:
                pos[:, j] = pos[:, p] + np.einsum("fij,fj->fi", rot[:, p], trans[:, j])
                rot[:, j] = rot[:, p] @ local[:, j]
        return pos, rot

    def index(self, name):
        """Index of a joint; a clear error if the file lacks it."""
        try:
            return self.joints.index(name)
        except ValueError:
            raise InputError(f"{self.source}: no joint {name!r}; joints in the file: "
                             f"{', '.join(self.joints)}") from None


def parse_bvh(text, *, source="<bvh>"):
    """Parse BVH text.

    Parameters
    ----------
    text : str
        The file contents.
    source : str
        Name used in error messages.

    Returns
    -------
    BvhClip

    Raises
    ------
    InputError
        Truncated hierarchy or motion, channel count mismatch, malformed or non-finite
        values, zero frames, a frame time that is not positive.
    """
    lines = text.splitlines()
    tokens = _Tokens([(i + 1, tok) for i, line in enumerate(lines) for tok in line.split()],
                     source)
    joints, parents, offsets, channels = _parse_hierarchy(tokens)
    motion, dt = _parse_motion(tokens, lines, joints, channels)
    return BvhClip(source=str(source), joints=joints, parents=np.array(parents, dtype=int),
                   offsets=np.array(offsets, dtype=float), channels=channels, motion=motion,
                   fps=1.0 / dt)


class _Tokens:
    """The whitespace-separated tokens of a BVH text with their line numbers, read in turn."""

    def __init__(self, tokens, source):
        self.tokens, self.source, self.pos = tokens, source, 0

    def fail(self, what, line=None):
        """Raise :class:`InputError` naming the source, ``what`` and the line."""
        where = f" (line {line})" if line else ""
        raise InputError(f"{self.source}: {what}{where}")

    def take(self):
        """The next ``(line, token)``."""
        if self.pos >= len(self.tokens):
            self.fail("file is truncated inside the HIERARCHY (is the download complete?)")
        self.pos += 1
        return self.tokens[self.pos - 1]

    def number(self, line_tok):
        """The token as a finite float."""
        line, tok = line_tok
        try:
            value = float(tok)
        except ValueError:
            self.fail(f"expected a number, got {tok!r}", line)
        if not np.isfinite(value):
            self.fail(f"expected a finite number, got {tok!r}", line)
        return value


def _parse_hierarchy(tokens):
    """Joints, parent indices, offsets and channel names of the HIERARCHY, up to MOTION."""
    fail, take, number = tokens.fail, tokens.take, tokens.number
    if not tokens.tokens or tokens.tokens[0][1] != "HIERARCHY":
        fail("not a BVH file: it does not start with HIERARCHY")
    take()
    joints, parents, offsets, channels, stack = [], [], [], [], []
    while True:
        line, tok = take()
        if tok in ("ROOT", "JOINT"):
            if (tok == "ROOT") != (not stack and not joints):
                fail(f"unexpected {tok}", line)
            name = take()[1]
            if take()[1] != "{":
                fail(f"expected '{{' after joint {name!r}", line)
            joints.append(name)
            parents.append(stack[-1] if stack else -1)
            stack.append(len(joints) - 1)
            if take()[1] != "OFFSET":
                fail(f"expected OFFSET in joint {name!r}", line)
            offsets.append([number(take()) for _ in range(3)])
            if take()[1] != "CHANNELS":
                fail(f"expected CHANNELS in joint {name!r}", line)
            n = int(number(take()))
            names = tuple(take()[1] for _ in range(n))
            bad = [c for c in names if c not in _CHANNELS]
            if bad:
                fail(f"joint {name!r}: unknown channel {bad[0]!r}; expected {_CHANNELS}", line)
            channels.append(names)
        elif tok == "End":
            take()  # "Site"
            if take()[1] != "{" or take()[1] != "OFFSET":
                fail("malformed End Site", line)
            [number(take()) for _ in range(3)]
            if take()[1] != "}":
                fail("expected '}' closing End Site", line)
        elif tok == "}":
            if not stack:
                fail("unbalanced '}'", line)
            stack.pop()
        elif tok == "MOTION":
            if stack:
                fail("MOTION before the HIERARCHY is closed", line)
            break
        else:
            fail(f"unexpected token {tok!r} in the HIERARCHY", line)
    if not joints:
        fail("no joints in the HIERARCHY")
    return joints, parents, offsets, channels


def _parse_motion(tokens, lines, joints, channels):
    """The MOTION header and frame lines: motion (F, channels) and the frame time dt."""
    fail, number = tokens.fail, tokens.number
    header = [tokens.take() for _ in range(5)]
    words = [t for _, t in header]
    if words[0] != "Frames:" or words[2:4] != ["Frame", "Time:"]:
        fail("expected 'Frames: F' and 'Frame Time: dt' after MOTION", header[0][0])
    n_frames, dt = int(number(header[1])), number(header[4])
    if n_frames < 1:
        fail(f"Frames {n_frames}: the clip has no motion; expected at least 1 frame",
             header[0][0])
    if not (np.isfinite(dt) and dt > 0):
        fail(f"Frame Time {dt}: expected the seconds per frame, > 0 (0.008333 for 120 fps)",
             header[4][0])
    n_channels = sum(len(c) for c in channels)
    first = header[4][0]  # line number (1-based) of "Frame Time"
    rows = [ln for ln in lines[first:] if ln.strip()]
    if len(rows) < n_frames:
        fail(f"file is truncated: the header declares {n_frames} frames but only "
             f"{len(rows)} frame lines follow (is the download complete?)")
    motion = np.empty((n_frames, n_channels))
    for k, row in enumerate(rows[:n_frames]):
        values = row.split()
        if len(values) != n_channels:
            fail(f"channel count mismatch: frame {k} has {len(values)} values but the "
                 f"HIERARCHY declares {n_channels} channels", first + 1 + k)
        try:
            motion[k] = [float(v) for v in values]
        except ValueError:
            fail(f"frame {k} holds a value that is not a number", first + 1 + k)
        if not np.all(np.isfinite(motion[k])):
            c = int(np.flatnonzero(~np.isfinite(motion[k]))[0])
            joint, chan = [(j, ch) for j, chs in zip(joints, channels, strict=True)
                           for ch in chs][c]
            fail(f"frame {k} holds a non-finite value ({values[c]}) in {joint} {chan}; "
                 "expected finite numbers", first + 1 + k)
    return motion, dt


def load_bvh(path):
    """Read and parse a BVH file (see :func:`parse_bvh`)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: BVH file not found") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text BVH file") from None
    return parse_bvh(text, source=str(path))


def resample(clip, fps):
    """The clip resampled to ``fps`` frames per second.

    Parameters
    ----------
    clip : BvhClip
    fps : float
        Target frame rate (Hz), > 0.

    Returns
    -------
    BvhClip
        Frames at ``t = k / fps`` for ``t`` within the clip's duration; rotation channels
        by slerp (re-expressed in each joint's channel order), positions linearly.
    """
    if not fps > 0:
        raise InputError(f"resampling fps must be > 0, got {fps}")
    src = np.arange(clip.n_frames) / clip.fps
    # BVH frame times are rounded (0.008333 s): allow a thousandth of a frame of slack
    dst = np.minimum(np.arange(int(np.floor(src[-1] * fps + 1e-3)) + 1) / fps, src[-1])
    motion = np.empty((len(dst), clip.motion.shape[1]))
    for names, cols in zip(clip.channels, clip._columns(), strict=True):
        rot = [(n[0], c) for n, c in zip(names, cols, strict=True) if n.endswith("rotation")]
        for n, c in zip(names, cols, strict=True):
            if n.endswith("position"):
                motion[:, c] = np.interp(dst, src, clip.motion[:, c])
        if rot:
            order = "".join(a for a, _ in rot)
            idx = [c for _, c in rot]
            if clip.n_frames == 1:
                motion[:, idx] = clip.motion[:, idx]
                continue
            r = Rotation.from_euler(order, clip.motion[:, idx], degrees=True)
            motion[:, idx] = Slerp(src, r)(dst).as_euler(order, degrees=True)
    return replace(clip, motion=motion, fps=float(fps))
