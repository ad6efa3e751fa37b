"""Epipolar geometry of linear cameras (Section 5): 6x6 fundamental and <=4x4 essential matrices, residuals,
epipolar curves, trilinear constraints, estimation from correspondences and RANSAC."""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..camera import LinearCamera
from ..errors import CameraError
from ..lines import line_distance, plucker_matrix
from ..projection import lift
from ..standard import standard_lift, standard_lift_jacobian, standard_lines

__all__ = [
    "OMEGA",
    "fundamental_matrix",
    "essential_matrix",
    "EssentialSetup",
    "algebraic_residuals",
    "sampson_residuals",
    "ray_distances",
    "epipolar_conic",
    "epipolar_curve",
    "plucker_primal",
    "trilinear_tensors",
    "trilinear_residuals",
    "lift_matrix",
    "FundamentalModel",
    "EssentialModel",
    "EstimationFailure",
    "CalibratedEssentialModel",
    "ransac",
]

#: The swap ``Omega = [[0, I3], [I3, 0]]``: ``xi^T Omega eta = <xi, eta*>``.
OMEGA = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


def fundamental_matrix(cam0: LinearCamera, cam1: LinearCamera) -> np.ndarray:
    """The 6x6 fundamental matrix ``F = P~0^T Omega P~1`` in homogeneous pixel coordinates (Section 5).

    ``lift(u0) @ F @ lift(u1) = 0`` for pixels ``u = (px, py, 1)`` of one scene point in both images.

    Examples
    --------
    >>> from cameras import look_at
    >>> F = fundamental_matrix(look_at("two-slit", [0, 0, 4], [0, 0, 0], width=32, height=24),
    ...                        look_at("oblique", [1, 0, 4], [0, 0, 0], width=32, height=24))
    >>> F.shape
    (6, 6)
    """
    return cam0.inverse_projection_matrix().T @ OMEGA @ cam1.inverse_projection_matrix()


