"""The parts of the annealed particle filter that need no tracker state.

- :func:`body_partitions` -- the root and limb partitions of partitioned sampling
  (MacCormick & Isard, "Partitioned sampling, articulated objects, and
  interface-quality hand tracking", ECCV 2000);
- :func:`_anneal_weights` -- the weights of one annealing layer, with the exponent set
  by bisection so the survival rate is the requested one (Deutscher & Reid,
  "Articulated body motion capture by stochastic search", IJCV 61(2), 2005);
- :func:`_systematic` -- systematic resampling (Kitagawa 1996).

Used by :mod:`dancebench.capture.apf`, whose docstring describes the method.
"""

from __future__ import annotations

import numba
import numpy as np


def body_partitions(body):
    """The root partition and the limb partitions of a body.

    Returns
    -------
    root : tuple of (np.ndarray, np.ndarray)
        DoF indices of the root joint and the markers that depend on them alone.
    limbs : list of tuple of (np.ndarray, np.ndarray)
        For each subtree hanging from the root by a joint with DoF: its DoF indices
        and the markers it moves.
    """
    n = body.n_joints
    children = [[c for c in range(n) if body.parents[c] == j] for j in range(n)]

    def subtree(j):
        out = [j]
        for c in children[j]:
            out += subtree(c)
        return out

    def ndof(j):
        sl = body.dof_slices[j]
        return sl.stop - sl.start

    # joints whose own DoF are the first below the root on their branch
    heads, stack = [], list(children[0])
    while stack:
        j = stack.pop()
        if ndof(j):
            heads.append(j)
        else:
            stack += children[j]
    heads.sort()
    owner = np.full(n, -1)                      # limb of each joint, -1 = moves with root
    for k, h in enumerate(heads):
        owner[subtree(h)] = k
    moving = np.array([np.any(np.asarray(m.offset) != 0) for m in body.markers])
    limbs = []
    for k, h in enumerate(heads):
        dofs = np.concatenate([np.arange(body.dof_slices[j].start, body.dof_slices[j].stop)
                               for j in subtree(h)]).astype(int)
        mk = [i for i, j in enumerate(body.marker_joints)
              if owner[j] == k and (j != h or moving[i])]
        limbs.append((dofs, np.array(mk, dtype=int)))
    limb_markers = np.concatenate([mk for _, mk in limbs]) if limbs else np.array([], int)
    root_markers = np.setdiff1d(np.arange(len(body.markers)), limb_markers)
    sl = body.dof_slices[0]
    return (np.arange(sl.start, sl.stop), root_markers), limbs


def _systematic(weights, rng):
    """Systematic resampling per column: weights (N, P) -> indices (N, P)."""
    N, P = weights.shape
    cdf = np.cumsum(weights, axis=0)
    cdf /= cdf[-1]
    u = (rng.random(P) + np.arange(N)[:, None]) / N
    idx = np.empty((N, P), dtype=int)
    for p in range(P):
        idx[:, p] = np.searchsorted(cdf[:, p], u[:, p])
    return np.minimum(idx, N - 1)


@numba.njit(cache=True)
def _anneal_weights(log_l, survival, n_iter=24):
    """Weights ``exp(beta (log_l - max))`` with beta set so the survival rate is ``survival``.

    Bisection on ``log beta`` in [-8, 8] per column, after scaling each column so that
    its median particle sits at -1 (the bracket is then scale-free).

    Parameters
    ----------
    log_l : np.ndarray [shape=(N, P)]
    survival : float

    Returns
    -------
    weights : np.ndarray [shape=(N, P)]
        Normalised per column.
    """
    N, P = log_l.shape
    out = np.empty((N, P))
    d = np.empty(N)
    for p in range(P):
        top = np.max(log_l[:, p])
        for i in range(N):
            d[i] = log_l[i, p] - top
        spread = max(-np.median(d), 1e-12)
        for i in range(N):
            d[i] = d[i] / spread
        lo, hi = -8.0, 8.0
        for _ in range(n_iter):  # sums in one pass, no temporary arrays
            mid = 0.5 * (lo + hi)
            beta = np.exp(mid)
            s1, s2 = 0.0, 0.0
            for i in range(N):
                w = np.exp(beta * d[i])
                s1 += w
                s2 += w * w
            if s1**2 / (N * s2) < survival:
                hi = mid
            else:
                lo = mid
        beta = np.exp(0.5 * (lo + hi))
        s1 = 0.0
        for i in range(N):
            out[i, p] = np.exp(beta * d[i])
            s1 += out[i, p]
        for i in range(N):
            out[i, p] = out[i, p] / s1
    return out
