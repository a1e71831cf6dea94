"""Figures of the benchmark report that set a stage's output beside the truth.

Stage-specific figures live with their stage (Figure 3 in :mod:`dancebench.audio`,
Figures 4 and 5 in :mod:`dancebench.motion`); this module draws the comparisons the
report adds: tracking error over time per body group, tempo curves true vs estimated,
and the genre timeline. Every function writes one PNG and returns its path.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 90


def _save(fig, out):
    out = Path(out)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def tracking_error(out, *, fps, group_error_deg, mpjpe_mm, title=""):
    """Angle error per group and MPJPE over time.

    Parameters
    ----------
    out : path-like
    fps : float
    group_error_deg : dict of str to np.ndarray [shape=(T,)]
        Mean absolute angle error per frame of each body group, degrees.
    mpjpe_mm : np.ndarray [shape=(T,)]
    title : str
    """
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 4.5), sharex=True)
    for group, err in group_error_deg.items():
        a.plot(np.arange(len(err)) / fps, err, lw=0.8, label=group)
    a.set_ylabel("angle error (deg)")
    a.legend(loc="upper right", fontsize=8)
    a.set_title(title)
    b.plot(np.arange(len(mpjpe_mm)) / fps, mpjpe_mm, lw=0.8, color="k")
    b.axhline(50, color="r", ls="--", lw=0.8)
    b.set_ylabel("MPJPE (mm)")
    b.set_xlabel("time (s)")
    return _save(fig, out)


def tempo_curves(out, *, truth, estimate, title=""):
    """True vs estimated tempo curve.

    Parameters
    ----------
    out : path-like
    truth, estimate : np.ndarray [shape=(K, 2)]
        Rows of ``(time_s, bpm)``.
    title : str
    """
    fig, ax = plt.subplots(figsize=(9, 3))
    ax.plot(truth[:, 0], truth[:, 1], "k-", lw=1.5, label="truth")
    if len(estimate):
        ax.plot(estimate[:, 0], estimate[:, 1], "C1.-", lw=0.8, ms=3, label="estimated")
    ax.fill_between(truth[:, 0], truth[:, 1] * 0.96, truth[:, 1] * 1.04, color="0.85",
                    label="±4 %")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tempo (BPM)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, out)


def genre_timeline(out, *, truth, windows, title=""):
    """True genre intervals above the classified windows.

    Parameters
    ----------
    out : path-like
    truth : list of (start_s, end_s, genre)
    windows : list of (start_s, end_s, genre)
    title : str
    """
    genres = sorted({g for *_, g in truth} | {g for *_, g in windows})
    colour = {g: f"C{i}" for i, g in enumerate(genres)}
    fig, ax = plt.subplots(figsize=(9, 1.8))
    for row, spans in ((1, truth), (0, windows)):
        for start, end, genre in spans:
            ax.barh(row, end - start, left=start, color=colour[genre], height=0.8)
    ax.set_yticks([0, 1], ["classified", "truth"])
    ax.set_xlabel("time (s)")
    ax.set_title(title)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colour[g]) for g in genres]
    ax.legend(handles, genres, fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return _save(fig, out)


def figure5(out, *, model, realisations, dof_names, dofs, title=""):
    """The paper's Figure 5: a figure's state-mean trajectory over its realisations.

    Parameters
    ----------
    out : path-like
    model : np.ndarray [shape=(T, n_dof)]
        State-mean trajectory of one repetition (radians).
    realisations : list of np.ndarray [shape=(T_i, n_dof)]
        Held-out repetitions (radians), drawn on the same normalised phase axis.
    dof_names : list of str
    dofs : list of int
        The DoF to draw, one panel each.
    title : str
    """
    fig, axes = plt.subplots(1, len(dofs), figsize=(3.2 * len(dofs), 2.8), squeeze=False)
    for ax, j in zip(axes[0], dofs, strict=True):
        for r in realisations:
            ax.plot(np.linspace(0, 1, len(r)), np.degrees(r[:, j]), color="0.6", lw=0.8)
        ax.plot(np.linspace(0, 1, len(model)), np.degrees(model[:, j]), "C3", lw=2,
                label="state means")
        ax.set_title(dof_names[j], fontsize=9)
        ax.set_xlabel("figure phase")
    axes[0, 0].set_ylabel("angle (deg)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return _save(fig, out)


def stills(out, frames, *, labels):
    """Frames of the stick-figure animation side by side.

    Parameters
    ----------
    out : path-like
    frames : list of np.ndarray [shape=(H, W, 3), dtype=uint8]
    labels : list of str

    With no frames (a dance too short to start a figure) the image says so.
    """
    if not frames:
        fig, ax = plt.subplots(figsize=(2.6, 2.4))
        ax.text(0.5, 0.5, "no figure danced", ha="center", va="center")
        ax.axis("off")
        return _save(fig, out)
    fig, axes = plt.subplots(1, len(frames), figsize=(2.6 * len(frames), 2.4), squeeze=False)
    for ax, frame, label in zip(axes[0], frames, labels, strict=True):
        ax.imshow(frame)
        ax.set_title(label, fontsize=8)
        ax.axis("off")
    return _save(fig, out)