@dataclass(frozen=True)
class EssentialSetup:
    """The essential matrix of two calibrated cameras with their normalized bases.

    ``E`` is ``k0 x k1`` (3 for a pinhole, 4 otherwise); ``K0``, ``K1`` map pixels to normalized coordinates
    ``u_n = K u``; ``M0``, ``M1`` are the normalized world bases (Prop. 6). The constraint is
    ``standard_lift(kind0, K0 u0) @ E @ standard_lift(kind1, K1 u1) = 0``.
    """

    E: np.ndarray
    K0: np.ndarray
    K1: np.ndarray
    M0: np.ndarray
    M1: np.ndarray
    kind0: str
    kind1: str

    def lifts(self, px0: ArrayLike, px1: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Standard lifts of the normalized coordinates of pixel arrays (N, 2)."""
        u0 = _homog(px0) @ self.K0.T
        u1 = _homog(px1) @ self.K1.T
        return standard_lift(self.kind0, u0), standard_lift(self.kind1, u1)


def essential_matrix(cam0: LinearCamera, cam1: LinearCamera) -> EssentialSetup:
    """Essential matrix ``E = [xi_0..xi_k]^T Omega [xi'_0..xi'_k']`` in normalized coordinates (Section 5).

    3x3 for two pinholes, 3x4 / 4x3 for a pinhole and another kind, 4x4 otherwise; ``k k' - 1`` matches
    (8, 11 or 15) determine it linearly.
    """
    M0, K0 = cam0.normalized()
    M1, K1 = cam1.normalized()
    L0 = standard_lines(cam0.kind, M0)
    L1 = standard_lines(cam1.kind, M1)
    return EssentialSetup(L0.T @ OMEGA @ L1, K0, K1, M0, M1, cam0.kind, cam1.kind)


def _homog(px: ArrayLike) -> np.ndarray:
    p = np.asarray(px, dtype=np.float64)
    if p.shape[-1] == 3:
        return p
    if p.shape[-1] != 2:
        raise CameraError(f"`pixels`: expected shape (N, 2) or (N, 3), got shape {p.shape}")
    return np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1)


def algebraic_residuals(F: ArrayLike, px0: ArrayLike, px1: ArrayLike) -> np.ndarray:
    """``|lift(u0) F lift(u1)| / (|lift(u0)| |F| |lift(u1)|)``: scale-free algebraic residuals, (N,)."""
    F = np.asarray(F, dtype=np.float64)
    a, b = lift(_homog(px0)), lift(_homog(px1))
    r = np.einsum("ni,ij,nj->n", a, F, b)
    return np.abs(r) / (np.linalg.norm(a, axis=1) * np.linalg.norm(F) * np.linalg.norm(b, axis=1))


def _conic_coeffs(F: np.ndarray, px0: np.ndarray) -> np.ndarray:
    """Coefficients ``c`` (N, 6) with ``q(u1) = c . lift(u1)``: the epipolar conic of each pixel of image 0."""
    return lift(_homog(px0)) @ F


def sampson_residuals(F: ArrayLike, px0: ArrayLike, px1: ArrayLike) -> np.ndarray:
    """Geometric residual in pixels: first-order distance of ``u1`` from the epipolar conic of ``u0``.

    ``|q(u1)| / |grad q(u1)|`` with ``q(u1) = lift(u0) F lift(u1)`` as a function of ``(px1, py1)``.
    """
    return np.abs(_signed_sampson(_conic_coeffs(np.asarray(F, dtype=np.float64), px0), px1))


def _signed_sampson(c: np.ndarray, px1: ArrayLike) -> np.ndarray:
    """``q / |grad q|`` at ``px1`` for conics ``q(u1) = c . lift(u1)`` (rows of ``c``)."""
    p = np.asarray(px1, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    # lift(x, y, 1) = (x^2, xy, x, y^2, y, 1)
    q = c[:, 0] * x * x + c[:, 1] * x * y + c[:, 2] * x + c[:, 3] * y * y + c[:, 4] * y + c[:, 5]
    gx = 2 * c[:, 0] * x + c[:, 1] * y + c[:, 2]
    gy = c[:, 1] * x + 2 * c[:, 3] * y + c[:, 4]
    return q / np.maximum(np.hypot(gx, gy), 1e-300)


def ray_distances(cam0: LinearCamera, cam1: LinearCamera, px0: ArrayLike, px1: ArrayLike) -> np.ndarray:
    """3D distance between the rays of corresponding pixels (world units), (N,)."""
    xi0 = cam0.plucker(np.asarray(px0, dtype=np.float64))
    return line_distance(xi0, cam1.plucker(np.asarray(px1, dtype=np.float64)))


def epipolar_conic(F: ArrayLike, px0: ArrayLike) -> np.ndarray:
    """The symmetric 3x3 conic ``C`` in image 1 of a pixel of image 0: ``u1^T C u1 = 0`` (a line pair or a
    line when camera 1 is a pinhole)."""
    c = _conic_coeffs(np.asarray(F, dtype=np.float64), np.atleast_2d(px0))[0]
    return np.array([[c[0], c[1] / 2, c[2] / 2], [c[1] / 2, c[3], c[4] / 2], [c[2] / 2, c[4] / 2, c[5]]])


def epipolar_curve(F: ArrayLike, px0: ArrayLike, width: int, height: int, step: float = 0.5) -> list[np.ndarray]:
    """The epipolar curve in image 1 of pixel ``px0`` of image 0, as polylines ((K, 2) arrays) inside the image.

    The conic is solved for y along columns and for x along rows every ``step`` pixels; the points are
    chained into polylines (a gap of more than ``3 step`` starts a new one).
    """
    C = epipolar_conic(F, px0)
    # (x, y) pairs from y along columns, then (y, x) from x along rows (the conic with x and y swapped)
    pts = _conic_slices(C, width, height, step)
    pts += [(x, y) for y, x in _conic_slices(C[[1, 0, 2]][:, [1, 0, 2]], height, width, step)]
    if not pts:
        return []
    P = np.array(pts)
    # chain by nearest neighbours
    used = np.zeros(len(P), dtype=bool)
    lines = []
    while not used.all():
        i = int(np.argmin(np.where(used, np.inf, P[:, 0] + P[:, 1] * 1e-6)))
        chain = [i]
        used[i] = True
        for direction in (0, 1):
            cur = chain[-1] if direction == 0 else chain[0]
            while True:
                d = np.linalg.norm(P - P[cur], axis=1)
                d[used] = np.inf
                j = int(np.argmin(d))
                if not np.isfinite(d[j]) or d[j] > 3 * step:
                    break
                used[j] = True
                if direction == 0:
                    chain.append(j)
                else:
                    chain.insert(0, j)
                cur = j
        if len(chain) > 1:
            lines.append(P[chain])
    return lines


def _conic_slices(C: np.ndarray, width: float, height: float, step: float) -> list[tuple[float, float]]:
    """Points of the conic ``u^T C u = 0`` on the columns x = 0, step, ..., width, with 0 <= y <= height."""
    pts = []
    for x in np.arange(0.0, width + 1e-9, step):
        # a y^2 + b y + c = 0
        a = C[1, 1]
        b = 2 * (C[0, 1] * x + C[1, 2])
        c = C[0, 0] * x * x + 2 * C[0, 2] * x + C[2, 2]
        pts += [(x, y) for y in _roots(a, b, c) if 0 <= y <= height]
    return pts


def _roots(a: float, b: float, c: float) -> list[float]:
    scale = max(abs(a), abs(b), abs(c), 1e-300)
    if abs(a) <= 1e-12 * scale:
        return [] if abs(b) <= 1e-12 * scale else [-c / b]
    disc = b * b - 4 * a * c
    if disc < 0:
        return []
    s = np.sqrt(disc)
    q = -0.5 * (b + np.copysign(s, b))
    r = [q / a]
    if q != 0:
        r.append(c / q)
    return r


def plucker_primal(xi: ArrayLike) -> np.ndarray:
    """The primal Plücker matrix ``L = a b^T - b a^T`` of the line ``xi = join(a, b)`` (4x4)."""
    d, m = np.asarray(xi, dtype=np.float64)[:3], np.asarray(xi, dtype=np.float64)[3:]
    return np.array([[0, m[2], -m[1], -d[0]], [-m[2], 0, m[0], -d[1]], [m[1], -m[0], 0, -d[2]],
                     [d[0], d[1], d[2], 0.0]])


def trilinear_tensors(cam0: LinearCamera, cam1: LinearCamera, cam2: LinearCamera) -> np.ndarray:
    """Trilinear constraints of three views as 16 tensors on the lifts, shape (16, 6, 6, 6).

    Three lines meet in one point iff ``W(xi2) L(xi1) W(xi0) = 0`` (``W`` the dual Plücker matrix of
    :func:`cameras.lines.plucker_matrix`, ``L`` the primal one): for meeting ``xi0``, ``xi1`` the product
    ``L(xi1) W(xi0)`` carries their common point, which must lie on ``xi2``. Each of the 16 entries is
    trilinear in the Plücker coordinates, hence triquadratic in the pixels (Eq. 7):
    ``T[j] (lift(u0), lift(u1), lift(u2)) = 0``. They span the four independent constraints of the seed.
    """
    E = np.eye(6)
    Wb = np.stack([plucker_matrix(E[a]) for a in range(6)])  # (6, 4, 4), linear in xi
    Lb = np.stack([plucker_primal(E[a]) for a in range(6)])
    T = np.einsum("cij,bjk,akl->ilabc", Wb, Lb, Wb).reshape(16, 6, 6, 6)  # on Plücker coordinates (a, b, c)
    P0, P1, P2 = (c.inverse_projection_matrix() for c in (cam0, cam1, cam2))
    return np.einsum("jabc,ax,by,cz->jxyz", T, P0, P1, P2)


def trilinear_residuals(cam0: LinearCamera, cam1: LinearCamera, cam2: LinearCamera, px0: ArrayLike,
                        px1: ArrayLike, px2: ArrayLike) -> np.ndarray:
    """Largest scale-free trilinear residual per triple of pixels, (N,)."""
    xs = [c.plucker(np.asarray(p, dtype=np.float64)) for c, p in ((cam0, px0), (cam1, px1), (cam2, px2))]
    xs = [x / np.linalg.norm(x, axis=1, keepdims=True) for x in xs]
    out = np.empty(len(xs[0]))
    for i in range(len(out)):
        out[i] = np.abs(plucker_matrix(xs[2][i]) @ plucker_primal(xs[1][i]) @ plucker_matrix(xs[0][i])).max()
    return out


def lift_matrix(T: ArrayLike) -> np.ndarray:
    """The 6x6 ``S`` with ``lift(T u) = S lift(u)`` for a 3x3 ``T`` (Hartley normalization of lifts)."""
    T = np.asarray(T, dtype=np.float64)
    rng = np.random.default_rng(0)
    U = rng.standard_normal((12, 3))
    A = lift(U)
    B = lift(U @ T.T)
    return np.linalg.lstsq(A, B, rcond=None)[0].T


def _hartley(px: np.ndarray) -> np.ndarray:
    """Similarity T (3x3): centroid to 0, mean distance sqrt(2)."""
    c = px.mean(axis=0)
    d = np.mean(np.linalg.norm(px - c, axis=1))
    s = np.sqrt(2) / max(d, 1e-300)
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])


class EstimationFailure:
    """A falsy result of ``from_estimate`` carrying the reason (scikit-image style)."""

    def __init__(self, message: str) -> None:
        self.message = message

    def __bool__(self) -> bool:
        return False

    def __repr__(self) -> str:
        return f"EstimationFailure({self.message!r})"


def _null_vector(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    _, s, vt = np.linalg.svd(A, full_matrices=True)
    return vt[-1], s


@dataclass
class FundamentalModel:
    """A 6x6 fundamental matrix estimated from pixel correspondences (linear, Hartley-normalized).

    Examples
    --------
    >>> import numpy as np
    >>> from cameras import look_at
    >>> c0 = look_at("two-slit", [0, 0, 4], [0, 0, 0], width=64, height=48)
    >>> c1 = look_at("pencil", [1, 0.2, 4], [0, 0, 0], width=64, height=48)
    >>> X = np.random.default_rng(0).uniform([-1, -1, -1], [1, 1, 1], (60, 3))
    >>> model = FundamentalModel.from_estimate(c0.project(X), c1.project(X))
    >>> bool(model), float(model.residuals(c0.project(X), c1.project(X)).max()) < 1e-6
    (True, True)
    """

    F: np.ndarray
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    #: Fewest correspondences for the linear estimate.
    min_samples = 35

    @classmethod
    def from_estimate(cls, px0: ArrayLike, px1: ArrayLike) -> FundamentalModel | EstimationFailure:
        """Linear estimate from >= 35 matches: null vector of ``lift(T0 u0) (x) lift(T1 u1)``."""
        p0 = np.asarray(px0, dtype=np.float64)
        p1 = np.asarray(px1, dtype=np.float64)
        if p0.shape != p1.shape or p0.ndim != 2 or p0.shape[1] != 2:
            return EstimationFailure(f"expected two (N, 2) pixel arrays of the same shape, got {p0.shape} and "
                                     f"{p1.shape}")
        if len(p0) < cls.min_samples:
            return EstimationFailure(f"need at least {cls.min_samples} correspondences, got {len(p0)}")
        T0, T1 = _hartley(p0), _hartley(p1)
        a = lift(_homog(p0) @ T0.T)
        b = lift(_homog(p1) @ T1.T)
        A = np.einsum("ni,nj->nij", a, b).reshape(len(p0), 36)
        f, s = _null_vector(A)
        if len(s) >= 35 and s[34] <= 1e-10 * s[0]:
            return EstimationFailure("degenerate: the linear system has a null space of dimension > 1 (a central "
                                     "camera - pinhole or orthographic - makes the 6x6 F non-unique; use the "
                                     "EssentialModel or a 3x3 F), or the matches are degenerate")
        Fn = f.reshape(6, 6)
        F = lift_matrix(T0).T @ Fn @ lift_matrix(T1)
        return cls(F / np.linalg.norm(F), s)

    def residuals(self, px0: ArrayLike, px1: ArrayLike) -> np.ndarray:
        """Geometric (Sampson) residuals in pixels of image 1."""
        return sampson_residuals(self.F, px0, px1)

    def refine(self, px0: ArrayLike, px1: ArrayLike, max_nfev: int = 200) -> FundamentalModel:
        """Nonlinear refinement: minimize the Sampson distances (pixels of image 1) over the 36 entries of F
        (Hartley-normalized coordinates, Levenberg-Marquardt), starting from this model."""
        from scipy.optimize import least_squares  # heavy: SciPy loads only when an estimator runs

        p0 = np.asarray(px0, dtype=np.float64)
        p1 = np.asarray(px1, dtype=np.float64)
        T0, T1 = _hartley(p0), _hartley(p1)
        S0, S1 = lift_matrix(T0), lift_matrix(T1)
        # F = S0^T Fn S1  <=>  Fn = S0^-T F S1^-1
        Fn = np.linalg.solve(S0.T, self.F) @ np.linalg.inv(S1)
        scale = np.linalg.norm(Fn)

        def f_of(x: np.ndarray) -> np.ndarray:
            return S0.T @ (x.reshape(6, 6) * scale) @ S1

        def res(x: np.ndarray) -> np.ndarray:
            return np.concatenate([_signed_sampson(_conic_coeffs(f_of(x), p0), p1), [np.linalg.norm(x) - 1.0]])

        sol = least_squares(res, (Fn / scale).ravel(), method="lm", max_nfev=max_nfev)
        F = f_of(sol.x)
        return FundamentalModel(F / np.linalg.norm(F), self.singular_values)


@dataclass
class EssentialModel:
    """An essential matrix in normalized coordinates estimated linearly from ``k0 k1 - 1`` matches or more."""

    E: np.ndarray
    kind0: str
    kind1: str

    @staticmethod
    def min_samples_for(kind0: str, kind1: str) -> int:
        k0 = 3 if kind0 == "pinhole" else 4
        k1 = 3 if kind1 == "pinhole" else 4
        return k0 * k1 - 1

    @classmethod
    def from_estimate(cls, un0: ArrayLike, un1: ArrayLike, kind0: str,
                      kind1: str) -> EssentialModel | EstimationFailure:
        """From normalized coordinates ``un = K u`` ((N, 3) arrays) of the two cameras' kinds."""
        a = standard_lift(kind0, np.asarray(un0, dtype=np.float64))
        b = standard_lift(kind1, np.asarray(un1, dtype=np.float64))
        need = cls.min_samples_for(kind0, kind1)
        if len(a) < need:
            return EstimationFailure(f"need at least {need} correspondences for a {kind0}/{kind1} essential "
                                     f"matrix, got {len(a)}")
        a = a / np.linalg.norm(a, axis=1, keepdims=True)
        b = b / np.linalg.norm(b, axis=1, keepdims=True)
        A = np.einsum("ni,nj->nij", a, b).reshape(len(a), -1)
        e, s = _null_vector(A)
        if s.size >= need and s[need - 1] <= 1e-12 * s[0]:
            return EstimationFailure("degenerate configuration: the linear system has a null space of dimension > 1")
        E = e.reshape(a.shape[1], b.shape[1])
        return cls(E / np.linalg.norm(E), kind0, kind1)

    def residuals(self, un0: ArrayLike, un1: ArrayLike) -> np.ndarray:
        """Scale-free algebraic residuals of normalized coordinates."""
        a = standard_lift(self.kind0, np.asarray(un0, dtype=np.float64))
        b = standard_lift(self.kind1, np.asarray(un1, dtype=np.float64))
        r = np.einsum("ni,ij,nj->n", a, self.E, b)
        return np.abs(r) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))


