"""The relative-pose refinement of two calibrated linear cameras: cheirality, Sampson least squares and the
two-stage :func:`relative_pose` (the local step of :func:`cameras.epipolar.estimate_relative_pose`)."""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..camera import LinearCamera
from ..errors import CameraError
from ..lines import line_map, reciprocal_product
from ..projection import lift
from . import _kernels
from .geometry import OMEGA, _conic_coeffs, _signed_sampson

__all__ = ["RelativePose", "front_of_both", "pose_covariance", "refine_sampson", "relative_pose", "sampson_distances",
           "sampson_leverage"]

@dataclass
class RelativePose:
    """Rigid motion ``X1 = R X0 + t`` from camera 0's local frame to camera 1's, the fit's residual and the
    fraction of matches in front of both cameras."""

    R: np.ndarray
    t: np.ndarray
    cost: float
    #: Fraction of the fitted matches whose rays meet in front of both retinas (NaN when not computed).
    in_front: float = float("nan")

    @property
    def matrix(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.t
        return T


def _rotation(r: np.ndarray) -> np.ndarray:
    th = np.linalg.norm(r)
    if th < 1e-12:
        return np.eye(3)
    k = r / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx


#: The forward-difference step of :func:`refine_sampson`'s Jacobian and its six rotations (the identity for the
#: three translation steps), computed once: Rodrigues' formula per iterate cost a tenth of a refinement.
_JAC_STEP = 1e-7
_JAC_ROTATIONS = np.stack([_rotation(st[:3]) for st in np.eye(6) * _JAC_STEP])


def relative_pose(cam0_local: LinearCamera, cam1_local: LinearCamera, px0: ArrayLike, px1: ArrayLike, *,
                  starts: int = 24, rng: Any = 0, init: RelativePose | None = None,
                  refine: bool = True, robust_scale: float | None = None, ray_stage: bool = True,
                  t_floor: float = 0.1) -> RelativePose:
    """Relative pose of two calibrated linear cameras from pixel matches (the seed leaves this open).

    Each camera is known in its own local frame (its intrinsics); the world has camera 0 at its local frame
    and camera 1 at ``T^-1`` of its local frame, i.e. a point ``X0`` in camera 0's frame is ``R X0 + t`` in
    camera 1's. For non-central cameras ``t`` has a metric scale. The motion minimizes the squared
    reciprocal products ``<Λ²T xi0, xi1*>`` of unit-direction rays (3D distance times the sine of their
    angle), by Levenberg-Marquardt from ``starts`` random rotations (plus ``init``); the best fit is returned.
    With ``refine`` the best fit is then polished on the Sampson distances in pixels of image 1 under
    ``F(T) = P~0^T Omega Λ²(T^-1) P~1`` (the maximum-likelihood criterion for pixel noise in image 1).
    Pushbroom pairs have a gauge freedom (a translation in the ray planes "at infinity"); pinhole pairs have
    no metric scale (t is then defined up to scale).

    Cheirality: among the starts, a fit that puts fewer than half of the matches in front of both retinas
    (:func:`front_of_both`) is kept only if every start does; ``RelativePose.in_front`` is that fraction for
    the returned motion. ``ray_stage=False`` (with ``init``) skips the ray-incidence stage and polishes
    ``init`` on the Sampson distances directly by :func:`refine_sampson` (the local step of
    :func:`estimate_relative_pose`; ``starts``, ``refine`` and ``robust_scale`` are then unused; ``|t|`` stays
    below ``2 max(|init.t|, t_floor)``).
    """
    from scipy.optimize import least_squares  # heavy: SciPy loads only when an estimator runs

    if cam0_local.kind == "pinhole" and cam1_local.kind == "pinhole":
        raise CameraError("`cam0_local`, `cam1_local`: two central cameras (pinhole/orthographic) have no metric "
                          "relative pose from rays (any motion that brings the centres together fits); use a "
                          "classical essential-matrix decomposition (t up to scale)")
    x0 = cam0_local.plucker(np.asarray(px0, dtype=np.float64))
    x1 = cam1_local.plucker(np.asarray(px1, dtype=np.float64))
    x0 = x0 / np.linalg.norm(x0[:, :3], axis=1, keepdims=True)
    x1 = x1 / np.linalg.norm(x1[:, :3], axis=1, keepdims=True)

    def resid(p: np.ndarray) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = _rotation(p[:3])
        T[:3, 3] = p[3:]
        y = x0 @ line_map(T).T
        # the reciprocal product of unit-direction lines: distance x sin(angle), smooth everywhere
        return reciprocal_product(y, x1) / np.linalg.norm(y[:, :3], axis=1)

    r = np.random.default_rng(rng)
    cands = [np.zeros(6)] if starts > 0 or init is None else []
    if init is not None:
        from scipy.spatial.transform import Rotation  # heavy: SciPy loads only when an estimator runs

        p_init = np.concatenate([Rotation.from_matrix(init.R).as_rotvec(), np.asarray(init.t, dtype=np.float64)])
        cands.append(p_init)
    for _ in range(starts):
        v = r.standard_normal(3)
        cands.append(np.concatenate([v / np.linalg.norm(v) * r.uniform(0, np.pi), r.standard_normal(3)]))
    o0, d0 = cam0_local.rays(np.asarray(px0, dtype=np.float64))
    o1, d1 = cam1_local.rays(np.asarray(px1, dtype=np.float64))

    def front(q: np.ndarray) -> float:
        return float(np.mean(front_of_both(o0, d0, o1, d1, _rotation(q[:3]), q[3:]))) if len(o0) else 0.0

    if ray_stage or init is None:
        best, best_key = None, None
        for c in cands:
            sol = least_squares(resid, c, method="lm", max_nfev=400)
            key = (front(sol.x) < 0.5, sol.cost)
            if best is None or key < best_key:
                best, best_key = sol, key
        p = best.x
        cost = float(best.cost)
    else:
        # the local step of estimate_relative_pose: Sampson least squares straight from init
        Rr, tr, cost = refine_sampson(cam0_local.inverse_projection_matrix(), cam1_local.inverse_projection_matrix(),
                                      px0, px1, init.R, init.t, t_floor=t_floor)
        return RelativePose(Rr, tr, cost, float(np.mean(front_of_both(o0, d0, o1, d1, Rr, tr))))
    if refine:
        P0 = cam0_local.inverse_projection_matrix()
        P1 = cam1_local.inverse_projection_matrix()
        u0 = np.asarray(px0, dtype=np.float64)
        u1 = np.asarray(px1, dtype=np.float64)

        def sres(q: np.ndarray) -> np.ndarray:
            T = np.eye(4)
            T[:3, :3] = _rotation(q[:3])
            T[:3, 3] = q[3:]
            F = P0.T @ OMEGA @ line_map(np.linalg.inv(T)) @ P1
            return _signed_sampson(_conic_coeffs(F, u0), u1)

        if robust_scale:
            sol = least_squares(sres, p, method="trf", loss="soft_l1", f_scale=robust_scale, max_nfev=300)
        else:
            sol = least_squares(sres, p, method="lm", max_nfev=200)
        r0 = sres(p)
        start = float(np.sum(2 * robust_scale**2 * (np.sqrt(1 + (r0 / robust_scale) ** 2) - 1))) / 2 \
            if robust_scale else 0.5 * float(np.sum(r0**2))
        # keep the polished pose unless it ran away along a gauge direction (e.g. t -> infinity)
        if sol.cost <= start and np.linalg.norm(sol.x[3:]) <= 100 * max(1.0, np.linalg.norm(p[3:])) and \
                (front(sol.x) >= 0.5 or front(p) < 0.5):
            p, cost = sol.x, float(sol.cost)
    return RelativePose(_rotation(p[:3]), p[3:], cost, front(p))


def front_of_both(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray,
                  t: np.ndarray, parallel_tol: float | np.ndarray = 0.0) -> np.ndarray:
    """True where the two rays of a match, camera 0's moved by ``X -> R X + t``, meet in front of both retinas.

    The rays ``o0 + s d0`` (camera 0's frame) and ``o1 + v d1`` (camera 1's frame) leave the retinas
    (``o`` on the retina, ``d`` towards the scene, as :meth:`LinearCamera.rays` gives them). The closest
    points of ``a + s u`` (``a = R o0 + t``, ``u = R d0``) and ``o1 + v d1`` have, with ``b = u . d1``,
    ``w = a - o1``: ``s = (b (d1 . w) - u . w) / (1 - b^2)``, ``v = (d1 . w - b (u . w)) / (1 - b^2)``; the
    triangulated point is in front of both when ``s > 0`` and ``v > 0``.

    With ``parallel_tol > 0``, a match whose rays are within that angle of being parallel *and* point the
    same way (``b > cos(parallel_tol)``) counts as in front whatever the signs of ``s`` and ``v``: the rays
    of a distant point on a short baseline are nearly parallel, and pixel noise that turns them by more than
    their angle moves their closest points through infinity, behind the retinas (26 % of the true matches at
    the true motion of a two-slit pair with a 0.11 baseline and 2 px noise). Turning a ray within the noise
    moves the closest points continuously, so a point behind can come in front only through infinity (the
    parallel case) or through a retina; the tolerance is the first case, ``parallel_tol`` the angle the
    noise can turn a ray by. A motion looking backwards has ``b < 0`` and stays behind.

    Parameters
    ----------
    o0, d0 : (N, 3) ndarray
        Origins and unit directions of camera 0's rays in its local frame.
    o1, d1 : (N, 3) ndarray
        Same for camera 1.
    R : (3, 3) ndarray
    t : (3,) ndarray
    parallel_tol : float or (N,) ndarray
        Angle in radians (see above; 0: the strict test).

    Returns
    -------
    (N,) bool ndarray
    """
    a = o0 @ R.T + t
    u = d0 @ R.T
    w = a - o1
    b = np.einsum("ij,ij->i", u, d1)
    uw = np.einsum("ij,ij->i", u, w)
    dw = np.einsum("ij,ij->i", d1, w)
    den = np.maximum(1.0 - b * b, 1e-15)
    front = ((b * dw - uw) / den > 0) & ((dw - b * uw) / den > 0)
    if np.any(parallel_tol):
        front |= b > np.cos(parallel_tol)
    return front


def _front_batch(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray, t: np.ndarray,
                 parallel_tol: float | np.ndarray = 0.0) -> np.ndarray:
    """:func:`front_of_both` of K motions (K, 3, 3), (K, 3) at once, (K, N) bool: the rays are (N, 3), shared by
    the motions, or (K, N, 3), one set of matches per motion (``parallel_tol`` a float or broadcastable to
    (K, N))."""
    Rt = np.swapaxes(R, 1, 2)
    a = o0 @ Rt + t[:, None, :]
    u = d0 @ Rt
    w = a - o1
    b = np.einsum("kij,...ij->ki", u, d1) if d1.ndim == 2 else np.einsum("kij,kij->ki", u, d1)
    uw = np.einsum("kij,kij->ki", u, w)
    dw = np.einsum("kij,kij->ki", np.broadcast_to(d1, w.shape), w)
    den = np.maximum(1.0 - b * b, 1e-15)
    front = ((b * dw - uw) / den > 0) & ((dw - b * uw) / den > 0)
    if np.any(parallel_tol):
        front |= b > np.cos(parallel_tol)
    return front


def _pose_fundamentals(P0: np.ndarray, P1: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``F(T) = P~0^T Omega Λ²(T^-1) P~1`` of motions ``X1 = R X0 + t``, (K, 3, 3), (K, 3) -> (K, 6, 6).

    For Plücker ``(d; m)``, ``m = p x d``, a rigid map ``X -> Q X + s`` acts as ``[[Q, 0], [[s]x Q, Q]]``;
    ``T^-1`` has ``Q = R^T``, ``s = -R^T t``, so ``Omega Λ²(T^-1) = [[[s]x Q, Q], [Q, 0]]``.
    """
    Q = np.swapaxes(R, -1, -2)
    s = -np.einsum("kij,kj->ki", Q, t)
    S = np.zeros(Q.shape)
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -s[:, 2], s[:, 1], -s[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = s[:, 2], -s[:, 1], s[:, 0]
    W = np.zeros((len(Q), 6, 6))
    W[:, :3, :3] = S @ Q
    W[:, :3, 3:] = Q
    W[:, 3:, :3] = Q
    return P0.T @ W @ P1


def _pose_fundamental(P0: np.ndarray, P1: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``F(T) = P~0^T Omega Λ²(T^-1) P~1`` of the motion ``X1 = R X0 + t`` (as :func:`relative_pose`)."""
    return _pose_fundamentals(P0, P1, R[None], np.asarray(t, dtype=np.float64)[None])[0]


def _sampson_batch(F: np.ndarray, lift0: np.ndarray, px1: np.ndarray) -> np.ndarray:
    """Signed Sampson distances (K, N) of the matches under K fundamental matrices (K, 6, 6)."""
    c = (lift0 @ F).reshape(-1, 6)  # (K, N, 6): a matrix product is many times faster than einsum here
    return _signed_sampson(c, np.broadcast_to(px1, (len(F),) + px1.shape).reshape(-1, 2)).reshape(len(F), -1)


def _symmetric_sampson_batch(F: np.ndarray, lift0: np.ndarray, px0: np.ndarray, lift1: np.ndarray,
                             px1: np.ndarray) -> np.ndarray:
    """Signed symmetric Sampson distances (K, N): ``q / sqrt(|grad_u0 q|^2 + |grad_u1 q|^2)``.

    ``q = lift(u0) F lift(u1)``; the gradient over both pixels of a match is that of the epipolar variety in the
    4D space of ``(px0, px1)``, so this is the first-order distance of the match to it: the maximum-likelihood
    criterion (to first order) for isotropic Gaussian noise of the same sigma in both images.
    """
    # the conics as (K, 6, N) rows: each coefficient over the matches is contiguous (a third less time than
    # (K * N, 6) rows, whose columns are strided)
    c1 = np.swapaxes(F, 1, 2) @ lift0.T  # conic in u1 of each u0
    c0 = F @ lift1.T  # conic in u0 of each u1
    x1, y1, x0, y0 = px1[:, 0], px1[:, 1], px0[:, 0], px0[:, 1]
    q = (c1[:, 0] * x1 + c1[:, 1] * y1 + c1[:, 2]) * x1 + (c1[:, 3] * y1 + c1[:, 4]) * y1 + c1[:, 5]
    g1x = 2 * c1[:, 0] * x1 + c1[:, 1] * y1 + c1[:, 2]
    g1y = c1[:, 1] * x1 + 2 * c1[:, 3] * y1 + c1[:, 4]
    g0x = 2 * c0[:, 0] * x0 + c0[:, 1] * y0 + c0[:, 2]
    g0y = c0[:, 1] * x0 + 2 * c0[:, 3] * y0 + c0[:, 4]
    return q / np.maximum(np.sqrt(g0x * g0x + g0y * g0y + g1x * g1x + g1y * g1y), 1e-300)


def sampson_distances(P0: np.ndarray, P1: np.ndarray, px0: ArrayLike, px1: ArrayLike, R: ArrayLike, t: ArrayLike,
                      *, symmetric: bool = True) -> np.ndarray:
    """Sampson distances (N,) in pixels of the matches under the motion ``X1 = R X0 + t``.

    ``symmetric=True``: the first-order distance of each match ``(px0, px1)`` to the epipolar variety, for noise
    in both images (see :func:`refine_sampson`); ``False``: the distance of ``px1`` to the epipolar conic of
    ``px0`` (noise in image 1 only).

    Parameters
    ----------
    P0, P1 : (6, 6) ndarray
        ``inverse_projection_matrix()`` of the cameras in their local frames.
    px0, px1 : (N, 2) array_like
    R, t : the motion.
    symmetric : bool

    Returns
    -------
    (N,) ndarray
    """
    u1, L0, R, t = _pose_inputs(px0, px1, R, t)
    F = _pose_fundamentals(P0, P1, R[None], t[None])
    if symmetric:
        u0 = np.asarray(px0, dtype=np.float64)
        L1 = lift(np.concatenate([u1, np.ones((len(u1), 1))], axis=1))
        return np.abs(_symmetric_sampson_batch(F, L0, u0, L1, u1)[0])
    return np.abs(_sampson_batch(F, L0, u1)[0])


def _pose_inputs(px0: ArrayLike, px1: ArrayLike, R: ArrayLike, t: ArrayLike) -> tuple[np.ndarray, ...]:
    """``(px1, lift(px0, 1), R, t)`` as float64 arrays: the inputs of the Sampson residuals of a motion."""
    u0 = np.asarray(px0, dtype=np.float64)
    L0 = lift(np.concatenate([u0, np.ones((len(u0), 1))], axis=1))
    return (np.asarray(px1, dtype=np.float64), L0, np.asarray(R, dtype=np.float64),
            np.asarray(t, dtype=np.float64))


def refine_sampson(P0: np.ndarray, P1: np.ndarray, px0: ArrayLike, px1: ArrayLike, R: ArrayLike, t: ArrayLike, *,
                   max_iter: int = 30, tol: float = 1e-10, max_growth: float = 2.0,
                   t_floor: float = 0.0, symmetric: bool = False,
                   gauge: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
                   weights: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Levenberg-Marquardt on the Sampson distances in pixels over the motion (6 parameters).

    Minimizes ``sum_i s_i(R, t)^2``, ``s_i = q_i / |grad q_i|`` with ``q_i = lift(u0_i) F(R, t) lift(u1_i)``
    and the gradient over ``u1`` (``symmetric=False``: the polish criterion of :func:`relative_pose`, the
    maximum-likelihood one for noise in image 1 only) or over both ``u0`` and ``u1`` (``symmetric=True``:
    ``s_i^2 = q_i^2 / (|grad_u0 q_i|^2 + |grad_u1 q_i|^2)``, the first-order distance of the match to the
    epipolar variety in the 4D joint image space, i.e. the first-order maximum-likelihood criterion for isotropic
    Gaussian noise of one sigma in both images; the cost is one more conic per match: 1.7-2.2x the time of a
    one-sided evaluation, measured for 1-35 motions and 200-2000 matches). ``R <- exp([w]x) R``,
    ``t <- t + dt``; the Jacobian is a forward difference (six more poses an iterate). The loop is compiled
    (``cameras/epipolar/_kernels.py``, Numba: a third of the NumPy loop's time; the first call on a machine compiles
    it, about 5 s, and the machine code is cached for later processes). Steps are
    shortened so that ``|t|`` stays below ``max_growth * max(|t_start|, t_floor)``: weakly metric pairs
    (two-slit cameras with a short baseline) have a valley of decreasing cost towards ``|t| -> inf``, and a
    local refinement must stop in the minimum near its start instead of sliding down it.

    Parameters
    ----------
    P0, P1 : (6, 6) ndarray
        ``inverse_projection_matrix()`` of the cameras in their local frames.
    px0, px1 : (N, 2) array_like
        Matches (``N >= 6``).
    R, t : starting motion.
    max_iter : int
    tol : float
        Stop when the relative decrease of the cost is below ``tol``.
    max_growth, t_floor : float
        Bound on ``|t|`` (see above; ``t_floor`` in world units lets a start at ``t = 0`` move).
    symmetric : bool
        Noise in both images (see above).
    gauge : (g0, g1)
        Ray direction of an orthographic camera 0 (``g0``, its frame) or 1 (``g1``), else None: ``t`` has no
        component along ``R g0`` (or ``g1``), which no match observes (it is kept at 0).
    weights : (N,) array_like, optional
        Non-negative weight of each match: minimizes ``sum_i w_i s_i^2`` (one step of iteratively reweighted
        least squares for a robust loss; all ones by default).

    Returns
    -------
    R : (3, 3) ndarray
    t : (3,) ndarray
    cost : float
        Half the sum of squared residuals.
    """
    u1, L0, R, t = _pose_inputs(px0, px1, R, t)
    if R.shape != (3, 3) or t.shape != (3,):
        raise ValueError(f"`R`, `t`: expected shapes (3, 3) and (3,), got {R.shape} and {t.shape}")
    max_iter = operator.index(max_iter)  # an integer (a float is a TypeError, as range() would raise)
    n = len(u1)
    u0 = np.asarray(px0, dtype=np.float64).reshape(n, 2)
    L1 = lift(np.concatenate([u1, np.ones((n, 1))], axis=1)) if symmetric else np.zeros((n, 6))
    sw = np.ones(n) if weights is None else np.sqrt(np.broadcast_to(np.asarray(weights, dtype=np.float64), (n,)))
    k = _kernels.as_kernel_array
    R, t, cost = _kernels.jitted().lm_sampson(k(P0), k(P1), k(L0), k(u0), k(L1), k(u1), k(sw), bool(symmetric), k(R),
                                              k(t), *_kernels.gauge_mode(gauge), _JAC_ROTATIONS, _JAC_STEP,
                                              float(max_growth), float(t_floor), max_iter, float(tol))
    return R, t, 0.5 * cost


def sampson_leverage(P0: np.ndarray, P1: np.ndarray, px0: ArrayLike, px1: ArrayLike, R: ArrayLike,
                     t: ArrayLike, rcond: float = 1e-7) -> np.ndarray:
    """Leverage of each match in the Sampson least squares over the motion: the diagonal of the hat matrix.

    With ``J`` (N, 6) the Jacobian of the Sampson distances ``s_i(R, t)`` (as :func:`refine_sampson`) at the
    motion, ``h_i = J_i (J^T J)^+ J_i^T`` (``0 <= h_i <= 1``, ``sum h_i = rank J``): the share of the fit
    that match ``i`` determines alone, to first order ``ds_i / dy_i`` when its own residual moves. A match
    with ``h_i`` near 1 has a residual near 0 whatever its pixels, because the fit bends to it; nothing else
    confirms it. ``h`` does not depend on the parametrization; directions with a singular value below
    ``rcond`` times the largest (after scaling the columns of ``J`` to unit norm) are a gauge freedom (e.g.
    of pushbroom pairs) and are left out.

    Parameters
    ----------
    P0, P1 : (6, 6) ndarray
        ``inverse_projection_matrix()`` of the cameras in their local frames.
    px0, px1 : (N, 2) array_like
    R, t : the motion.
    rcond : float

    Returns
    -------
    (N,) ndarray
    """
    J = _sampson_jacobian(P0, P1, px0, px1, R, t, symmetric=False)  # (N, 6), central differences
    J = J / np.maximum(np.linalg.norm(J, axis=0), 1e-300)
    U, sv, _ = np.linalg.svd(J, full_matrices=False)
    U = U[:, sv > rcond * sv.max()]
    return np.einsum("ij,ij->i", U, U)


def _sampson_jacobian(P0: np.ndarray, P1: np.ndarray, px0: ArrayLike, px1: ArrayLike, R: ArrayLike, t: ArrayLike,
                      symmetric: bool) -> np.ndarray:
    """Jacobian (N, 6) of the signed Sampson distances over ``(w, dt)`` (``R <- exp([w]x) R``, ``t <- t + dt``) at
    the motion, by central differences of step 1e-6 (radians and world units)."""
    u1, L0, R, t = _pose_inputs(px0, px1, R, t)
    h = 1e-6
    steps = np.vstack([np.eye(6) * h, -np.eye(6) * h])
    F = _pose_fundamentals(P0, P1, np.stack([_rotation(st[:3]) @ R for st in steps]), t + steps[:, 3:])
    if symmetric:
        u0 = np.asarray(px0, dtype=np.float64)
        r = _symmetric_sampson_batch(F, L0, u0, lift(np.concatenate([u1, np.ones((len(u1), 1))], axis=1)), u1)
    else:
        r = _sampson_batch(F, L0, u1)
    return ((r[:6] - r[6:]) / (2 * h)).T


def pose_covariance(P0: np.ndarray, P1: np.ndarray, px0: ArrayLike, px1: ArrayLike, R: ArrayLike, t: ArrayLike, *,
                    sigma: float | None = None, symmetric: bool = True,
                    gauge: ArrayLike | None = None) -> np.ndarray:
    r"""First-order covariance (6, 6) of the Sampson least-squares motion fitted to the matches.

    With ``J`` (N, 6) the Jacobian of the Sampson distances ``r`` over ``(w, dt)`` at the motion
    (``R <- exp([w]x) R``, ``w`` in radians, ``t <- t + dt`` in world units, as :func:`refine_sampson`):

    * given the pixel noise ``sigma`` (each Sampson distance then has variance ``sigma^2`` to first order: it is
      the distance normalized by its gradient over the noisy pixels), the Gauss-Newton covariance

      .. math:: C = \sigma^2 (J^\top J)^{-1},

      the Cramer-Rao bound of an unbiased estimate when the matches are true ones and the noise Gaussian
      (evaluated at the true motion on the true matches, it is the bound itself);
    * without ``sigma``, the sandwich (Huber-White, HC3) covariance from the matches' own residuals at the motion,

      .. math:: C = (J^\top J)^{-1} \Big(\sum_i \frac{r_i^2}{(1 - h_i)^2} J_i^\top J_i\Big) (J^\top J)^{-1},

      ``h_i`` the leverage of match ``i`` (:func:`sampson_leverage`): no noise model needed, and matches that fit
      worse than the rest (near misses among the inliers, a noise that differs across the image) weigh in by
      their residuals; the leverage term undoes the fit's pull towards each match (with few matches the plain
      residuals are too small).

    ``sqrt(trace C[:3, :3])`` is the rms rotation error (radians) and ``sqrt(trace C[3:, 3:])`` the rms
    translation error. Both are first order: where the cost valley is curved on the scale of the noise (weakly
    determined motions) the true scatter can be larger, and an estimate in a wrong basin is not covered. Directions
    of ``t`` in ``gauge`` (unobservable: an orthographic camera's rays, a rectified pair's common line) are left
    out: ``C`` has no variance along them. A motion that the matches leave undetermined in some other direction
    (a singular ``J^T J``) has infinite entries.

    Parameters
    ----------
    P0, P1 : (6, 6) ndarray
        ``inverse_projection_matrix()`` of the cameras in their local frames.
    px0, px1 : (N, 2) array_like
        The matches the motion was fitted to (``N >= 6``).
    R, t : the motion.
    sigma : float, optional
        Pixel noise standard deviation (in both images with ``symmetric=True``, in image 1 otherwise); None: the
        sandwich estimate from the residuals.
    symmetric : bool
        The symmetric Sampson distances (noise in both images) or those of image 1 (see :func:`refine_sampson`).
    gauge : (M, 3) array_like, optional
        Unit directions (camera 1's frame) along which ``t`` is unobservable.

    Returns
    -------
    (6, 6) ndarray

    Raises
    ------
    ValueError
        ``sigma`` negative or not finite, fewer than 6 matches, or ``px0`` and ``px1`` of different lengths.

    Examples
    --------
    >>> import numpy as np
    >>> from cameras import look_at
    >>> from cameras.epipolar import pose_covariance
    >>> c0 = look_at("two-slit", [0, 0, 0], [0, 0, 5], width=64, height=48)
    >>> c1 = look_at("pencil", [0, 0, 0], [0, 0, 5], width=64, height=48)
    >>> R, t = np.eye(3), np.array([0.3, 0.1, 0.0])
    >>> X = np.random.default_rng(1).uniform([-1, -1, 4], [1, 1, 6], (80, 3))
    >>> C = pose_covariance(c0.inverse_projection_matrix(), c1.inverse_projection_matrix(),
    ...                     c0.project(X), c1.project(X @ R.T + t), R, t, sigma=0.5)
    >>> C.shape, bool(np.all(np.linalg.eigvalsh(C) > 0))
    ((6, 6), True)
    """
    if sigma is not None and (isinstance(sigma, (bool, np.bool_))
                              or not (isinstance(sigma, (int, float, np.floating, np.integer)) and np.isfinite(sigma)
                                      and sigma >= 0)):
        raise ValueError(f"`sigma`: expected a finite number >= 0 (pixels) or None, got {sigma!r}")
    n0, n1 = len(np.asarray(px0)), len(np.asarray(px1))
    if n0 != n1 or n0 < 6:
        raise ValueError(f"`px0`, `px1`: expected two (N, 2) arrays of the same N >= 6, got {n0} and {n1} matches")
    J = _sampson_jacobian(P0, P1, px0, px1, R, t, symmetric)
    B = np.eye(6)
    if gauge is not None:
        G = np.atleast_2d(np.asarray(gauge, dtype=np.float64))
        _, _, vt = np.linalg.svd(G)
        B = np.zeros((6, 6 - len(G)))
        B[:3, :3] = np.eye(3)
        B[3:, 3:] = vt[len(G):].T  # t orthogonal to the gauge directions
    JB = J @ B
    scale = 1.0 / np.maximum(np.linalg.norm(JB, axis=0), 1e-300)  # unit columns: radians and metres differ
    Js = JB * scale
    A = Js.T @ Js
    sv = np.linalg.svd(A, compute_uv=False)
    if not np.all(np.isfinite(A)) or sv[-1] <= 1e-13 * sv[0]:
        C = np.full((6, 6), np.inf)
        if gauge is not None:
            C[3:, 3:] = np.where(np.outer(B[3:, 3:].any(1), B[3:, 3:].any(1)), np.inf, 0.0)
        return C
    Ai = np.linalg.inv(A)
    if sigma is None:
        r = sampson_distances(P0, P1, px0, px1, R, t, symmetric=symmetric)  # their signs square away below
        h = np.einsum("ij,jk,ik->i", Js, Ai, Js)  # leverages
        e = r / np.maximum(1 - h, 1e-3)
        Ai = Ai @ ((Js * e[:, None]).T @ (Js * e[:, None])) @ Ai
    else:
        Ai = float(sigma) ** 2 * Ai
    return B @ (Ai * np.outer(scale, scale)) @ B.T
