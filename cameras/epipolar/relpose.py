"""Robust relative pose of two calibrated linear cameras: a 6-match solver in RANSAC with cheirality, then
refinement on re-selected inliers (re-exported by :mod:`cameras.epipolar`)."""

from __future__ import annotations

import heapq
from dataclasses import dataclass, replace
from math import erf
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import is_number
from ..camera import LinearCamera
from ..projection import lift
from . import _kernels
from .geometry import CalibratedEssentialModel, EstimationFailure, _trials_needed, ransac
from .refine import (
    RelativePose,
    _front_batch,
    _pose_fundamentals,
    _rotation,
    _sampson_batch,
    _symmetric_sampson_batch,
    front_of_both,
    pose_covariance,
    refine_sampson,
    relative_pose,
    sampson_leverage,
)

__all__ = [
    "DEFAULT_ROTATIONS",
    "GeneralizedEpipolarModel",
    "RelativePoseEstimate",
    "estimate_relative_pose",
    "solve_generalized_epipolar",
]


def _spread_rotations(angles_deg: tuple[float, ...]) -> tuple[np.ndarray, ...]:
    """The identity and turns by each angle about the 6 face axes (10 degrees and less) or the 14 face and corner
    axes of a cube (more): starting rotations spread over the part of SO(3) within the largest angle."""
    faces = [s * np.eye(3)[i] for i in range(3) for s in (-1.0, 1.0)]
    corners = [np.array([a, b, c]) / np.sqrt(3) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]
    out = [np.eye(3)]
    for ang in angles_deg:
        out += [_rotation(np.radians(ang) * v) for v in (faces if ang <= 10 else faces + corners)]
    return tuple(out)


#: Starting rotations of the 6-match solver in :func:`estimate_relative_pose`: the identity, 10 degrees about
#: the +-x, +-y, +-z axes and 25 and 45 degrees about those and the 8 cube diagonals (35 starts, a turn of up to
#: ~55 degrees between the local frames is within ~15 degrees of one). The minimal problem has many roots: from
#: the identity alone Newton reaches the true one for only part of the samples, and from the identity and the
#: 10-degree starts for 60-70 % of exact samples of a 20-30 degree turn (a wrong root close to a right one).
DEFAULT_ROTATIONS = _spread_rotations((10.0, 25.0, 45.0))


#: The identity and 10-degree turns about the 6 face axes: the starts of guided samples (about a prior motion).
_NEAR = np.stack(_spread_rotations((10.0,)))

#: Of the starting rotations, how many (the first: with :data:`DEFAULT_ROTATIONS` the identity, the 10 and the 25
#: degree turns) also start the variable-projection solver (``t`` eliminated) in :func:`estimate_relative_pose`.
#: Exact 6-match samples of 35 random problems (every non-central kind pair, seeds 300-435) reaching the true
#: root: 78 % from the 35 joint starts at ``t = 0``, 75 % by variable projection alone, 91 % with both (21).
VARPRO_STARTS = 21


def _gauge_dirs(g0: np.ndarray | None, g1: np.ndarray | None, R: np.ndarray) -> np.ndarray | None:
    """Unit directions (K, 3) in camera 1's frame along which ``t`` is unobservable at the rotations ``R``
    (K, 3, 3): ``R g0`` for an orthographic camera 0 with ray direction ``g0``, ``g1`` for camera 1."""
    if g1 is not None:
        return np.broadcast_to(g1, (len(R), 3))
    if g0 is not None:
        return R @ g0
    return None


def _own_rays(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, K: int) -> tuple[np.ndarray, ...]:
    """The rays as (K, N, 3) float64 C arrays, one set a start (rays (N, 3) shared by the K starts are repeated)."""
    return tuple(_kernels.as_kernel_array(np.broadcast_to(x, (K,) + x.shape[-2:]) if x.ndim == 2 else x)
                 for x in (o0, d0, o1, d1))