class CalibratedEssentialModel:
    """Essential matrix estimation for two calibrated cameras, on *pixel* matches (RANSAC-ready).

    ``CalibratedEssentialModel.for_cameras(cam0, cam1)`` returns a class whose ``from_estimate(px0, px1)``
    maps pixels to normalized coordinates with the cameras' ``K`` and fits :class:`EssentialModel`, and whose
    ``residuals(px0, px1)`` are Sampson distances in pixels of image 1 (``k k' - 1`` samples per fit).
    """

    def __init__(self, E: np.ndarray, K0: np.ndarray, K1: np.ndarray, kind0: str, kind1: str) -> None:
        self.E, self.K0, self.K1, self.kind0, self.kind1 = E, K0, K1, kind0, kind1

    @classmethod
    def for_cameras(cls, cam0: LinearCamera, cam1: LinearCamera) -> Any:
        _, K0 = cam0.normalized()
        _, K1 = cam1.normalized()
        kind0, kind1 = cam0.kind, cam1.kind

        class Bound(cls):
            min_samples = EssentialModel.min_samples_for(kind0, kind1)

            @classmethod
            def from_estimate(klass, px0: ArrayLike, px1: ArrayLike) -> Any:
                m = EssentialModel.from_estimate(_homog(px0) @ K0.T, _homog(px1) @ K1.T, kind0, kind1)
                return klass(m.E, K0, K1, kind0, kind1) if m else m

        return Bound

    def residuals(self, px0: ArrayLike, px1: ArrayLike) -> np.ndarray:
        un0 = _homog(px0) @ self.K0.T
        un1 = _homog(px1) @ self.K1.T
        a = standard_lift(self.kind0, un0) @ self.E  # (N, k1)
        q = np.einsum("nj,nj->n", a, standard_lift(self.kind1, un1))
        J = standard_lift_jacobian(self.kind1, un1)  # (N, k1, 3)
        g = np.einsum("nj,njk,kl->nl", a, J, self.K1[:, :2])
        return np.abs(q) / np.maximum(np.linalg.norm(g, axis=1), 1e-300)


