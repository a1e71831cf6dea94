"""The annealed particle filter (Deutscher & Reid, IJCV 2005), partitioned by body part.

Each frame the pose is searched by ``n_layers`` annealing layers of ``n_particles``
particles, the way Ofli et al. (2008) track their 22 DoF:

1. **Prediction.** ``x_pred = x_{t-1} + velocity * (x_{t-1} - x_{t-2})`` (constant
   velocity, ``velocity = 0`` for a pure drift model), projected into the joint limits.
2. **Layers** ``m = 0 .. M-1``. Particles start as ``x_pred`` plus Gaussian diffusion of
   standard deviation ``sigma`` (per DoF: translation, torso, upper- and lower-body
   rotations). In layer ``m`` the weights are ``w_i = p(z | x_i)^beta_m`` (normalised), where
   ``beta_m`` is found by bisection on ``log beta`` so that the survival rate
   ``alpha(beta) = (sum w)^2 / (N sum w^2)`` equals ``survival`` (0.5 by default; the
   likelihood is :mod:`dancebench.capture.likelihood`). Particles are resampled
   (systematic resampling) and diffused with covariance ``alpha^(m+1) sigma^2``: the
   covariance shrinks by the survival rate per layer. With ``adaptive = true``
   (default) the per-DoF standard deviation is moreover capped by the weighted spread of
   the particle set (Deutscher & Reid's diffusion proportional to the particle
   covariance), floored at ``MIN_SPREAD * sigma``: a wide ``sigma`` then catches fast
   motion while a peaked likelihood still ends precise. Samples outside the joint
   limits are projected back onto them (box projection).
3. **Estimate** after the last layer's weighting: the weighted mean (``estimate =
   "mean"``) or the heaviest particle (``"map"``).

**The root rotation has no seam.** Its particles are exponential-map increments
``delta`` in the frame of the predicted rotation ``R_pred`` (the particle's rotation is
``R_pred exp(delta)``), so diffusion, spread and weighted mean act on small vectors and a
heading crossing pi is no different from one crossing zero; the estimate is mapped back
and re-normalised to an angle of at most pi (Grassia, "Practical parameterization of
rotations using the exponential map", J. Graphics Tools 3(3), 1998). The root rotation
is never clipped, the prediction extrapolates it on the rotation group
(:meth:`AnnealedParticleFilter.predict`), and the limbs' exponential maps are
re-normalised by :meth:`dancebench.body.Body.clip`.

**Partitioned sampling** (``partitioned = true``, after MacCormick & Isard 2000 and
Deutscher & Reid's hierarchical search): the likelihood factorises over body parts once
the root is known, since a limb's markers depend only on the root and that limb. So the
root's DoF are annealed first, scored by the markers that depend on the root alone
(head, neck, pelvis, shoulders, hips); then all limbs are annealed *together* from the
root estimate, each limb with its own weights, beta, resampling and markers (a limb =
the subtree of a joint with DoF hanging from the root). The root costs one annealing
run, the four limbs a second one, and every particle evaluation scores only the
markers its part moves. ``partitioned = false`` anneals all DoF jointly, as in the
original APF.

**Data association** (``associate = true``): before annealing, the blobs of each colour
shared by two markers (left/right) are assigned to the sides in every camera by the
prediction (:func:`dancebench.capture.likelihood.associate`); without it a limb whose
own marker is not seen can claim the other side's, and legs then cross and stay crossed.

**Detector proposal** (``proposal = true``), after Isard & Blake's ICondensation
("ICONDENSATION: unifying low-level and high-level tracking in a stochastic
framework", ECCV 1998), which draws particles from a bottom-up detector beside the
motion model: every frame's markers are triangulated as for the initialisation (those
seen by :data:`PROPOSAL_VIEWS` cameras kept), and when their median distance from the
prediction's markers (left and right assigned by the prediction) exceeds ``lost_m`` (a
spin faster than the motion model, a lost track), the IK fit to them (warm from the
prediction and from every heading, the better kept) becomes the annealing's starting
point if its likelihood (shared colours associated by it) is higher than the
prediction's. A prediction that agrees with the triangulated markers is annealed as
before; the median ignores a few ghost points, and so also a single lost limb.

**Initialisation** without ground truth: the first frame with at least ``min_points``
triangulated markers gives the starting pose by robust triangulation and multi-start
inverse kinematics (:mod:`dancebench.capture.triangulate`); frames before it are held at
the rest pose and flagged.

A frame in which no camera sees any marker keeps the predicted pose (its velocity then
drops to zero) and is flagged ``held``. Conventions: metres, radians, DoF order of
``body.json``; randomness only through ``rng``.

This module offers :class:`APFSettings` and :class:`AnnealedParticleFilter` (``reset``,
``step``, ``track``); the partitions, the annealing weights and the resampling are
:mod:`dancebench.capture.annealing`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.capture.annealing import _anneal_weights, _systematic, body_partitions
from dancebench.capture.ik import PoseFitter
from dancebench.capture.likelihood import FrameLikelihood, LikelihoodSettings
from dancebench.capture.triangulate import (
    TriangulateSettings,
    inlier_thresholds,
    track_frames,
    triangulate_frame,
    triangulate_frames,
)
from dancebench.errors import InputError
from dancebench.rotations import compose_expmap, relative_expmap

ESTIMATES = ("mean", "map")
#: Floor of the adaptive diffusion, as a fraction of the base sigma.
MIN_SPREAD = 0.01
#: Cameras a triangulated marker needs to count for the detector proposal: a two-view
#: point has no third view to reject a ghost crossing of the rays.
PROPOSAL_VIEWS = 3


@dataclass(frozen=True)
class APFSettings:
    """Settings of the annealed particle filter (see the module docstring)."""

    n_particles: int = 300
    n_layers: int = 8
    survival: float = 0.5
    velocity: float = 0.8
    estimate: str = "mean"
    partitioned: bool = True
    associate: bool = True
    adaptive: bool = True
    sigma_translation_m: float = 0.02
    sigma_torso_rad: float = 0.05
    sigma_upper_rad: float = 0.1
    sigma_lower_rad: float = 0.06
    proposal: bool = True
    lost_m: float = 0.04

    def __post_init__(self):
        if self.estimate not in ESTIMATES:
            raise InputError(f"estimate {self.estimate!r} not one of {ESTIMATES}")
        if not 0.0 < self.survival < 1.0:
            raise InputError(f"survival rate {self.survival} must lie in (0, 1)")
        if self.n_particles < 2 or self.n_layers < 1:
            raise InputError(f"need n_particles >= 2 and n_layers >= 1, got "
                             f"{self.n_particles} and {self.n_layers}")

    def sigmas(self, body):
        """Base diffusion standard deviation of every DoF, shape (n_dof,)."""
        by_group = {"torso": self.sigma_torso_rad, "upper": self.sigma_upper_rad,
                    "lower": self.sigma_lower_rad}
        return np.array([self.sigma_translation_m if d.role == "translation"
                         else by_group[d.group] for d in body.dofs])


class AnnealedParticleFilter:
    """Track a body pose over frames of marker detections (see the module docstring).

    Parameters
    ----------
    body : dancebench.body.Body
    cameras : dancebench.capture.cameras.CameraGroup
        In the order of the detections' cameras.
    candidates : np.ndarray [shape=(M, K), dtype=int]
        :meth:`MarkerDetections.candidates`.
    settings : APFSettings, optional
    likelihood : LikelihoodSettings, optional
    init : TriangulateSettings, optional
        Settings of the triangulation + IK that initialises the first frame.
    rng : None, int or np.random.Generator
    """

    def __init__(self, body, cameras, candidates, settings=None, likelihood=None, *,
                 init=None, rng=None):
        self.body = body
        self.cameras = cameras
        self.candidates = np.asarray(candidates, dtype=int)
        self.settings = settings or APFSettings()
        self.likelihood = likelihood or LikelihoodSettings()
        self.init = init or TriangulateSettings()
        self.rng = np.random.default_rng(rng)
        self.sigma = self.settings.sigmas(body)
        self.fundamental = cameras.fundamental_matrices()
        self.projection = cameras.projection_matrices
        self.init_inlier_px = inlier_thresholds(cameras, body, self.init)
        self.colour = self.candidates[:, 0]  # a colour's slots share their first candidate
        self.fitter = PoseFitter(body, self.colour, prior_weight=self.init.prior_weight)
        self.proposals = 0  # frames whose annealing started from the detector's pose
        root, limbs = body_partitions(body)
        if self.settings.partitioned:
            self.stages = [[root], limbs] if limbs else [[root]]
        else:
            self.stages = [[(np.arange(body.n_dof), np.arange(len(body.markers)))]]
        self.plans = [self._plan(parts) for parts in self.stages]
        self.reset(None)

    def reset(self, pose):
        """Start a new track at ``pose`` (shape (n_dof,)); None re-initialises from the data."""
        self.pose = None if pose is None else self.body.clip(np.asarray(pose, dtype=float))
        self.previous = self.pose

    def predict(self):
        """The constant-velocity prediction of the next pose, shape (n_dof,).

        The root rotation is extrapolated on the rotation group: the last increment
        ``log(R_{t-2}^T R_{t-1})``, scaled by ``velocity``, applied to ``R_{t-1}``.
        """
        pred = self.pose + self.settings.velocity * (self.pose - self.previous)
        rot = self.body.root_rotation
        step = relative_expmap(self.previous[rot], self.pose[rot])
        pred[rot] = compose_expmap(self.pose[rot], self.settings.velocity * step)
        return self.body.clip(pred)

    def initialise(self, uv, triangulated=None):
        """Set the pose from one frame by triangulation and IK; False if too few markers.

        Parameters
        ----------
        uv : np.ndarray [shape=(C, S, 2)]
        triangulated : tuple or None
            The frame's ``(points, n_views)`` if already triangulated.
        """
        points = self._points(uv, triangulated=triangulated)
        if points is None:
            return False
        self.reset(self.fitter.fit(points)[0])
        return True

    def _points(self, uv, min_views=2, triangulated=None):
        """Markers of one frame seen by ``min_views`` cameras (M, 3), NaN elsewhere.

        None when fewer than ``min_points`` are. ``triangulated`` is the frame's
        ``(points, n_views)`` if already computed.
        """
        points, views = triangulated if triangulated is not None else triangulate_frame(
            self.cameras, uv, self.colour, inlier_px=self.init_inlier_px)
        points = np.where((views >= min_views)[:, None], points, np.nan)
        return points if np.count_nonzero(np.isfinite(points[:, 0])) >= self.init.min_points \
            else None

    def _likelihood(self, uv, pose):
        """The likelihood of one frame, its shared colours associated by ``pose``."""
        reference = None
        if self.settings.associate:
            reference = self.cameras.project_batch(self.body.marker_positions(pose))
        return FrameLikelihood(self.cameras, uv, self.candidates, self.likelihood,
                               fundamental=self.fundamental, reference=reference,
                               projection=self.projection)

    def propose(self, uv, pred, lik, triangulated=None):
        """The start of this frame's annealing and its likelihood (module docstring).

        Returns ``(pred, lik)`` unless the median distance of the frame's triangulated
        markers (assigned left/right by ``pred``) from ``pred``'s exceeds ``lost_m``;
        then the inverse-kinematics fit to them (warm from ``pred`` or from every
        heading, the better) and its likelihood if that likelihood is the higher.
        """
        points = self._points(uv, PROPOSAL_VIEWS, triangulated) if self.settings.proposal \
            else None
        if points is None:
            return pred, lik
        d = np.linalg.norm(self.fitter.chain.markers(pred) - self.fitter.assign(pred, points),
                           axis=-1)
        if not np.nanmedian(d) > self.settings.lost_m:
            return pred, lik
        fits = [self.fitter.fit(points, pred), self.fitter.fit(points)]
        pose = self.body.clip(min(fits, key=lambda f: f[1])[0])
        other = self._likelihood(uv, pose)
        if not (other.log_likelihood(self.body, pose[None])[0]
                > lik.log_likelihood(self.body, pred[None])[0]):
            return pred, lik
        self.proposals += 1
        return pose, other

    def step(self, uv, triangulated=None):
        """Advance one frame.

        Parameters
        ----------
        uv : np.ndarray [shape=(C, S, 2)]
            This frame's (undistorted) detections per camera and slot.
        triangulated : tuple or None
            The frame's markers ``(points, n_views)`` if already triangulated
            (:meth:`step_frames`); else they are triangulated here when needed.

        Returns
        -------
        pose : np.ndarray [shape=(n_dof,)]
        log_l : float
            Log-likelihood of the estimate (NaN when the frame was held).
        held : bool
            True when no camera saw any marker and the prediction was kept.
        """
        if self.pose is None and not self.initialise(uv, triangulated):
            return self.body.rest_pose(), float("nan"), True
        pred = self.predict()
        lik = self._likelihood(uv, pred)
        if lik.n_seen == 0:
            self.previous, self.pose = pred, pred
            return pred.copy(), float("nan"), True
        pose, lik = self.propose(uv, pred, lik, triangulated)
        for plan in self.plans:
            pose = self._anneal(lik, pose, plan)
        self.previous, self.pose = self.pose, pose
        return pose.copy(), float(lik.log_likelihood(self.body, pose[None])[0]), False

    def step_frames(self, uv):
        """:meth:`step` over a chunk ``uv`` (C, F, S, 2), its markers triangulated at once.

        The detector proposal (and the first frame's initialisation) need each frame's
        triangulated markers; :func:`triangulate_frames` computes a chunk's in one batch.

        Returns
        -------
        angles : np.ndarray [shape=(F, n_dof)]
        log_l : np.ndarray [shape=(F,)]
        held : np.ndarray [shape=(F,), dtype=bool]
        """
        uv = np.asarray(uv, dtype=float)
        F = uv.shape[1]
        found = triangulate_frames(self.cameras, uv, self.colour,
                                   inlier_px=self.init_inlier_px) \
            if self.settings.proposal or self.pose is None else None
        angles, log_l = np.empty((F, self.body.n_dof)), np.full(F, np.nan)
        held = np.zeros(F, dtype=bool)
        for t in range(F):
            frame = None if found is None else (found[0][t], found[1][t])
            angles[t], log_l[t], held[t] = self.step(uv[:, t], frame)
        return angles, log_l, held

    def _plan(self, parts):
        """The index bookkeeping of one stage's partitions, the same every frame.

        ``parts`` is a list of (DoF indices, marker indices); the plan holds their
        concatenations, the marker block of each part, the DoF's diffusion and limits,
        and the root rotation's DoF if the stage anneals them (else None).
        """
        body, N = self.body, self.settings.n_particles
        active = np.concatenate([d for d, _ in parts])
        part_of = np.full(body.n_dof, -1)
        for p, (d, _) in enumerate(parts):
            part_of[d] = p
        sizes = np.cumsum([0] + [len(m) for _, m in parts])
        rot = body.root_rotation if np.isin(body.root_rotation, active).all() else None
        return dict(parts=parts, active=active, part_of_active=part_of[active],
                    markers=np.concatenate([m for _, m in parts]).astype(np.int64),
                    blocks=[slice(a, b) for a, b in zip(sizes[:-1], sizes[1:], strict=True)],
                    column=np.arange(body.n_dof)[None, :].repeat(N, 0),
                    sigma=self.sigma[active], lo=body.clip_lower[active],
                    hi=body.clip_upper[active], rot=rot)

    def _anneal(self, lik, base, plan):
        """Anneal the DoF of one stage's partitions (:meth:`_plan`) from ``base``."""
        s, body, rng = self.settings, self.body, self.rng
        parts = plan["parts"]
        N, active, sigma = s.n_particles, plan["active"], plan["sigma"]
        lo, hi, rot, column = plan["lo"], plan["hi"], plan["rot"], plan["column"]
        x = np.repeat(base[None], N, axis=0)
        if rot is not None:  # the root rotation's particles are increments around base's
            x[:, rot] = 0.0
        x[:, active] = np.clip(x[:, active] + rng.normal(size=(N, len(active))) * sigma, lo, hi)
        for m in range(s.n_layers):
            cost = lik.pose_costs(body, self._absolute(x, base, rot), plan["markers"])
            log_l = -0.5 * np.stack([cost[:, b].sum(1) for b in plan["blocks"]], axis=1)
            w = _anneal_weights(log_l, s.survival)                     # (N, P)
            if m == s.n_layers - 1:
                break
            std = sigma * s.survival ** (0.5 * (m + 1))
            if s.adaptive:  # no wider than the weighted spread of the particle set
                wd = w[:, plan["part_of_active"]]                       # (N, A)
                mean = np.sum(wd * x[:, active], axis=0)
                spread = np.sqrt(np.sum(wd * (x[:, active] - mean) ** 2, axis=0))
                std = np.minimum(std, np.maximum(spread, MIN_SPREAD * sigma))
            idx = _systematic(w, rng)                                   # (N, P)
            rows = column.copy()
            rows[:, active] = idx[:, plan["part_of_active"]]
            x = x[rows, column]
            x[:, active] = np.clip(x[:, active] + rng.normal(size=(N, len(active))) * std,
                                   lo, hi)
        pose = base.copy()
        for p, (d, _) in enumerate(parts):
            if s.estimate == "mean":
                pose[d] = w[:, p] @ x[:, d]
            else:
                pose[d] = x[np.argmax(w[:, p]), d]
        return body.clip(self._absolute(pose[None], base, rot)[0])

    @staticmethod
    def _absolute(x, base, rot):
        """Poses ``x`` (N, n_dof) with the root increments ``x[:, rot]`` applied to ``base``."""
        if rot is None:
            return x
        out = x.copy()
        out[:, rot] = compose_expmap(base[rot], x[:, rot])
        return out

    def track(self, detections, *, progress=None):
        """Track every frame of ``detections``, initialising from the first frames.

        Returns
        -------
        angles : np.ndarray [shape=(T, n_dof)]
        log_l : np.ndarray [shape=(T,)]
        held : np.ndarray [shape=(T,), dtype=bool]
        """
        return track_frames(self, self.cameras, detections, progress)
