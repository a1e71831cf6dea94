"""Beat alignment of a dance: kinematic beats against music beats (Beat Align Scores).

- :func:`beat_align_score` -- ``mean_e exp(-min_t (e - t)^2 / (2 sigma^2))`` over events
  ``e``, ``sigma = 50 ms``. FACT (Li et al., ICCV 2021) averages over motion beats
  (motion-to-music); Bailando (Siyao et al., CVPR 2022) over music beats
  (music-to-motion). :func:`beat_align` reports both and their harmonic mean. No
  events gives NaN; no targets gives 0. The kinematic beats are those of
  :func:`dancebench.motion.kinematics.motion_beats`, shared with the synthesis, which
  aligns them to the detected beats.
- :func:`beat_align_aist` -- the field's standard Beat Align Score, computed by the
  metric's own code from joint positions (:func:`kinematic_beats_aist`), so that the
  synthesis, which time-warps its motion by the system's own kinematic beats, is not
  graded only by the function it optimises. Definition, references and the conversion
  from frames to seconds in :func:`beat_align_aist`.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import argrelextrema

from dancebench.errors import InputError

#: Width of the Beat Align Score kernel (s).
SIGMA_S = 0.05
#: The reference code's frame rate (AIST++ motion as Bailando scores it, frames/s).
AIST_FPS = 60.0
#: Bailando's kernel width, 3 frames at :data:`AIST_FPS` (s).
AIST_SIGMA_S = 3 / AIST_FPS
#: Bailando's Gaussian smoothing of the joint speed, 5 frames at :data:`AIST_FPS` (s).
AIST_SMOOTH_S = 5 / AIST_FPS


def check_times(x, name):
    """Event times as a sorted float array; NaN or infinity is refused, naming ``name``.

    Examples
    --------
    >>> check_times([2.0, 1.0], "beats")
    array([1., 2.])
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    if not np.all(np.isfinite(x)):
        raise InputError(f"{name} contains NaN or infinite times")
    return np.sort(x)


def beat_align_score(events, targets, *, sigma_s=SIGMA_S):
    """Mean Gaussian closeness of each event to its nearest target (module docstring).

    Examples
    --------
    An event on a target scores 1, one sigma (50 ms) away ``exp(-1/2)``:

    >>> round(beat_align_score([1.0, 2.05], [1.0, 2.0]), 4)
    0.8033
    """
    e, t = check_times(events, "events"), check_times(targets, "targets")
    if len(e) == 0:
        return float("nan")
    if len(t) == 0:
        return 0.0
    d = np.min(np.abs(e[:, None] - t[None, :]), axis=1)
    return float(np.mean(np.exp(-(d ** 2) / (2 * sigma_s ** 2))))


def beat_align(music_beats, kinematic_beats, *, sigma_s=SIGMA_S):
    """Beat Align Score both ways and their harmonic mean.

    Returns
    -------
    scores : OrderedDict
        ``motion_to_music`` (FACT), ``music_to_motion`` (Bailando), ``harmonic_mean``.

    Examples
    --------
    >>> scores = beat_align([1.0, 2.0], [1.0, 2.05])
    >>> {name: round(value, 4) for name, value in scores.items()}
    {'motion_to_music': 0.8033, 'music_to_motion': 0.8033, 'harmonic_mean': 0.8033}
    """
    m2m = beat_align_score(kinematic_beats, music_beats, sigma_s=sigma_s)
    b2m = beat_align_score(music_beats, kinematic_beats, sigma_s=sigma_s)
    hm = float("nan") if np.isnan(m2m) or np.isnan(b2m) else (
        0.0 if m2m + b2m == 0 else 2 * m2m * b2m / (m2m + b2m))
    return OrderedDict(motion_to_music=m2m, music_to_motion=b2m, harmonic_mean=hm)