def _solve_batch(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray, t: np.ndarray,
                 max_iter: int, tol: float, gauge: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-damped Newton of :func:`solve_generalized_epipolar` from K starts (compiled:
    ``cameras/epipolar/_kernels.py``, one start after another, each until its step is negligible or no damping
    lowers ``|f|^2``, at most ``max_iter`` steps). ``f = (R o0 + t - o1) . (R d0 x d1)``, the Jacobian in
    ``(dw, dt)`` for ``R <- exp([dw]x) R``, ``t <- t + dt``. With a gauge direction (an
    orthographic camera), ``t`` keeps no component along it and the ``t`` step is restricted to its orthogonal
    plane (a rank-5 problem: 5 equations determine it). The rays are (N, 3), shared by the K starts, or
    (K, N, 3): start k solves its own matches (many samples in one batch)."""
    k = _kernels.as_kernel_array
    return _kernels.jitted().newton_starts(*_own_rays(o0, d0, o1, d1, len(R)), k(R), k(np.broadcast_to(t, (len(R), 3))),
                                           int(max_iter), float(tol), *_kernels.gauge_mode(gauge))


def _solve_varpro_batch(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray,
                        max_iter: int, tol: float,
                        gauge: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`_solve_batch`, with ``t`` eliminated (variable projection): ``f`` is linear in ``t``, so each
    iterate keeps the best ``t`` of its rotation (a 3x3 least squares, orthogonal to the gauge, if any) and the
    Levenberg-damped Gauss-Newton step is over the rotation alone, on the Jacobian projected orthogonally to the
    ``t`` columns (Kaufman's approximation). Its basins are wider than those of the joint Newton from ``t = 0``
    when the baseline is large. Returns ``(R, t, rms, converged)`` of the K starts."""
    return _kernels.jitted().varpro_starts(*_own_rays(o0, d0, o1, d1, len(R)), _kernels.as_kernel_array(R),
                                           int(max_iter), float(tol), *_kernels.gauge_mode(gauge))


def solve_generalized_epipolar(o0: ArrayLike, d0: ArrayLike, o1: ArrayLike, d1: ArrayLike, *,
                               R0: ArrayLike | None = None, t0: ArrayLike | None = None, max_iter: int = 25,
                               tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """Rigid motion from >= 6 ray matches: Newton / Gauss-Newton on the generalized epipolar constraint.

    **Derivation.** A ray of camera 0, ``o0 + s d0`` in its frame, is ``R o0 + t + s R d0`` in camera 1's
    frame; it meets the ray ``o1 + v d1`` of the same scene point iff the three vectors are coplanar:

    .. math:: f(R, t) = (R o_0 + t - o_1) \\cdot (R d_0 \\times d_1) = 0,

    (the generalized epipolar constraint, ``-<Λ²T xi0, xi1*>`` in Plücker form: 3D distance times the sine
    of the angle of unit-direction rays). It is *linear in t* for a fixed R and has 6 unknowns, so 6 matches
    are the minimal problem. With ``R = exp([w]x) R_k`` and ``t = t_k + dt``, to first order
    (``p = R_k o0``, ``q = R_k d0``, ``a = p + t_k - o1``, ``b = q x d1``):

    .. math:: f \\approx f_k + (p \\times b + q \\times (d_1 \\times a)) \\cdot w + b \\cdot dt,

    using ``(w x p) . b = w . (p x b)`` and ``a . ((w x q) x d1) = w . (q x (d1 x a))``. The first step from
    ``(R0, t0 = 0)`` solves this *linearized generalized epipolar constraint* of the 6 matches (a 6x6 linear
    system); the following steps are Newton's method on the 6 exact equations (Gauss-Newton in the least-
    squares sense with more matches), Levenberg-damped (``(J^T J + mu D) step = -J^T f``, ``mu`` raised
    until ``|f|^2`` decreases, ``mu -> 0`` is the Newton step). This is a *local* solver, not the
    complete polynomial one (up to 64 solutions): it returns the solution Newton reaches from ``R0``, so it
    needs a starting rotation within some tens of degrees of the true one (``R0 = I`` for cameras that look
    roughly the same way; RANSAC rejects samples that converge elsewhere). It is the author's own; no
    polynomial solver is involved.

    Parameters
    ----------
    o0, d0, o1, d1 : (N, 3) array_like
        Ray origins and directions of matches in each camera's local frame, ``N >= 6``.
    R0, t0 : optional
        Starting motion (identity and zero by default).
    max_iter : int
    tol : float
        Stop when the step is below ``tol`` (relative).

    Returns
    -------
    R : (3, 3) ndarray
    t : (3,) ndarray
    rms : float
        Root mean square of ``f`` at the solution.
    converged : bool
        Whether the steps fell below ``tol`` within ``max_iter`` iterations.
    """
    o0, d0, o1, d1 = (np.asarray(x, dtype=np.float64) for x in (o0, d0, o1, d1))
    R = np.eye(3) if R0 is None else np.asarray(R0, dtype=np.float64)
    t = np.zeros(3) if t0 is None else np.asarray(t0, dtype=np.float64)
    Rs, ts, rms, ok = _solve_batch(o0, d0, o1, d1, R[None], t[None], max_iter, tol)
    return Rs[0], ts[0], float(rms[0]), bool(ok[0])


class GeneralizedEpipolarModel:
    """A rigid motion of two calibrated linear cameras estimated from 6 matches (RANSAC-ready).

    ``GeneralizedEpipolarModel.for_cameras(cam0_local, cam1_local)`` returns a class whose
    ``from_estimate(px0, px1, o0, d0, o1, d1)`` runs :func:`solve_generalized_epipolar` on the matches'
    rays (``o, d`` of :meth:`LinearCamera.rays` in each camera's local frame) from each starting rotation,
    and whose ``residuals(...)`` are the Sampson distances in pixels under the pose's 6x6 fundamental matrix
    (of image 1, or symmetric over both images with ``symmetric=True``), ``inf`` for a match whose rays meet
    behind either retina (cheirality is part of every score; an optional 7th data array, per-match angles in
    radians, is the ``parallel_tol`` of :func:`front_of_both`). A root that puts one of its own sample's matches
    behind a retina is dropped. A sample with several distinct roots gives one model holding them all; its
    first ``residuals`` call keeps the root with the lowest truncated cost ``sum(min(r, threshold)^2)`` on the
    data (as a complete minimal solver's roots are all scored). With an orthographic camera the translation
    along its rays is unobservable (a gauge): the solver keeps ``t`` orthogonal to it and ``min_samples`` is 5.
    """

    min_samples = 6

    def __init__(self, R: np.ndarray, t: np.ndarray, P0: np.ndarray, P1: np.ndarray,
                 candidates: list[tuple[np.ndarray, np.ndarray]] | None = None, threshold: float = 1.0) -> None:
        self.R, self.t, self.P0, self.P1 = R, t, P0, P1
        self._candidates = candidates if candidates and len(candidates) > 1 else None
        self._threshold = threshold

    @classmethod
    def for_cameras(cls, cam0_local: LinearCamera, cam1_local: LinearCamera, *,
                    rotations: tuple[np.ndarray, ...] = (np.eye(3),), tol: float = 1e-9,
                    threshold: float = 1.0, symmetric: bool = False, varpro_starts: int = 0) -> Any:
        P0 = cam0_local.inverse_projection_matrix()
        P1 = cam1_local.inverse_projection_matrix()
        R0s = np.stack([np.asarray(R, dtype=np.float64) for R in rotations])
        gauge = (_ortho_direction(cam0_local), _ortho_direction(cam1_local))
        minimal = 6 if gauge[0] is None and gauge[1] is None else 5

        sym = symmetric

        class Bound(cls):
            min_samples = minimal
            symmetric = sym

            @classmethod
            def from_estimate(klass, px0: np.ndarray, px1: np.ndarray, o0: np.ndarray, d0: np.ndarray,
                              o1: np.ndarray, d1: np.ndarray, parallel_tol: Any = 0.0) -> Any:
                Rs, ts, _, rms = klass.solve_samples(o0[None], d0[None], o1[None], d1[None],
                                                     np.asarray(parallel_tol, dtype=np.float64)[None])
                if not len(Rs):
                    return EstimationFailure(f"Newton's method on the generalized epipolar constraint of "
                                             f"{len(o0)} matches reached no root in front of both cameras")
                order = np.argsort(rms, kind="stable")
                return klass(Rs[order[0]], ts[order[0]], P0, P1, [(Rs[i], ts[i]) for i in order], threshold)

            @classmethod
            def solve_samples(klass, o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray,
                              parallel_tol: Any = 0.0, prior: tuple[np.ndarray, np.ndarray] | None = None,
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
                """The roots of B samples at once (rays (B, k, 3)): every start of every sample in one batch,
                joint Newton from ``(R0, t = 0)`` for each starting rotation and variable projection
                (:func:`_solve_varpro_batch`) from the first ``varpro_starts`` of them. With a ``prior``
                motion ``(R, t)`` the starts are instead ``R`` and ``R`` turned by 10 degrees about the 6 face
                axes (joint Newton from ``t``, at most 8 iterations): 7 starts, not 56 (guided samples, once
                RANSAC has a good motion). Returns ``(R (M, 3, 3), t (M, 3), sample (M,), rms (M,))``: the
                distinct roots in front of their own sample's matches, the sample each solves and its rms
                residual (M may be 0)."""
                B, k = o0.shape[:2]
                if prior is None:
                    starts, S, V, iters = R0s, len(R0s), min(varpro_starts, len(R0s)), 15
                    t_init = np.zeros((B * S, 3))
                else:
                    starts, V, iters = _NEAR @ prior[0], 0, 8
                    S = len(starts)
                    t_init = np.broadcast_to(prior[1], (B * S, 3))
                rep = [np.repeat(x, S, axis=0) for x in (o0, d0, o1, d1)]
                R0 = np.tile(starts, (B, 1, 1))
                out = [_solve_batch(*rep, R0, t_init, iters, 1e-12, gauge)]
                owner = np.repeat(np.arange(B), S)
                if V:
                    vsel = np.tile(np.arange(S) < V, B)
                    out.append(_solve_varpro_batch(*(x[vsel] for x in rep), R0[vsel], 15, 1e-12, gauge))
                    rep = [np.concatenate([x, x[vsel]]) for x in rep]
                    owner = np.concatenate([owner, owner[vsel]])
                Rs, ts, rmss, oks = (np.concatenate(x) for x in zip(*out))
                scale = 1.0 + np.maximum(np.abs(o0).max(axis=(1, 2)), np.abs(o1).max(axis=(1, 2)))[owner]
                good = np.isfinite(ts).all(axis=1) & np.isfinite(Rs).all(axis=(1, 2))
                # a minimal sample's root solves its equations; a larger sample's is a converged least squares
                good &= (rmss <= tol * scale) if k <= minimal else oks
                sel = np.flatnonzero(good)
                ptol = np.broadcast_to(np.asarray(parallel_tol, dtype=np.float64), (B, k))[owner[sel]]
                # a root that puts a sample match behind a retina cannot be the motion
                sel = sel[_front_batch(*(x[sel] for x in rep), Rs[sel], ts[sel], ptol).all(axis=1)]
                # distinct roots of each sample (starts that reached the same one)
                key = np.concatenate([owner[sel, None], np.round(Rs[sel].reshape(-1, 9) * 1e7),
                                      np.round(ts[sel] / (1e-7 * scale[sel, None]))], axis=1)
                _, first = np.unique(key, axis=0, return_index=True)
                sel = sel[np.sort(first)]
                return Rs[sel], ts[sel], owner[sel], rmss[sel]

        return Bound

    @classmethod
    def from_pose(cls, pose: RelativePose, P0: np.ndarray, P1: np.ndarray) -> GeneralizedEpipolarModel:
        return cls(pose.R, pose.t, P0, P1)

    #: Whether :meth:`sampson` is the symmetric Sampson distance (noise in both images) or that of image 1.
    symmetric = False

    def _distances(self, Rs: np.ndarray, ts: np.ndarray, px0: np.ndarray, px1: np.ndarray) -> np.ndarray:
        """Sampson distances (K, N) of the matches under K motions (no cheirality)."""
        return np.abs(self._signed(Rs, ts, px0, px1))

    def _signed(self, Rs: np.ndarray, ts: np.ndarray, px0: np.ndarray, px1: np.ndarray) -> np.ndarray:
        """Signed Sampson residuals (K, N) of the matches under K motions."""
        F = _pose_fundamentals(self.P0, self.P1, Rs, ts)
        L0 = lift(np.concatenate([px0, np.ones((len(px0), 1))], axis=1))
        if self.symmetric:
            L1 = lift(np.concatenate([px1, np.ones((len(px1), 1))], axis=1))
            return _symmetric_sampson_batch(F, L0, px0, L1, px1)
        return _sampson_batch(F, L0, px1)

    def flat_direction(self, px0: np.ndarray, px1: np.ndarray, threshold: float) -> np.ndarray | None:
        """The unit direction ``v`` (camera 1's frame) along which the translation is not seen by the matches
        ``px0, px1`` (inliers), or None: the weakest direction of the residuals' Jacobian in ``t``, kept when
        moving ``t`` by ``+- |t| / 2`` along it changes no match's Sampson distance by more than ``threshold / 20``.

        A pair whose rays all meet one line (a rectified stereo pair: planes through the line hold both
        cameras' corresponding rays) has one: moving camera 1 along the line keeps every pair of corresponding
        rays in their plane, so they still meet.
        """
        R, t = self.R, np.asarray(self.t, dtype=np.float64)
        s = float(np.linalg.norm(t)) or 1.0
        h = 1e-6 * s
        r0 = self._signed(R[None], t[None], px0, px1)[0]
        rs = self._signed(np.broadcast_to(R, (3, 3, 3)), t[None] + h * np.eye(3), px0, px1)
        v = np.linalg.svd(((rs - r0) / h).T, full_matrices=False)[2][-1]
        # half |t| each way: a translation that lies along v is not shrunk to zero (no parallax: 0 / 0 distances)
        moved = self._distances(np.broadcast_to(R, (2, 3, 3)), np.stack([t + 0.5 * s * v, t - 0.5 * s * v]),
                                px0, px1)
        if np.all(np.isfinite(moved)) and float(np.max(np.abs(moved - np.abs(r0)))) <= threshold / 20:
            return v / np.linalg.norm(v)
        return None

    def sampson(self, px0: np.ndarray, px1: np.ndarray) -> np.ndarray:
        """Sampson distances in pixels (symmetric, or of image 1: :attr:`symmetric`; no cheirality), (N,)."""
        return self._distances(self.R[None], np.asarray(self.t, dtype=np.float64)[None], px0, px1)[0]

    def residuals(self, px0: np.ndarray, px1: np.ndarray, o0: np.ndarray, d0: np.ndarray, o1: np.ndarray,
                  d1: np.ndarray, parallel_tol: Any = 0.0) -> np.ndarray:
        if self._candidates is not None:
            Rs = np.stack([R for R, _ in self._candidates])
            ts = np.stack([t for _, t in self._candidates])
            r = self._distances(Rs, ts, px0, px1)
            for k in range(len(Rs)):
                r[k, ~front_of_both(o0, d0, o1, d1, Rs[k], ts[k], parallel_tol)] = np.inf
            k = int(np.argmin(np.sum(np.minimum(r, self._threshold) ** 2, axis=1)))
            self.R, self.t, self._candidates = Rs[k], ts[k], None
            return r[k]
        r = self.sampson(px0, px1)
        return np.where(front_of_both(o0, d0, o1, d1, self.R, self.t, parallel_tol), r, np.inf)


@dataclass(frozen=True)
class RelativePoseEstimate:
    """Result of :func:`estimate_relative_pose` (truthy; a failure is an :class:`EstimationFailure`).

    Attributes
    ----------
    R : (3, 3) ndarray
        Rotation, ``X1 = R X0 + t`` (a point of camera 0's local frame in camera 1's).
    t : (3,) ndarray
        Translation (metric when a camera is non-central).
    inliers : (N,) bool ndarray
        Matches with a Sampson residual below the threshold whose rays meet in front of both retinas.
    residuals : (N,) ndarray
        Sampson distances in pixels under the pose (all matches): symmetric (noise in both images) with
        ``noise="both"``, of image 1 with ``noise="image1"``.
    in_front : (N,) bool ndarray
        Matches whose rays meet in front of both retinas.
    trials : int
        6-match samples drawn (0 with ``solver="essential"``).
    iterations : int
        Refinement rounds until the inlier set stopped changing.
    left_out : (N,) bool ndarray
        Matches left out of the final fit for their leverage (steps 3 and 4: the fit depended on each alone,
        or the fit of the others did not confirm it; they may still be ``inliers`` of the final motion).
    gauge : (3,) ndarray or None
        The unit direction (camera 1's frame) along which ``t`` is unobservable: every ``t + s * gauge`` fits
        the matches equally. With an orthographic camera, its rays' direction (a shift along them moves none
        of them), and ``t`` is the one orthogonal to ``gauge``; for a pair whose rays all meet one line (a
        rectified stereo pair, e.g. two-slit cameras sharing a slit), that line's direction: moving camera 1
        along it keeps every pair of corresponding rays in their epipolar plane (found from the inliers:
        :meth:`GeneralizedEpipolarModel.flat_direction`), and ``t`` is the estimate's point of that line (only
        its part orthogonal to ``gauge`` is measured). None when ``t`` is fully observable. An estimate with no
        translation at all (the cameras would have the same rays) is a falsy result saying so.
    sigma : float
        The pixel noise standard deviation estimated from the fitted inliers' residuals (:func:`_noise_sigma`:
        their median, corrected for the cut at the threshold and for the 6 (5) fitted parameters). Above about a
        third of the threshold the threshold cuts into the true matches: the fit then keeps those that agree
        with it and the covariance is optimistic (2 px noise with a 1.5 px threshold: 0.97 degrees predicted,
        3.45 actual); use a threshold of 3 sigma. ``inf`` when the residuals spread over the threshold as evenly
        as uniform ones.
    covariance : (6, 6) ndarray
        First-order covariance of ``(w, t)`` (``R = exp([w]x) R_true``, ``w`` in radians; ``t`` in world units):
        the sandwich covariance of :func:`pose_covariance` on the fitted inliers (from their own residuals, so
        near misses among them widen it). How well the matches determine the motion: a small rotation or
        baseline, few matches or a narrow field of view can give a truthy result that is loosely determined.
        No variance along ``gauge``; ``inf`` where the matches leave a direction undetermined. First order and
        local: it does not cover a wrong basin, nor the bias that near misses inside the threshold give, and
        where the cost valley curves on the scale of the noise the true scatter is larger. Measured by
        ``benchmarks/relpose_uncertainty.py`` (8 kind pairs, 30-1000 matches, 0.5 / 2 px): the errors were within
        3x the predicted rms in a median of 100 % of the draws without outliers (mean 94 % rotation, 89 %
        translation) and 96 % with 40 % outliers (mean 86 %, 79 %); the misses are weakly metric pairs at 2 px.
    """

    R: np.ndarray
    t: np.ndarray
    inliers: np.ndarray
    residuals: np.ndarray
    in_front: np.ndarray
    trials: int
    iterations: int
    left_out: np.ndarray | None = None
    gauge: np.ndarray | None = None
    sigma: float = float("nan")
    covariance: np.ndarray | None = None

    @property
    def rotation_std_deg(self) -> float:
        """Rms rotation error (degrees) predicted by :attr:`covariance`: ``sqrt(trace C[:3, :3])``."""
        if self.covariance is None:
            return float("nan")
        return float(np.degrees(np.sqrt(np.trace(self.covariance[:3, :3]))))

    @property
    def translation_std(self) -> float:
        """Rms translation error (world units, orthogonal to :attr:`gauge`) predicted by :attr:`covariance`:
        ``sqrt(trace C[3:, 3:])``; divide by the norm of ``t`` (less its part along :attr:`gauge`) for a
        relative one."""
        return float("nan") if self.covariance is None else float(np.sqrt(np.trace(self.covariance[3:, 3:])))

    @property
    def matrix(self) -> np.ndarray:
        """The 4x4 ``[[R, t], [0, 1]]``."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.t
        return T

    @property
    def pose(self) -> RelativePose:
        """As a :class:`RelativePose` (cost: half the sum of squared inlier residuals)."""
        return RelativePose(self.R, self.t, 0.5 * float(np.sum(self.residuals[self.inliers] ** 2)))

    def __bool__(self) -> bool:
        return True


#: Samples solved together in one Newton batch by :func:`estimate_relative_pose` (NumPy's per-call overhead,
#: not arithmetic, dominates a 6-match solve: 8 samples cost little more than one).
_BATCH = 8

#: At most this many inliers enter a local optimization of :func:`estimate_relative_pose`'s RANSAC (a random
#: subset; LO-RANSAC's inner subsets): its Sampson least squares cost grows with them, its basin does not.
_LO_MATCHES = 300
#: Levenberg-Marquardt iterations of each of those least squares (the final stage iterates to convergence).
_LO_ITER = 8
#: With a motion found, one batch in this many uses the full starts; the others are guided (see above).
_EXPLORE = 3
#: Distinct locally optimized motions of RANSAC that step 2 refines (the lowest truncated cost wins): on weakly
#: metric pairs a wrong basin can score best after its local optimization yet worse than the right one refined.
_POOL = 3


#: Rounds and Levenberg-Marquardt iterations of the brief refinement of each of those optima (step 2).
_POOL_ROUNDS, _POOL_ITER = 2, 30
#: Samples without a single root from the local solver after which :func:`estimate_relative_pose` solves its
#: batches algebraically (:func:`_algebraic_roots`) until RANSAC has a motion. On the tuning trials of
#: ``benchmarks/bench_relpose.py`` the first root came within 64 samples in 536 of 540 (at 72-248 in the others);
#: falling back from the first batch on changed the search of ordinary problems (a wrong first motion from a
#: contaminated sample guided the rest: 3 of 432 held-out trials lost, none gained).
_ALGEBRAIC_AFTER = 64

#: Reweighted rounds at most of step 4 (the mixture weights of :func:`_mixture_weights`), and the
#: Levenberg-Marquardt iterations of each.
_ROBUST_ROUNDS, _ROBUST_ITER = 8, 30

#: Step 2's fitting set by default: the matches below this share of the threshold (2 sigma for a 3-sigma
#: threshold). On the 216 tuning trials at 40 % outliers of ``benchmarks/bench_relpose.py`` (seeds 0 and 1000)
#: it passed 170 against 162 with the whole threshold (0.5: 170, 0.6: 172, 0.8: 166; without outliers no
#: change): the near misses inside the threshold are spread over it, the true matches' residuals fall off as a
#: Gaussian, so the band from 2 to 3 sigma holds a third of the near misses but 4 % of the true matches.
_FIT_SHARE = 2.0 / 3.0

#: Step 3 leaves a match out only when its leverage exceeds this multiple of the mean leverage ``k / n`` (``k``
#: parameters, ``n`` fitted matches) as well as ``max_leverage``: with few matches true ones have high leverage
#: (30 matches: mean 0.2), and leaving out the one that pins a flat direction wrecked the fit (30-match tuning
#: trials of ``benchmarks/bench_relpose.py``, seeds 0 and 1000: 150 of 216 passed with the bound 0.5 alone, 158
#: with this one, the same as without step 3; at 40 % outliers and 30-2000 matches 172 against 170).
_LEVERAGE_MEAN_MULTIPLE = 6.0

#: Step 3's confirmation: the matches of the fitting set whose leverage exceeds this multiple of the mean leverage
#: ``k / n`` are refitted out together, and each one that the fit of the others does not put back in the fitting
#: set is left out; at most this many rounds. On the 2 px / 40 % development trials of ``benchmarks/bench_relpose.py``
#: (``relpose_failures.py --trials 60 --seed0 0 --sigmas 2 --fracs 0.4 --well-posed-only``) 117 of 124 passed
#: against 107 without it (multiples 2, 3, 6: 116, 118, 112; 4 kept, the middle of the plateau); on the tuning
#: trials of seeds 0 and 1000 (216 each) 195 / 191 against 188 / 191. In the failures it mends, 4-25 near misses
#: with leverage 0.05-0.5 (the true matches' largest 0.02-0.08 of ~1300) had bent the fit 0.3-1.7 degrees to take
#: them in.
_CONFIRM_LEVERAGE, _CONFIRM_ROUNDS = 4.0, 3

#: Inlier shares over which :func:`_mixture_weights` maximizes the likelihood.
_EPS_GRID = np.linspace(0.02, 0.98, 25)[:, None]


def _noise_sigma(r: np.ndarray, thr: float) -> float:
    """Gaussian noise sigma (px) from residuals ``r`` (absolute, all below ``thr``) of true matches.

    The half-normal's median ``m`` is ``0.6745 sigma``; of one cut at ``thr`` it is the ``m`` with
    ``erf(m / (sigma sqrt 2)) = erf(thr / (sigma sqrt 2)) / 2``, solved for ``sigma`` by bisection (without the
    cut, ``thr = inf``, ``sigma = m / 0.6745``). It grows without bound as ``m`` nears ``thr / 2`` (residuals
    spread as evenly as uniform ones over the threshold: a threshold far below the noise), and is ``inf`` from
    there on. Near misses inside the threshold make it somewhat larger; 0 for exact matches.
    """
    m = float(np.median(r)) if len(r) else float("nan")
    if not np.isfinite(m) or m <= 0:
        return 0.0 if m == 0 else float("nan")
    if m >= thr / 2:  # as spread as uniform residuals over the threshold or more: no cut Gaussian has them
        return float("inf")
    lo, hi = m / 0.6745 * 0.5, m / 0.6745 * 1e4  # the cut only raises sigma for a given median
    for _ in range(80):  # geometric bisection
        s = np.sqrt(lo * hi)
        if erf(m / (s * np.sqrt(2))) > 0.5 * erf(thr / (s * np.sqrt(2))):
            lo = s
        else:
            hi = s
    return float(np.sqrt(lo * hi))


def _mixture_weights(r: np.ndarray, thr: float, chance: float) -> np.ndarray:
    """Posterior probability (N,) that each match is an inlier under a mixture of inliers and outliers.

    An inlier's residual ``r`` (symmetric Sampson distance, px) is the absolute value of a Gaussian of sigma
    ``thr / 3`` (the threshold is 3 sigma); an outlier's falls below the threshold with probability ``chance``
    (uniformly there: the matches paired at random) and above it otherwise (``inf``, behind a camera, counts as
    above). The inlier share ``eps`` is the most likely one on :data:`_EPS_GRID`; the weight of a match below
    the threshold is ``eps g(r) / (eps g(r) + (1 - eps) chance / thr)``, ``g`` the half-normal density, and 0
    at or above it. A near miss inside the threshold (a wrong match a few pixels off) mostly lies at 2-3 sigma,
    where it gets a small weight; with few outliers ``eps`` is near 1 and the weights stay near 1 (least
    squares).
    """
    s = thr / 3.0
    inside = r < thr
    g = np.zeros(len(r))
    g[inside] = np.sqrt(2.0 / np.pi) / s * np.exp(-0.5 * (r[inside] / s) ** 2)
    u = chance / thr
    ll = np.log(_EPS_GRID * g[None, inside] + (1 - _EPS_GRID) * u).sum(axis=1)
    ll += (len(r) - int(inside.sum())) * np.log((1 - _EPS_GRID[:, 0]) * (1 - chance))
    eps = float(_EPS_GRID[int(np.argmax(ll)), 0])
    return np.where(inside, eps * g / (eps * g + (1 - eps) * u), 0.0)


def _algebraic_roots(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, parallel_tol: np.ndarray,
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The real roots of B minimal samples (rays (B, 6, 3), ``X1 = R X0 + t``) by PoseLib's algebraic solver of
    the generalized 6-point problem (``poselib.gen_relpose_6pt``, after Stewenius, Nister, Oskarsson and Astrom,
    "Solutions to minimal generalized relative pose problems", 2005: every root at once, no start), those that
    put every match of their sample in front (:func:`front_of_both` with ``parallel_tol`` (B, 6)). Returns
    ``(R (M, 3, 3), t (M, 3), sample (M,))`` as :meth:`GeneralizedEpipolarModel.solve_samples`.

    :func:`estimate_relative_pose` falls back on it when the starts of the local solver gave no root in 64
    samples (:data:`_ALGEBRAIC_AFTER`), until RANSAC has a motion: with a nearly central camera and a large
    baseline, spurious exact roots of the minimal system catch Newton from any start more than a few degrees
    off (a held-out pinhole/two-slit problem of ``benchmarks/bench_relpose.py``: from exact samples 0 of 20
    reached the true root from 2 degrees off; 500 samples gave no root).
    """
    import poselib  # heavy: PoseLib loads only when a batch has no local root

    Rs, ts, owner = [], [], []
    for b in range(len(o0)):
        for pose in poselib.gen_relpose_6pt(list(o0[b]), list(d0[b]), list(o1[b]), list(d1[b])):
            R, t = np.asarray(pose.R, dtype=np.float64), np.asarray(pose.t, dtype=np.float64)
            if np.isfinite(R).all() and np.isfinite(t).all() and \
                    _front_batch(o0[b][None], d0[b][None], o1[b][None], d1[b][None], R[None], t[None],
                                 parallel_tol[b][None]).all():
                Rs.append(R)
                ts.append(t)
                owner.append(b)
    if not Rs:
        return np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int)
    return np.stack(Rs), np.stack(ts), np.array(owner)


def _same_motion(a: GeneralizedEpipolarModel, b: GeneralizedEpipolarModel | None) -> bool:
    """Whether two motions are within 1 degree and 5 % of the translation of each other (a local optimization
    from ``a`` would end where the one from ``b`` did: it is skipped)."""
    if b is None:
        return False
    cos = np.clip((np.trace(a.R @ b.R.T) - 1) / 2, -1.0, 1.0)
    return bool(np.arccos(cos) < np.radians(1.0) and
                np.linalg.norm(a.t - b.t) <= 0.05 * max(float(np.linalg.norm(b.t)), 1e-12))


def _permutations(n: int) -> list[np.ndarray]:
    """Three fixed random pairings of ``n`` matches (the chance test of :func:`estimate_relative_pose`)."""
    rng = np.random.default_rng(20261218)
    return [rng.permutation(n) for _ in range(3)]


def _ortho_direction(cam: LinearCamera) -> np.ndarray | None:
    """Unit ray direction of an orthographic camera (translations along it move no ray), else None."""
    if cam.type != "orthographic":
        return None
    d = np.asarray(cam.centre[:3], dtype=np.float64)
    return d / np.linalg.norm(d)


def _pixel_angle(cam: LinearCamera, px: np.ndarray, d: np.ndarray, shift: float) -> np.ndarray:
    """Angle in radians (N,) by which a shift of ``shift`` pixels (along x or y, the larger) turns each ray."""
    out = np.zeros(len(px))
    for e in ((shift, 0.0), (0.0, shift)):
        _, dd = cam.rays(px + np.asarray(e))
        cos = np.einsum("ij,ij->i", dd, d) / np.maximum(np.linalg.norm(dd, axis=1) * np.linalg.norm(d, axis=1),
                                                         1e-300)
        out = np.maximum(out, np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), -1.0, 1.0)))
    return out