def _trials_needed(w: float, min_samples: int, stop_probability: float, cap: int) -> int:
    """``ceil(log(1 - p) / log(1 - w^k))`` samples, at most ``cap``: the adaptive RANSAC count.

    ``log1p(-w^k)`` keeps its value where ``1 - w^k`` rounds to 1 (``w^k < 1e-16``: a best sample with a
    handful of inliers among hundreds of matches), where ``log(1 - w^k)`` was 0 and the count ``inf``.
    """
    denom = np.log1p(-(w ** min_samples))
    if not denom < 0:  # w^k below the smallest double or w = 0: no finite count
        return cap
    return int(min(np.ceil(np.log1p(-stop_probability) / denom), cap))


def ransac(model_class: Any, data: tuple[np.ndarray, ...], *, min_samples: int, residual_threshold: float,
           max_trials: int = 1000, rng: Any = 0, fit: Callable | None = None,
           stop_probability: float = 0.999, refit: Callable | None = None,
           local: Callable | None = None, local_top: int = 1, score: str = "count",
           min_trials: int = 0) -> tuple[Any, np.ndarray]:
    """RANSAC for any model with ``from_estimate(*data)`` and ``residuals(*data)`` (scikit-image protocol).

    Returns the model refitted on the largest consensus set and the inlier mask; the model is an
    :class:`EstimationFailure` when no sample gave one. Sampling stops adaptively once
    ``log(1 - stop_probability) / log(1 - w^min_samples)`` samples were drawn (``w`` the best inlier ratio).

    Parameters
    ----------
    model_class : class or callable
        ``model_class.from_estimate(*subset)`` -> model (falsy on failure); ``fit`` overrides it.
    data : tuple of (N, ...) arrays
    min_samples : int
    residual_threshold : float
    refit : callable, optional
        ``refit(best_sample_model, *inlier_data)`` -> model for the final fit (default: ``fit`` or
        ``from_estimate`` on the inliers), e.g. a local refinement started at the best sample's model.
    local : callable, optional
        Local optimization (LO-RANSAC): ``local(model, *data)`` -> model, called whenever a sample scores
        better than all but ``local_top - 1`` samples before it; the optimized model replaces the sample's
        when it scores at least as well, the best model overall is kept, and the adaptive stopping uses its
        inlier count.
    local_top : int
        See ``local`` (1: the classical trigger; more optimizes more candidates, for ill-conditioned
        problems whose samples are rough).
    min_trials : int
        Draw at least this many samples (when not every all-inlier sample gives a good model, e.g. a local
        minimal solver, the adaptive count is optimistic).
    score : {"count", "msac"}
        Rank models by their inlier count, or by the truncated quadratic cost ``sum(min(r^2, thr^2))``
        (MSAC: of two models with as many inliers, the one that fits them better wins).
    """
    rng = np.random.default_rng(rng)
    n = len(data[0])
    if n < min_samples:
        return EstimationFailure(f"need at least {min_samples} correspondences, got {n}"), np.zeros(n, bool)
    if score not in ("count", "msac"):
        raise ValueError(f"`score`: expected 'count' or 'msac', got {score!r}")
    est = fit or model_class.from_estimate
    thr2 = residual_threshold ** 2

    def evaluate(m: Any) -> tuple[np.ndarray, float]:
        r = m.residuals(*data)
        mask = r < residual_threshold
        if score == "count":
            return mask, float(mask.sum())
        return mask, -float(np.sum(np.minimum(np.where(mask, r, residual_threshold) ** 2, thr2)))

    best_mask, best_score, best_model = None, -np.inf, None
    raw_top: list[float] = []  # min-heap of the best sample scores (LO trigger)
    trials = 0
    needed = max_trials
    while trials < min(max_trials, max(needed, min_trials)):
        trials += 1
        idx = rng.choice(n, min_samples, replace=False)
        model = est(*(d[idx] for d in data))
        if not model:
            continue
        mask, sc = evaluate(model)
        if local is not None and (len(raw_top) < local_top or sc > raw_top[0]):
            # LO-RANSAC: optimize every sample among the `local_top` best *samples* so far, keep the best optimum
            heapq.heappush(raw_top, sc)
            if len(raw_top) > local_top:
                heapq.heappop(raw_top)
            lo = local(model, *data)
            if lo:
                lo_mask, lo_sc = evaluate(lo)
                if lo_sc >= sc:
                    model, mask, sc = lo, lo_mask, lo_sc
        if sc > best_score:
            best_mask, best_score, best_model = mask, sc, model
            w = int(mask.sum()) / n
            if 0 < w < 1:
                needed = _trials_needed(w, min_samples, stop_probability, max_trials)
            elif w == 1:
                needed = trials
    if best_mask is None:
        return EstimationFailure(f"no sample of {min_samples} gave a model in {trials} trials"), np.zeros(n, bool)
    subset = tuple(d[best_mask] for d in data)
    model = refit(best_model, *subset) if refit is not None else est(*subset)
    if not model:
        return model, best_mask
    return model, model.residuals(*data) < residual_threshold