def kinematic_beats_aist(positions, *, fps, smooth_s=AIST_SMOOTH_S):
    """Kinematic beats as the AIST++ / Bailando metric code finds them, in seconds.

    The mean over joints of the joint speed (Euclidean norm of the frame-to-frame
    displacement, times ``fps``), smoothed by a Gaussian of standard deviation
    ``smooth_s`` seconds (``smooth_s * fps`` samples, ``scipy.ndimage`` with its default
    ``reflect`` boundary, as the reference calls it), and its strict local minima
    (``scipy.signal.argrelextrema(..., np.less)``, order 1). The displacement between
    frames ``k`` and ``k + 1`` is dated at its midpoint ``(k + 1/2) / fps``.

    Parameters
    ----------
    positions : np.ndarray [shape=(T, J, 3)]
        Joint positions, metres, frame ``k`` at ``t = k / fps``.
    fps : float
    smooth_s : float
        Standard deviation of the smoothing (s), >= 0.

    Returns
    -------
    times : np.ndarray [shape=(K,)]
        Empty for fewer than 4 frames (no interior speed sample) and for motion whose
        speed has no strict minimum (constant speed, or a plateau such as a long hold).
        As in the reference, a minimum spread over two equal samples (a stop exactly
        on a frame of a symmetric move) is not strict and is not found.

    Examples
    --------
    A point swinging along x stops at 0, 1 and 2 s (just after each, here); only the
    stop inside the clip is a minimum of its speed:

    >>> import numpy as np
    >>> t = np.arange(121) / 60
    >>> positions = np.zeros((121, 1, 3))
    >>> positions[:, 0, 0] = np.cos(np.pi * (t - 0.005))
    >>> kinematic_beats_aist(positions, fps=60.0).round(4)
    array([1.0083])
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 3 or len(p) == 0:
        raise InputError(f"joint positions of shape {p.shape}, expected (T, J, 3) with T >= 1")
    if not np.all(np.isfinite(p)):
        raise InputError(f"joint positions hold non-finite values (first at frame "
                         f"{int(np.argwhere(~np.isfinite(p))[0, 0])})")
    if not fps > 0 or not smooth_s >= 0:
        raise InputError(f"fps={fps} must be positive and smooth_s={smooth_s} non-negative")
    speed = np.linalg.norm(np.diff(p, axis=0), axis=-1).mean(axis=-1) * fps
    if len(speed) < 3:
        return np.zeros(0)
    if smooth_s > 0:
        speed = gaussian_filter1d(speed, smooth_s * fps, mode="reflect")
    return (argrelextrema(speed, np.less)[0] + 0.5) / fps


def beat_align_aist(music_beats, positions, *, fps, sigma_s=AIST_SIGMA_S,
                    smooth_s=AIST_SMOOTH_S):
    """Beat Align Score by the standard definition of the AIST++ / Bailando metric code.

    ``BAS = (1 / |B|) sum_{b in B} exp(-min_k (b - k)^2 / (2 sigma^2))`` over the music
    beats ``B`` that fall within the motion, ``k`` running over the kinematic beats of
    :func:`kinematic_beats_aist`: how close the dance comes to a kinematic beat at each
    music beat (Siyao et al. 2022, after Li et al. 2021).

    The reference code (Bailando's ``utils/beat_align_score.py``, ``calc_db`` and
    ``BA``) works in frames of AIST++ motion at 60 frames/s: the mean joint speed
    smoothed by a Gaussian of 5 frames, its local minima, and a kernel of
    ``sigma^2 = 9`` frames^2 against music beats given as frame indices of the same
    60 frames/s grid. Here both are converted to seconds at that rate,
    ``smooth_s = 5 / 60 s`` and ``sigma_s = 3 / 60 s = 50 ms``, so the score means the
    same at any frame rate and the Gaussian is resampled to ``smooth_s * fps`` samples.
    Music beats are true times in seconds rather than frame indices. The reference dates
    the displacement between frames ``k`` and ``k + 1`` at frame ``k`` (AIST++'s FACT
    code at ``k + 1``); here it is dated at the midpoint, between the two. The reference
    truncates the music beats to the motion's length; beats outside
    ``[0, (T - 1) / fps]`` are likewise not scored. FACT (Li et al. 2021) averages the
    same kernel over the kinematic beats instead; that direction is
    ``beat_align_motion_to_music`` of :func:`beat_align`.

    Parameters
    ----------
    music_beats : np.ndarray [shape=(B,)]
        True beat times (s).
    positions : np.ndarray [shape=(T, J, 3)]
        Joint positions of the dance (m).
    fps : float
        Frame rate of ``positions``.
    sigma_s, smooth_s : float
        Kernel width and speed smoothing (s).

    Returns
    -------
    score : float
        In ``[0, 1]``; NaN when no music beat falls within the motion; 0 when the motion
        has no kinematic beat (constant speed: nothing to align).

    References
    ----------
    .. [1] R. Li, S. Yang, D. A. Ross and A. Kanazawa, "AI Choreographer: Music
       Conditioned 3D Dance Generation with AIST++", ICCV 2021.
    .. [2] L. Siyao, W. Yu, T. Gu, C. Lin, Q. Wang, C. Qian, C. C. Loy and Z. Liu,
       "Bailando: 3D Dance Generation by Actor-Critic GPT with Choreographic Memory",
       CVPR 2022.

    Examples
    --------
    The swing of :func:`kinematic_beats_aist`, with one music beat at 1 s:

    >>> import numpy as np
    >>> t = np.arange(121) / 60
    >>> positions = np.zeros((121, 1, 3))
    >>> positions[:, 0, 0] = np.cos(np.pi * (t - 0.005))
    >>> round(beat_align_aist([1.0], positions, fps=60.0), 3)
    0.986
    """
    if not sigma_s > 0:
        raise InputError(f"sigma_s={sigma_s} must be positive")
    kinematic = kinematic_beats_aist(positions, fps=fps, smooth_s=smooth_s)
    beats = check_times(music_beats, "music beats")
    beats = beats[(beats >= 0) & (beats <= (len(positions) - 1) / fps)]
    return beat_align_score(beats, kinematic, sigma_s=sigma_s)