def _check_pixels(name: str, px: Any) -> np.ndarray | str:
    try:
        p = np.asarray(px, dtype=np.float64)
    except (TypeError, ValueError) as e:
        return f"`{name}`: expected an (N, 2) array of pixel coordinates, got {type(px).__name__} ({e})"
    if p.ndim != 2 or p.shape[1] != 2:
        return f"`{name}`: expected shape (N, 2), got shape {p.shape}"
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        return f"`{name}`: {int(bad.sum())} of {len(p)} rows are not finite (NaN or inf), e.g. row " \
               f"{int(np.flatnonzero(bad)[0])}; drop them first"
    return p


def estimate_relative_pose(cam0_local: LinearCamera, cam1_local: LinearCamera, px0: ArrayLike, px1: ArrayLike,
                           *, rng: Any = 0, residual_threshold: float = 1.5, solver: str = "6pt",
                           max_trials: int = 500, stop_probability: float = 0.999, max_rounds: int = 10,
                           rotations: tuple[np.ndarray, ...] | None = None,
                           local_top: int = 3, min_trials: int = 24, max_leverage: float = 0.5,
                           max_pruned: int = 10, final_iter: int = 200, fit_threshold: float | None = None,
                           noise: str = "both", robust: bool = True) -> RelativePoseEstimate | Any:
    """Relative pose of two calibrated linear cameras from pixel matches with noise and outliers (one call).

    Each camera is given in its own local frame; the result ``(R, t)`` maps a point ``X0`` of camera 0's
    frame to ``R X0 + t`` in camera 1's (as :func:`relative_pose`). The pipeline:

    1. **LO-RANSAC** (the protocol of :func:`cameras.epipolar.ransac`, adaptive stopping on the inlier ratio
       ``w``: ``log(1 - p) / log(1 - w^6)`` samples, at least ``min_trials``): each sample of 6 matches gives
       the roots of :func:`solve_generalized_epipolar` that Newton reaches from the starting ``rotations``
       (joint Newton from ``t = 0``) and, from the first :data:`VARPRO_STARTS` of them, by variable projection
       (``t`` eliminated: each iterate keeps the best ``t`` of its rotation, which reaches the roots of large
       baselines that the joint Newton from ``t = 0`` misses). The samples are solved 8 at a time, every start
       of every sample in one call of the compiled solvers. The root kept is the one with the lowest MSAC
       score: the truncated sum ``sum(min(r, thr)^2)`` of the Sampson distances ``r`` in pixels (see *noise*
       below), where a match whose rays meet behind either retina counts as an outlier
       (:func:`front_of_both`: cheirality in every score; a root behind its own sample's cameras is dropped).
       With an orthographic camera the samples have 5 matches. Once a motion is found, two batches in three are
       *guided*: their samples start only from
       the best motion and its 10-degree neighbours (7 starts, at most 8 Newton steps; an all-inlier sample's
       root is near the best motion when that one is right), the third batch uses all the starts (it finds the
       right motion when the best is not). When 64 samples gave no root at all, each later batch that the local
       solver gives none for (until RANSAC has a motion) is also solved by PoseLib's algebraic generalized
       6-point solver (all real roots at once: with a nearly central camera and a large baseline the local
       Newton lands in spurious exact roots of the minimal system; see :func:`_algebraic_roots`); not for
       5-match samples (an orthographic camera) or ``solver="essential"``, and never with ``max_trials <= 64``.
       Every sample among the ``local_top`` best so far (and not within 1 degree and 5 % of ``t`` of the best
       motion or of an optimum kept below) is locally optimized (two rounds of Sampson least squares, 8
       iterations each, on at most 300 of its inliers drawn at random, re-selected), and the best optimum is
       kept; so are the 3 best distinct
       optima, each refined briefly by step 2 (2 rounds of 30 iterations; the lowest truncated cost wins and is
       refined to its fixed point: on weakly metric pairs the best optimum of step 1 can lie in a wrong basin
       that step 2 shows to be worse). With ``solver="essential"`` the
       samples are 15-match (``k k' - 1``) calibrated essential matrices instead, and the motion is found by
       :func:`relative_pose` from 8 random starts on their consensus set (slower: many more samples).
    2. **Refinement to a fixed point**: the fitting set (Sampson below ``fit_threshold``, by default 2/3 of
       the threshold, i.e. 2 sigma, *and* in front) is re-selected at the current motion and
       Levenberg-Marquardt on the Sampson distances of that set
       only (:func:`refine_sampson`, as :func:`relative_pose` with ``ray_stage=False``, up to ``final_iter``
       iterations: the valleys of weakly metric pairs are flat) is restarted from it, until the fitting set
       no longer changes (at most ``max_rounds``, or until two rounds in a row lowered the best MSAC score by
       less than 1 ppm; that best is kept); outliers never enter a cost. The fitting set is narrower than the
       threshold because the near misses that fall inside the threshold (below) spread over it while the true
       matches' residuals fall off as a Gaussian: the band from 2 to 3 sigma holds about a third of those near
       misses and 4 % of the true matches, and with it in the fit a motion along a flat valley that takes in
       more near misses looked better (tuning trials at 40 % outliers: 170 of 216 against 162 passed). The
       reported inliers are still those below ``residual_threshold``.
    3. **Leverage**: while a match of the fitting set has a leverage :func:`sampson_leverage` above
       ``max_leverage`` and above 6 times the mean leverage ``k / n`` (``k = 6`` parameters, 5 with an
       orthographic camera; ``n`` matches fitted: with 30 matches true ones reach 0.5, and leaving out the one
       that pins a flat direction wrecked the fit; so below about 72 fitted matches ``max_leverage`` has no
       effect, and with 36 or fewer this bound leaves nothing out) (the
       fit depends on it alone, so its residual is small whatever its pixels: on two-slit pairs with a short
       baseline, the outliers that fall inside the threshold are mostly such matches, leverage 0.8-1, while
       the true matches stay below 0.3), the most influential one is left out of the fit for good
       (``left_out``) and step 2 runs again (at most ``max_pruned`` times and 5 % of the fitting set). Then the
       matches whose leverage exceeds 4 times the mean are *confirmed by the others*: the fit without all of
       them at once (one Levenberg-Marquardt run of ``final_iter`` iterations from the motion) must put each
       one back below ``fit_threshold``; those it
       does not are left out for good and step 2 runs again (at most 3 rounds; only with more than 24 matches
       in the fitting set). With many matches, a few near
       misses at the edge of the view (leverage 0.05-0.5 among ~1300 matches whose true ones stay below
       0.02-0.08) bend the fit 0.3-1.7 degrees along a flat valley until their residuals are small; left out
       one at a time they mask one another, so the suspects are refitted out together (a true match of high
       leverage agrees with the others' fit). On the 2 px / 40 % development trials of
       ``benchmarks/bench_relpose.py`` 117 of 124 passed against 107 without it.
    4. **Reweighting** (``robust=True``): the hard threshold keeps the near misses that fall inside it (wrong
       matches a few pixels off: 3-27 % of the matches inside the threshold at the true motion in the 1-2 px /
       40 % outlier failures of ``benchmarks/bench_relpose.py`` on tuning seeds), and their residuals of
       2-3 sigma pull the fit. The last stage is an EM of a mixture of
       inliers (Gaussian residuals of sigma ``threshold / 3``) and outliers (uniform below the threshold at the
       rate of the matches paired at random): Sampson least squares on the matches in front weighted by each
       one's posterior probability of being an inlier (:func:`_mixture_weights`), the weights re-computed
       from each result, until the rotation moves by less than 1e-4 degrees (at most 8 rounds of 30
       iterations). It weighs every inlier below the threshold, so with few outliers (weights near 1) it
       ends near the least squares on all of them, about where step 2 ends with ``fit_threshold`` equal to the
       threshold. The reweighting takes in the matches up to the threshold, so step 3's confirmation runs
       again on the fitting set of its result, and the reweighting again after any match it leaves out (at
       most 3 rounds; tuning trials of seeds 0 and 1000: 4 more of 432 passed, none fewer). A reweighted fit
       that keeps fewer than 80 % of the inliers step 4 started from is a falsy result.
    5. **Cheirality check**: a motion with fewer than half of its epipolar inliers (Sampson below the
       threshold) in front of both retinas is never returned; when fewer than half of its inliers are in
       front by the *strict* test (no tolerance, below), steps 1-4 run again with the strict test.
    6. **Confidence checks** (see Returns): a motion that RANSAC could not have found with
       ``stop_probability`` or that does not stand out from chance is a falsy result, not a pose.

    **Noise in both images** (``noise="both"``, the default): every score and every least squares above uses
    the symmetric Sampson distance ``|q| / sqrt(|grad_u0 q|^2 + |grad_u1 q|^2)`` of a match, its first-order
    distance in pixels to the epipolar variety in the joint image space (``q = lift(u0) F lift(u1)``), the
    first-order maximum-likelihood criterion for isotropic Gaussian noise of the same sigma in both images; so
    the final stage (step 4's weighted least squares, or step 2's last run with ``robust=False``) minimizes
    that criterion. It costs
    one more conic per match than the one-sided distance (1.7-2.2x its time per evaluation). ``noise="image1"`` keeps
    the distance of ``px1`` to the epipolar conic of ``px0`` (the maximum-likelihood criterion when image 0's
    pixels are exact). With matches from images of different resolutions, the symmetric distance is smaller
    than image 1's alone (a shift in the coarser image explains more), so a near miss in the finer image is
    harder to reject.

    **Orthographic cameras.** A shift of an orthographic camera along its rays moves none of them: that part
    of ``t`` is unobservable; the samples then have 5 matches, ``t`` is the representative orthogonal to the
    unobservable direction and ``res.gauge`` is that direction (camera 1's frame).

    "In front" tolerates nearly parallel rays: a match whose rays (camera 0's moved by the motion) are within
    ``hypot(a0, a1)`` of parallel and point the same way counts as in front, ``a0``, ``a1`` the angles by
    which a shift of ``residual_threshold / 2`` pixels (about 1.5 sigma) turns its ray in each camera (see
    :func:`front_of_both`: noise turns the rays of distant points on a short baseline through parallel,
    behind the retinas; the full threshold's angle, ~1.6 degrees at 2 px noise, let a wrong motion of a
    two-slit pair put every match in front and lost 15 % of the 2 px trials without outliers).

    Parameters
    ----------
    cam0_local, cam1_local : LinearCamera
        Calibrated cameras in their local frames; two central cameras (pinhole / orthographic) are refused
        (any motion joining the centres fits: no metric pose).
    px0, px1 : (N, 2) array_like
        Matching pixel coordinates, ``N >= 6``.
    rng : int or Generator
        Seed of the sampler (the result is reproducible).
    residual_threshold : float
        Inlier threshold in pixels (about 3 sigma of the pixel noise, at least 1).
    solver : {"6pt", "essential"}
    max_trials : int
        At most this many RANSAC samples (default 500: the stopping rule asks for 145 of them at 40 % outliers
        and 439 at 50 %; with fewer inliers the result is ``no confident motion`` unless the stopping rule held,
        so raise it for harder data. 5000, the default before, let the slowest call take 27x the median, 5.4 s,
        on a held-out range of ``benchmarks/bench_relpose.py``; on its tuning trials 500 kept every success
        but 1 of 540 and bounded the slowest call at 1.5 s).
    stop_probability : float
        Adaptive stopping: confidence that one all-inlier sample was drawn.
    max_rounds : int
        Refinement rounds at most.
    rotations : tuple of (3, 3) ndarray, optional
        Starting rotations of the 6-match solver (default :data:`DEFAULT_ROTATIONS`: 35 rotations spread over
        the turns of up to 45 degrees about any axis; give others, e.g. a rough prior, for local frames turned
        by more than ~60 degrees: every sample tries each).
    min_trials : int
        At least this many samples (the local 6-match solver reaches the true root from only part of the
        all-inlier samples, 91 % of exact samples over the kind pairs but 25-45 % on some weakly metric
        pairs, so the adaptive count alone stops too early on clean data).
    local_top : int
        LO-RANSAC optimizes every sample that scores among the ``local_top`` best samples so far (noisy
        6-match samples of weakly conditioned pairs are rough: optimizing several finds the best basin).
    max_leverage : float
        Step 3's bound on an inlier's leverage (in ``(0, 1]``; 1 or more: no match is left out for this
        bound); the bound used is at least 6 times the mean leverage ``k / n``. Step 3's confirmation of the
        matches above 4 times the mean does not depend on it.
    max_pruned : int
        At most this many matches left out for this bound (the confirmation leaves out those the others'
        fit does not confirm, in at most 3 rounds).
    final_iter : int
        Iterations of each Levenberg-Marquardt run of step 2.
    fit_threshold : float, optional
        Step 2's (and step 3's) fitting set: the matches with a Sampson distance below it (default
        ``2/3 * residual_threshold``: 2 sigma for a 3-sigma threshold; at most ``residual_threshold``).
    noise : {"both", "image1"}
        Which images carry the pixel noise (see above).
    robust : bool
        Step 4, the reweighted final stage (False: the fit of steps 2-3 on the hard-thresholded inliers).

    Returns
    -------
    RelativePoseEstimate or EstimationFailure
        Falsy with ``.message`` on bad input, for a degenerate problem (two central cameras: no metric
        scale), and when no motion is found with confidence: RANSAC ran out of ``max_trials`` before its
        stopping rule held for the inlier ratio it found (``no confident motion``), or the best motion
        explains hardly more matches than it does of the same pixels paired at random (``no motion stands
        out``: ``count < c + 4 sqrt(c) + k``, ``c`` the mean count over 3 fixed random pairings, ``k`` the
        sample size, or no match beyond the sample: ``count <= k``), or step 4's reweighted fit keeps fewer
        than 80 % of the inliers of the motion it started from (``no stable motion``: the matches do not hold
        that motion in place). Identical matches count once (the estimate runs on one copy of each).

    Notes
    -----
    The Newton loops of the samples and every Levenberg-Marquardt run above (:func:`refine_sampson`) are compiled
    with Numba: the first call on a machine compiles them, about 15 s once on a 2-core machine, and later
    processes load the cached machine code (about 0.3 s).

    Examples
    --------
    >>> import numpy as np
    >>> from cameras import look_at
    >>> from cameras.epipolar import estimate_relative_pose
    >>> c0 = look_at("two-slit", [0, 0, 0], [0, 0, 5], width=64, height=48)
    >>> c1 = look_at("pencil", [0, 0, 0], [0, 0, 5], width=64, height=48)
    >>> T = np.eye(4); T[:3, 3] = [0.3, 0.1, 0.0]          # camera 1's frame from camera 0's
    >>> X = np.random.default_rng(1).uniform([-1, -1, 4], [1, 1, 6], (80, 3))
    >>> px0, px1 = c0.project(X), c1.project(X @ T[:3, :3].T + T[:3, 3])
    >>> res = estimate_relative_pose(c0, c1, px0, px1)
    >>> bool(res), np.allclose(res.t, [0.3, 0.1, 0.0], atol=1e-6), int(res.inliers.sum())
    (True, True, 80)
    >>> bool(estimate_relative_pose(c0, c1, px0[:5], px1[:5]))
    False
    """
    for name, cam in (("cam0_local", cam0_local), ("cam1_local", cam1_local)):
        if not isinstance(cam, LinearCamera):
            return EstimationFailure(f"`{name}`: expected a LinearCamera, got {type(cam).__name__}")
    if cam0_local.kind == "pinhole" and cam1_local.kind == "pinhole":
        return EstimationFailure(
            "`cam0_local`, `cam1_local`: two central cameras (pinhole/orthographic) have no metric relative pose "
            "from rays (any motion that brings the centres together fits); use a classical essential-matrix "
            "decomposition (t up to scale)")
    if noise not in ("both", "image1"):
        return EstimationFailure(f"`noise`: expected one of 'both', 'image1', got {noise!r}")
    if not isinstance(robust, (bool, np.bool_)):
        return EstimationFailure(f"`robust`: expected True or False, got {robust!r}")
    if solver not in ("6pt", "essential"):
        return EstimationFailure(f"`solver`: expected one of '6pt', 'essential', got {solver!r}")
    if not (is_number(max_leverage) and np.isfinite(max_leverage) and max_leverage > 0):
        return EstimationFailure(f"`max_leverage`: expected a positive number (1 or more: no match left out), got "
                                 f"{max_leverage!r}")
    if not (is_number(stop_probability) and 0 < stop_probability < 1):
        return EstimationFailure(f"`stop_probability`: expected a number in (0, 1), got {stop_probability!r}")
    for name, value, least in (("max_pruned", max_pruned, 0), ("final_iter", final_iter, 1),
                               ("max_trials", max_trials, 1), ("min_trials", min_trials, 0),
                               ("max_rounds", max_rounds, 0), ("local_top", local_top, 1)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < least:
            return EstimationFailure(f"`{name}`: expected an integer >= {least}, got {value!r}")
    if not is_number(residual_threshold) or not (np.isfinite(residual_threshold) and residual_threshold > 0):
        return EstimationFailure(f"`residual_threshold`: expected a positive number of pixels, got "
                                 f"{residual_threshold!r}")
    if fit_threshold is not None and not (is_number(fit_threshold) and 0 < fit_threshold <= residual_threshold):
        return EstimationFailure(f"`fit_threshold`: expected a number of pixels in (0, residual_threshold = "
                                 f"{float(residual_threshold):g}], or None for 2/3 of it, got {fit_threshold!r}")
    p0, p1 = _check_pixels("px0", px0), _check_pixels("px1", px1)
    for p in (p0, p1):
        if isinstance(p, str):
            return EstimationFailure(p)
    if len(p0) != len(p1):
        return EstimationFailure(f"`px0`, `px1`: expected the same number of matches, got {len(p0)} and {len(p1)}")
    need = 6 if solver == "6pt" else CalibratedEssentialModel.for_cameras(cam0_local, cam1_local).min_samples
    if len(p0) < need:
        return EstimationFailure(f"`px0`, `px1`: need at least {need} matches for the {solver} solver, got "
                                 f"{len(p0)}")
    _, first, copy_of = np.unique(np.round(np.concatenate([p0, p1], axis=1), 9), axis=0, return_index=True,
                                  return_inverse=True)
    distinct = len(first)
    if distinct < need:
        return EstimationFailure(f"`px0`, `px1`: only {distinct} distinct matches of {len(p0)} (need {need}); "
                                 f"identical matches carry no motion")
    given, copies_at = len(p0), None
    if distinct < given:
        # identical matches are one observation: the estimate runs on one copy of each (copies would count
        # again in every score, and copies of a few matches that one wrong motion fits would pass the chance
        # test as evidence of it); the result's per-match arrays cover every match (below)
        keep = np.sort(first)
        copies_at = np.searchsorted(keep, first[np.asarray(copy_of).reshape(-1)])
        p0, p1 = p0[keep], p1[keep]
    o0, d0 = cam0_local.rays(p0)
    o1, d1 = cam1_local.rays(p1)
    if not (np.isfinite(d0).all() and np.isfinite(d1).all()):
        return EstimationFailure("`px0`, `px1`: some pixels have no ray (they lie on the camera's ambiguity "
                                 "locus)")
    P0 = cam0_local.inverse_projection_matrix()
    P1 = cam1_local.inverse_projection_matrix()
    thr = float(residual_threshold)
    fit = thr * _FIT_SHARE if fit_threshold is None else float(fit_threshold)
    # cheirality tolerance: the angle by which half the threshold (~1.5 sigma) turns the rays of both images
    tol = np.hypot(_pixel_angle(cam0_local, p0, d0, thr / 2), _pixel_angle(cam1_local, p1, d1, thr / 2))
    if rotations is None:
        rotations = DEFAULT_ROTATIONS
    sym = noise == "both"
    Model = GeneralizedEpipolarModel.for_cameras(cam0_local, cam1_local, rotations=tuple(rotations), threshold=thr,
                                                 symmetric=sym, varpro_starts=VARPRO_STARTS)
    gauge = (_ortho_direction(cam0_local), _ortho_direction(cam1_local))
    trials_box = [0]
    gen = np.random.default_rng(rng)
    L0 = lift(np.concatenate([p0, np.ones((len(p0), 1))], axis=1))
    L1 = lift(np.concatenate([p1, np.ones((len(p1), 1))], axis=1))

    def residuals_of(Rs: np.ndarray, ts: np.ndarray, tol: np.ndarray) -> np.ndarray:
        """Sampson distances (M, N) of all matches under M motions, ``inf`` where the rays meet behind."""
        F = _pose_fundamentals(P0, P1, Rs, ts)
        r = np.abs(_symmetric_sampson_batch(F, L0, p0, L1, p1) if sym else _sampson_batch(F, L0, p1))
        return np.where(_front_batch(o0, d0, o1, d1, Rs, ts, tol), r, np.inf)

    def lo_ransac(tol: np.ndarray, local: Any) -> Any:
        """LO-RANSAC of step 1 (the protocol of :func:`cameras.epipolar.ransac` with ``score="msac"``), the
        samples solved ``batch`` at a time: every Newton start of every sample of a batch in one array."""
        k, n = Model.min_samples, len(p0)
        best_sc, best_model, raw_top, pool = -np.inf, None, [], []
        trials, needed = 0, max_trials
        while True:
            limit = min(max_trials, max(needed, min(min_trials, max_trials)))
            if trials >= limit:
                break
            B = min(_BATCH, limit - trials)
            idx = np.argpartition(gen.random((B, n)), k - 1, axis=1)[:, :k]
            # guided samples (starts about the best motion) but for every `_EXPLORE`-th batch once a motion is
            # found: an all-inlier sample's root is near the best motion when that is right, and the full
            # starts of the other batches still find the right one when it is not
            guided = best_model is not None and (trials // _BATCH) % _EXPLORE != 0
            prior = (best_model.R, np.asarray(best_model.t, dtype=np.float64)) if guided else None
            trials += B
            Rs, ts, owner, _ = Model.solve_samples(o0[idx], d0[idx], o1[idx], d1[idx], tol[idx], prior)
            if not len(Rs) and best_model is None and k == 6 and trials > _ALGEBRAIC_AFTER:
                # no root from the local starts in all these samples: the algebraic solver (all roots at once)
                Rs, ts, owner = _algebraic_roots(o0[idx], d0[idx], o1[idx], d1[idx], tol[idx])
            if not len(Rs):
                continue
            r = residuals_of(Rs, ts, tol)
            cost = np.sum(np.minimum(r, thr) ** 2, axis=1)
            for b in np.unique(owner):
                cand = np.flatnonzero(owner == b)
                j = cand[np.argmin(cost[cand])]
                model, mask, sc = Model(Rs[j], ts[j], P0, P1), r[j] < thr, -float(cost[j])
                lo_done = False
                # (a sample within 1 degree of a motion already optimized would end there: skipped, as with the
                # best one; on the tuning trials this kept every result and saved 7-9 % of the time)
                if (len(raw_top) < local_top or sc > raw_top[0]) and not _same_motion(model, best_model) and \
                        not any(_same_motion(model, m) for _, m in pool):
                    # LO-RANSAC: optimize every sample among the `local_top` best samples so far
                    heapq.heappush(raw_top, sc)
                    if len(raw_top) > local_top:
                        heapq.heappop(raw_top)
                    lo = local(model)
                    lo_done = True
                    lo_mask, lo_cost = msac_of(lo, tol)
                    if -lo_cost >= sc:
                        model, mask, sc = lo, lo_mask, -lo_cost
                if lo_done:
                    # the best few distinct locally optimized motions: each is refined in step 2
                    same = [i for i, (_, m) in enumerate(pool) if _same_motion(model, m)]
                    if not same:
                        pool.append((sc, model))
                    elif sc > pool[same[0]][0]:
                        pool[same[0]] = (sc, model)
                    pool.sort(key=lambda e: -e[0])
                    del pool[_POOL:]
                if sc > best_sc:
                    best_sc, best_model = sc, model
                    w = int(mask.sum()) / n
                    if 0 < w < 1:
                        needed = _trials_needed(w, k, stop_probability, max_trials)
                    elif w == 1:
                        needed = trials
        trials_box[0] = trials
        if best_model is None:
            algebraic = k == 6 and trials > _ALGEBRAIC_AFTER
            tried = f" (the local solver; the algebraic one too after {_ALGEBRAIC_AFTER})" if algebraic else ""
            return EstimationFailure(f"no sample of {k} gave a model in {trials} trials{tried}"), []
        return best_model, [m for _, m in pool if m is not best_model]

    def msac_of(model: GeneralizedEpipolarModel, tol: np.ndarray,
                excluded: np.ndarray | None = None, level: float | None = None) -> tuple[np.ndarray, float]:
        """Inlier mask (Sampson below ``level``, default the threshold, in front, not excluded) and the truncated
        cost ``sum(min(r, level)^2)``."""
        lv = thr if level is None else level
        r = residuals_of(model.R[None], np.asarray(model.t, dtype=np.float64)[None], tol)[0]
        inl = r < lv
        if excluded is not None:
            inl &= ~excluded
        return inl, float(np.sum(np.where(inl, r, lv) ** 2))

    def attempt(tol: np.ndarray) -> RelativePoseEstimate | EstimationFailure:
        """RANSAC and refinement with the cheirality tolerance ``tol`` (per match, radians)."""

        def polish(model: GeneralizedEpipolarModel, inl: np.ndarray, max_iter: int = 30) -> GeneralizedEpipolarModel:
            """Sampson least squares on the inliers from the model (as ``relative_pose(..., ray_stage=False)``:
            :func:`refine_sampson`, ``|t|`` at most doubled)."""
            R, t, _ = refine_sampson(P0, P1, p0[inl], p1[inl], model.R, model.t, t_floor=0.1, max_iter=max_iter,
                                     symmetric=sym, gauge=gauge)
            return Model(R, t, P0, P1)

        excluded = np.zeros(len(p0), bool)  # left out for their leverage (steps 3 and 4): never fitted again

        def msac(model: GeneralizedEpipolarModel, level: float | None = None) -> tuple[np.ndarray, float]:
            """Inlier mask (Sampson below ``level``, default the threshold, in front) and the truncated cost
            sum(min(r, level)^2)."""
            return msac_of(model, tol, excluded, level)

        def local(model: GeneralizedEpipolarModel) -> Any:
            """LO step: two rounds of Sampson least squares on the inliers (in front) re-selected each time, on
            at most ``_LO_MATCHES`` of them drawn at random (LO-RANSAC's inner subsets: the step only has to
            reach the right basin; the final stage fits all inliers)."""
            best = model
            inl, cost = msac(model)
            for _ in range(2):
                if inl.sum() < 6:
                    break
                fit = inl
                if inl.sum() > _LO_MATCHES:
                    fit = np.zeros_like(inl)
                    fit[gen.choice(np.flatnonzero(inl), _LO_MATCHES, replace=False)] = True
                cand = polish(best, fit, _LO_ITER)
                new, c = msac(cand)
                if c > cost:
                    break
                best, inl, cost = cand, new, c
            return best

        def chance_count(model: GeneralizedEpipolarModel) -> float:
            """Mean number of the matches paired at random (:func:`_permutations`) below the threshold and in
            front of both cameras under ``model``."""
            got = []
            for perm in _permutations(len(p0)):
                rp = model.sampson(p0, p1[perm])
                got.append(int(np.sum((rp < thr) & front_of_both(o0, d0, o1[perm], d1[perm], model.R, model.t,
                                                                  tol))))
            return float(np.mean(got))

        def reweighted(model: GeneralizedEpipolarModel) -> tuple[GeneralizedEpipolarModel, np.ndarray]:
            """Step 4: Sampson least squares weighted by :func:`_mixture_weights` (the matches in front, not left
            out), the weights re-computed from each result (an EM of the mixture), until the rotation moves by
            less than 1e-4 degrees (at most :data:`_ROBUST_ROUNDS` rounds)."""
            rate = float(np.clip(chance_count(model) / len(p0), 1e-3, 0.5))
            for _ in range(_ROBUST_ROUNDS):
                r = residuals_of(model.R[None], np.asarray(model.t, dtype=np.float64)[None], tol)[0]
                r[excluded] = np.inf
                w = _mixture_weights(r, thr, rate)
                sel = w > 1e-6
                if sel.sum() < 12:
                    break
                R, t, _ = refine_sampson(P0, P1, p0[sel], p1[sel], model.R, model.t, t_floor=0.1,
                                         max_iter=_ROBUST_ITER, symmetric=sym, gauge=gauge, weights=w[sel])
                moved = np.arccos(np.clip((np.trace(R @ model.R.T) - 1) / 2, -1.0, 1.0))
                model = Model(R, t, P0, P1)
                if moved < np.radians(1e-4):
                    break
            return model, msac(model)[0]

        def confirm(model: GeneralizedEpipolarModel, inl: np.ndarray) -> bool:
            """Step 3's confirmation: the matches of the set ``inl`` whose leverage exceeds
            :data:`_CONFIRM_LEVERAGE` times the mean are refitted out together (near misses that the fit bent to
            mask one another when left out one at a time); each one that the fit of the others does not put back
            below the fitting threshold is left out for good. Whether any was (only with more than 24 in ``inl``)."""
            if inl.sum() <= 24:
                return False
            fitted_at = np.flatnonzero(inl)
            lev = sampson_leverage(P0, P1, p0[inl], p1[inl], model.R, model.t)
            suspects = fitted_at[lev > _CONFIRM_LEVERAGE * Model.min_samples / len(fitted_at)]
            if not len(suspects):
                return False
            rest = inl.copy()
            rest[suspects] = False
            without = polish(model, rest, final_iter)
            r = residuals_of(without.R[None], np.asarray(without.t, dtype=np.float64)[None], tol)[0]
            unconfirmed = suspects[r[suspects] >= fit]
            excluded[unconfirmed] = True
            return len(unconfirmed) > 0

        if solver == "6pt":
            model, others = lo_ransac(tol, local)
        else:
            others = []
            E = CalibratedEssentialModel.for_cameras(cam0_local, cam1_local)
            em, inl = ransac(E, (p0, p1), min_samples=E.min_samples, residual_threshold=thr, max_trials=max_trials,
                             rng=rng, stop_probability=stop_probability)
            if not em:
                return EstimationFailure(f"essential-matrix RANSAC failed: {em.message}")
            if inl.sum() < 6:
                return EstimationFailure(f"essential-matrix RANSAC kept only {int(inl.sum())} matches")
            pose = relative_pose(cam0_local, cam1_local, p0[inl], p1[inl], starts=8, rng=rng)
            model = Model(pose.R, pose.t, P0, P1)
        if not model:
            return EstimationFailure(f"RANSAC found no motion: {model.message}")

        def fixed_point(model: GeneralizedEpipolarModel, rounds_at_most: int = max_rounds, iters: int = final_iter,
                        ) -> tuple[GeneralizedEpipolarModel, np.ndarray, int]:
            """Refinement on the re-selected fitting set (below ``fit``) until it stops changing (the best truncated
            cost is kept), or until two rounds in a row did not lower that cost (a set that oscillates)."""
            inl, cost = msac(model, fit)
            best = (cost, model, inl)
            rounds, stale = 0, 0
            for rounds in range(1, rounds_at_most + 1):  # noqa: B007 - reported in the result
                if inl.sum() < 6:
                    break
                cand = polish(model, inl, iters)
                new, c = msac(cand, fit)
                stale = 0 if c < best[0] * (1 - 1e-6) else stale + 1
                if c <= best[0]:
                    best = (c, cand, new)
                if np.array_equal(new, inl) or stale >= 2:
                    break
                model, inl = cand, new
            return best[1], best[2], rounds

        if others:
            # the distinct basins RANSAC found, each refined briefly (2 rounds of 30 iterations): the lowest
            # truncated cost wins and is refined to its fixed point
            short = [fixed_point(m, _POOL_ROUNDS, _POOL_ITER)[0] for m in [model, *others]]
            model = short[int(np.argmin([msac(m)[1] for m in short]))]
        model, inl, rounds = fixed_point(model)
        # a match that the fit depends on alone (leverage above max_leverage) fits whatever its pixels, so nothing
        # confirms it: refine without it (it stays out), until no inlier has such leverage
        # at most 5 % of the fitting set, and only above 6x the mean leverage k / n (with few matches, leverages
        # are high for true matches too)
        for _ in range(min(max_pruned, int(inl.sum()) // 20)):
            if inl.sum() <= 12:
                break
            lev = sampson_leverage(P0, P1, p0[inl], p1[inl], model.R, model.t)
            if lev.max() <= max(max_leverage, _LEVERAGE_MEAN_MULTIPLE * Model.min_samples / int(inl.sum())):
                break
            excluded[np.flatnonzero(inl)[np.argmax(lev)]] = True
            model, inl, more = fixed_point(model)
            rounds += more
        for _ in range(_CONFIRM_ROUNDS):
            if not confirm(model, inl):
                break
            model, inl, more = fixed_point(model)
            rounds += more
        inl = msac(model)[0]  # the inliers (below the threshold), not the fitting set
        if robust and inl.sum() > 12:
            started = int(inl.sum())
            for confirmations in range(_CONFIRM_ROUNDS + 1):
                model, inl = reweighted(model)
                # the reweighting moves a motion that the matches determine little; one that it pulls away from
                # most of its inliers (seen on a two-slit pair whose motion was 5 degrees off) is not determined
                if inl.sum() < 0.8 * started:
                    return EstimationFailure(
                        f"no stable motion: the best one explains {started} of {len(p0)} matches, but its "
                        f"reweighted fit (step 4) keeps only {int(inl.sum())} of them")
                # the reweighting takes in matches up to the threshold: the high-leverage ones of its fitting set
                # confirmed by the others too (then reweighted again)
                if confirmations == _CONFIRM_ROUNDS or not confirm(model, msac(model, fit)[0]):
                    break
        count = int(inl.sum())
        r = model.sampson(p0, p1)
        front = front_of_both(o0, d0, o1, d1, model.R, model.t, tol)
        epi = r < thr
        if count < 6:
            return EstimationFailure(f"only {count} of {len(p0)} matches are inliers of the best motion "
                                     f"(threshold {thr:g} px, in front of both cameras)")
        if front[epi].mean() < 0.5:
            return EstimationFailure(f"the best motion puts only {front[epi].mean():.0%} of its epipolar inliers in "
                                     f"front of both cameras (a pose looking backwards)")
        # confidence: RANSAC that ran out of samples before its stopping rule held for the inlier ratio it found
        # has not found the motion with the asked probability (an all-inlier sample of a smaller ratio was unlikely)
        k = Model.min_samples
        if solver == "6pt" and trials_box[0] >= max_trials and \
                _trials_needed(count / len(p0), k, stop_probability, 2 ** 62) > trials_box[0]:
            return EstimationFailure(
                f"no confident motion: the best one explains {count} of {len(p0)} matches ({count / len(p0):.0%}), "
                f"too few for {trials_box[0]} samples of {k} to have found it with probability {stop_probability:g} "
                f"(raise `max_trials`, or the cameras share too few true matches)")
        # chance: the motion must explain far more matches than it does of the same pixels paired at random
        c = chance_count(model)
        # a wrong motion fits its own sample (k) and what chance gives; one that explains no match beyond its
        # own sample is confirmed by none (with no chance inliers the first test alone lets it pass)
        if count < c + 4 * np.sqrt(c) + k or count <= k:
            return EstimationFailure(f"no motion stands out: the best one explains {count} of {len(p0)} matches, "
                                     f"and {c:.0f} of them when image 1's pixels are paired at random")
        accepted = epi & front  # the result's inliers
        g = _gauge_dirs(gauge[0], gauge[1], model.R[None])
        t_out = model.t
        if g is None:
            # the retinas' extent over the inliers (a wild pixel far outside would set the scale)
            size = float(max(np.ptp(o0[accepted], axis=0).max(), np.ptp(o1[accepted], axis=0).max()))
            if np.linalg.norm(model.t) <= 1e-6 * size:
                return EstimationFailure(
                    "the best motion has no translation (the two cameras would then have the same rays: no "
                    "parallax), so the matches do not determine it; a pair whose rays all meet one line, moved "
                    "along it (a rectified stereo pair), looks like this")
            # a pair sharing a line (rectified): the translation along it is not seen
            v = model.flat_direction(p0[accepted], p1[accepted], thr)
            if v is not None:  # said; t stays the estimate's point of its line (its cheirality was checked there)
                g = v[None]
        # the uncertainty from the matches fitted (inliers, less those left out for their leverage)
        fitted = accepted & ~excluded
        if fitted.sum() < 12:
            fitted = accepted
        nf, dof = int(fitted.sum()), 6 if g is None else 5  # the residuals of a fit of dof parameters
        sigma = _noise_sigma(r[fitted], thr) * np.sqrt(nf / (nf - dof))
        cov = pose_covariance(P0, P1, p0[fitted], p1[fitted], model.R, t_out, symmetric=sym,
                              gauge=None if g is None else g[0])
        return RelativePoseEstimate(model.R, t_out, accepted, r, front, trials_box[0], rounds, excluded,
                                    None if g is None else g[0].copy(), sigma, cov)

    res = attempt(tol)
    if res:
        # the tolerance must not make a motion whose rays mostly diverge look right: with fewer than half of its
        # inliers strictly in front, run again with the strict test (the pose would look backwards on exact data)
        strict = front_of_both(o0, d0, o1, d1, res.R, res.t)
        if strict[res.inliers].mean() < 0.5:
            res = attempt(np.zeros(len(p0)))
    if copies_at is None:
        return res
    if not res:
        return EstimationFailure(f"{res.message} (the {distinct} distinct matches of the {given} given)")
    return replace(res, inliers=res.inliers[copies_at], residuals=res.residuals[copies_at],
                   in_front=res.in_front[copies_at], left_out=res.left_out[copies_at])
