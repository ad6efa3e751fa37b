"""Rectification of stereo pairs whose epipolar surfaces are doubly ruled quadrics, by resampling through a plane."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from .._validate import is_number
from ..camera import LinearCamera
from ..errors import CameraError
from .stereo import stereo_compatible

__all__ = ["QuadricRectification", "rectify_quadrics"]

_IU = np.triu_indices(4)
_W10 = np.where(_IU[0] == _IU[1], 1.0, 2.0)


def _rows10(Xh: np.ndarray) -> np.ndarray:
    """(N, 4) homogeneous points -> (N, 10) rows ``r`` with ``r . q = X^T Q X`` (``q`` the upper triangle)."""
    return (Xh[:, :, None] * Xh[:, None, :])[:, _IU[0], _IU[1]] * _W10


def _sym(q: np.ndarray) -> np.ndarray:
    Q = np.zeros((4, 4))
    Q[_IU] = q
    return Q + Q.T - np.diag(np.diag(Q))


def _check_camera(name: str, cam: object) -> LinearCamera:
    if not isinstance(cam, LinearCamera):
        raise TypeError(f"`{name}`: expected a cameras.LinearCamera, got {type(cam).__name__} {cam!r}"[:200])
    return cam


@dataclass(frozen=True)
class QuadricRectification:
    """A resampled rectification of a pair whose epipolar surfaces are a pencil of doubly ruled quadrics.

    Every rectified pixel ``(col, row)`` of both views is a point ``P(col, row)`` of one reference plane ``Pi``:
    view ``k`` shows there what camera ``k`` sees along its ray through ``P``
    (:meth:`source_pixels` gives the pixel of camera ``k`` to resample). Rows are the quadrics ``Q(theta)``
    of the pencil (``X^T (cos g A - sin g B) X = 0``), evenly spaced in ``g``: row ``y`` is the quadric
    ``g = g_top + y dg``; the column of a point ``P`` of ``Pi`` is ``(P - c) . e_c`` in steps of ``ds`` from
    ``s_left``. The two rays of a scene point ``X`` lie on the
    quadric through ``X`` (the pair's epipolar surface), so they meet ``Pi`` on the same row: corresponding
    pixels share their row exactly (to float64 rounding), and the disparity ``x0 - x1`` is zero on ``Pi``.

    Attributes
    ----------
    cam0, cam1 : LinearCamera
        The original views.
    width, height : int
        Size of the rectified images.
    centre, normal, e_c, e_n : (3,) ndarray
        ``Pi``'s point ``c``, unit normal and unit in-plane directions of columns and of the transverse line.
    s_left, ds, g_top, dg : float
        Column and row coordinates: pixel ``(x, y)`` (continuous, pixel ``(i, j)`` covers ``[i, i+1) x
        [j, j+1)``) is ``s = s_left + x ds`` along ``e_c`` and the quadric ``g = g_top + y dg``.
    w_top, dw : float
        The view's extent across the rows on ``Pi`` (along ``e_n``): of the two points where a row's quadric
        crosses a column's line, the one camera 0 sees is the pixel's (if both or neither: the one nearer
        ``w_top + y dw``).
    A, B : (4, 4) ndarray
        The pencil of quadrics, in the frame ``(X - origin) / scale`` (homogeneous); ``mu`` rotates it so that
        the view's quadrics have angles ``g`` near ``mu / 2``.
    origin, scale, mu : see ``A``.
    """

    cam0: LinearCamera
    cam1: LinearCamera
    width: int
    height: int
    centre: np.ndarray
    normal: np.ndarray
    e_c: np.ndarray
    e_n: np.ndarray
    s_left: float
    ds: float
    g_top: float
    dg: float
    w_top: float
    dw: float
    A: np.ndarray
    B: np.ndarray
    origin: np.ndarray
    scale: float
    mu: float

    # ------------------------------------------------------------------ the pencil
    def _h(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
        return np.concatenate([(X - self.origin) / self.scale, np.ones((len(X), 1))], axis=1)

    def quadric_angle(self, points: ArrayLike) -> np.ndarray:
        """The angle ``g`` in ``(mu/2 - pi/2, mu/2 + pi/2]`` of the quadric of the pencil through each point.

        ``g`` solves ``qA cos g = qB sin g`` (``qA = X^T A X``, ``qB = X^T B X``); it is defined modulo ``pi``
        (``g`` and ``g + pi`` name one quadric), so it is taken in the half-turn centred on the view's ``mu / 2``.

        Parameters
        ----------
        points : (N, 3) array_like
        """
        Xh = self._h(points)
        qa = np.einsum("ni,ij,nj->n", Xh, self.A, Xh)
        qb = np.einsum("ni,ij,nj->n", Xh, self.B, Xh)
        z = (qb + 1j * qa) ** 2 * np.exp(-1j * self.mu)
        return 0.5 * np.angle(z) + 0.5 * self.mu

    def _Q(self, g: np.ndarray) -> np.ndarray:
        g = np.asarray(g, dtype=np.float64)
        return np.cos(g)[..., None, None] * self.A - np.sin(g)[..., None, None] * self.B

    def _roots(self, g: np.ndarray, base: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For each ``i``: the two ``w`` with ``base_i + w step`` on the quadric ``g_i`` (NaN where none)."""
        Q = self._Q(g)
        X0 = self._h(base)
        E = np.concatenate([np.broadcast_to(step, base.shape) / self.scale, np.zeros((len(base), 1))], axis=1)
        a = np.einsum("ni,nij,nj->n", E, Q, E)
        b = np.einsum("ni,nij,nj->n", E, Q, X0)
        c = np.einsum("ni,nij,nj->n", X0, Q, X0)
        disc = b * b - a * c
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        q = -(b + np.copysign(sq, b))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(a != 0, q / a, np.where(b != 0, -c / (2 * b), np.nan))
            r2 = np.where(q != 0, c / q, np.nan)
        return r1, r2

    def _root(self, g: np.ndarray, base: np.ndarray, step: np.ndarray, near: np.ndarray,
              seen: LinearCamera | None = None) -> np.ndarray:
        """The root of :meth:`_roots` whose point ``seen`` sees in its image (when one does and the other not),
        else the one nearer ``near``."""
        r1, r2 = self._roots(g, base, step)
        pick = np.where(np.isnan(r2) | (np.abs(r1 - near) <= np.abs(r2 - near)), r1, r2)
        if seen is not None:
            in1 = seen.in_image(seen.project(base + np.nan_to_num(r1)[:, None] * step)) & np.isfinite(r1)
            in2 = seen.in_image(seen.project(base + np.nan_to_num(r2)[:, None] * step)) & np.isfinite(r2)
            pick = np.where(in1 & ~in2, r1, np.where(in2 & ~in1, r2, pick))
        return np.where(np.isnan(r1), r2, pick)

    # ------------------------------------------------------------------ the map
    def row_angles(self, rows: ArrayLike) -> np.ndarray:
        """The quadric angle ``g = g_top + y dg`` of continuous row coordinates."""
        return self.g_top + np.asarray(rows, dtype=np.float64).ravel() * self.dg

    def plane_points(self, pixels: ArrayLike) -> np.ndarray:
        """The points ``P`` of ``Pi`` of rectified continuous pixel coordinates ``(x, y)``, (N, 2) -> (N, 3).

        ``P = c + s e_c + w e_n`` with ``s = s_left + x ds`` and ``w`` the root of the row's quadric (a quadratic
        in ``w``) whose point camera 0 sees in its image (when just one is), else the one nearer ``w_top + y dw``;
        NaN where the row's quadric does not cross that column line.
        """
        p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        s = self.s_left + p[:, 0] * self.ds
        wy = self.w_top + p[:, 1] * self.dw
        g = self.row_angles(p[:, 1])
        base = self.centre + s[:, None] * self.e_c
        w = self._root(g, base, self.e_n, wy, seen=self.cam0)
        return base + w[:, None] * self.e_n

    def source_pixels(self, view: int, pixels: ArrayLike) -> np.ndarray:
        """Pixels of camera ``view`` (0 or 1) seen at rectified pixels: ``cam_view.project(P(x, y))``, (N, 2)."""
        cam = self._cam(view)
        return cam.project(self.plane_points(pixels))

    def rays(self, view: int, pixels: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The rays (origin on camera ``view``'s retina, unit direction) of rectified pixels of that view."""
        cam = self._cam(view)
        return cam.rays(self.source_pixels(view, pixels))

    def rectified_coordinates(self, view: int, points: ArrayLike) -> np.ndarray:
        """Continuous rectified pixel coordinates ``(x, y)`` of scene points in view ``view``, (N, 3) -> (N, 2).

        The ray of camera ``view`` through ``X`` meets ``Pi`` at ``P``; ``x = ((P - c) . e_c - s_left) / ds`` and
        ``y = (g(P) - g_top) / dg``, ``g(P)`` the quadric through ``P``. Both views give one ``y`` for a scene point
        (the quadric through it).
        """
        cam = self._cam(view)
        X = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        o, d = cam.rays(cam.project(X))
        den = d @ self.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((self.centre - o) @ self.normal) / den
        P = o + t[:, None] * d
        x = ((P - self.centre) @ self.e_c - self.s_left) / self.ds
        y = (self.quadric_angle(P) - self.g_top) / self.dg
        return np.stack([x, y], axis=1)

    def triangulate(self, pixels: ArrayLike, disparity: ArrayLike) -> np.ndarray:
        """Scene points of view-0 rectified pixels ``(x, y)`` with disparity ``x0 - x1``, (N, 3).

        The two rays (camera 0 through ``P(x, y)``, camera 1 through the point of row ``y``'s conic at column
        ``x - d`` on ``P(x, y)``'s branch) lie on one quadric of the pencil and belong to its two reguli, so they
        meet; the point returned is the midpoint of their common perpendicular (their meeting point up to
        rounding).
        """
        p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        d = np.asarray(disparity, dtype=np.float64).ravel()
        P0 = self.plane_points(p)
        # view 1's point: on the same row's conic, at column x - d, the crossing nearer P0 (the same branch)
        base = self.centre + (self.s_left + (p[:, 0] - d) * self.ds)[:, None] * self.e_c
        w = self._root(self.row_angles(p[:, 1]), base, self.e_n, (P0 - self.centre) @ self.e_n)
        P1 = base + w[:, None] * self.e_n
        o0, d0 = self.cam0.rays(self.cam0.project(P0))
        o1, d1 = self.cam1.rays(self.cam1.project(P1))
        w0 = o0 - o1
        a, b, c = np.sum(d0 * d0, 1), np.sum(d0 * d1, 1), np.sum(d1 * d1, 1)
        e, f = np.sum(d0 * w0, 1), np.sum(d1 * w0, 1)
        den = a * c - b * b
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (b * f - c * e) / den
            t1 = (a * f - b * e) / den
        return 0.5 * ((o0 + t0[:, None] * d0) + (o1 + t1[:, None] * d1))

    def _cam(self, view: int) -> LinearCamera:
        if view not in (0, 1) or isinstance(view, bool):
            raise CameraError(f"`view`: expected 0 or 1, got {view!r}")
        return self.cam0 if view == 0 else self.cam1

    def depth_from_disparity(self, pixels: ArrayLike, disparity: ArrayLike) -> np.ndarray:
        """Distance along camera 0's ray from its retina to the scene point of view-0 rectified pixels ``(x, y)``
        with disparity ``x0 - x1``, (N,): ``|triangulate(p, d) - o0|`` with ``o0`` the ray's origin on camera 0's
        retina (NaN where a pixel has no ray)."""
        p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        o0, _ = self.rays(0, p)
        return np.linalg.norm(self.triangulate(p, disparity) - o0, axis=1)

    @property
    def plane_depth(self) -> float:
        """Distance of ``Pi`` from camera 0's retina centre along its central ray (``rectify_quadrics``' depth)."""
        o, _ = self.cam0.rays(np.array([[0.5 * self.cam0.width, 0.5 * self.cam0.height]]))
        return float(abs((self.centre - o[0]) @ self.normal))

    @classmethod
    def from_dict(cls, d: dict, cam0: LinearCamera, cam1: LinearCamera) -> QuadricRectification:
        """The rectification :meth:`to_dict` described, for its two cameras (a dataset's ``rectification.json`` and
        ``cam0.json``, ``cam1.json``).

        Raises
        ------
        CameraError
            A key is missing or a value has the wrong shape.
        """
        cam0 = _check_camera("cam0", cam0)
        cam1 = _check_camera("cam1", cam1)
        try:
            vec = {k: np.asarray(d[k], dtype=np.float64).reshape(3) for k in ("centre", "normal", "e_c", "e_n",
                                                                            "origin")}
            mat = {k: np.asarray(d[k], dtype=np.float64).reshape(4, 4) for k in ("A", "B")}
            num = {k: float(d[k]) for k in ("s_left", "ds", "g_top", "dg", "w_top", "dw", "scale", "mu")}
            size = {k: int(d[k]) for k in ("width", "height")}
        except (KeyError, TypeError, ValueError) as e:
            raise CameraError(f"`d`: not a QuadricRectification description ({type(e).__name__}: {e})") from None
        return cls(cam0=cam0, cam1=cam1, **size, **vec, **mat, **num)

    def to_dict(self) -> dict:
        """JSON-ready description (for a dataset manifest): the plane, the coordinates and the pencil."""
        return {"method": "resampled through a plane (quadric family)", "width": self.width, "height": self.height,
                "centre": self.centre.tolist(), "normal": self.normal.tolist(), "e_c": self.e_c.tolist(),
                "e_n": self.e_n.tolist(), "s_left": self.s_left, "ds": self.ds, "g_top": self.g_top, "dg": self.dg,
                "w_top": self.w_top,
                "dw": self.dw, "A": self.A.tolist(), "B": self.B.tolist(), "origin": self.origin.tolist(),
                "scale": self.scale, "mu": self.mu}


# ---------------------------------------------------------------------------------------------- construction
def _ray_points(cam: LinearCamera, px: np.ndarray, t: np.ndarray) -> np.ndarray:
    o, d = cam.rays(px)
    return o[:, None, :] + t[None, :, None] * d[:, None, :]


def _pencil(cam0: LinearCamera, cam1: LinearCamera, depth: float, origin: np.ndarray, scale: float
            ) -> tuple[np.ndarray, np.ndarray, float]:
    """The pencil ``(A, B)`` (frame coordinates) of the pair's epipolar quadrics, and the fit's rank gap."""
    def h(X: np.ndarray) -> np.ndarray:
        return np.concatenate([(X - origin) / scale, np.ones((len(X), 1))], axis=1)

    ts = depth * np.array([0.2, 0.6, 1.0, 1.6, 2.4])
    quads = []
    for fx, fy in ((0.31, 0.67), (0.77, 0.23), (0.52, 0.41), (0.13, 0.88), (0.66, 0.71), (0.45, 0.12),
                   (0.9, 0.55), (0.2, 0.35)):
        px = np.array([[fx * cam0.width, fy * cam0.height]])
        Y = _ray_points(cam0, px, ts)[0]          # points of one ray of camera 0 ...
        lines = [Y]
        for j in (0, 2, 4):                       # ... and the rays of camera 1 through three of them
            o1, d1 = cam1.rays(cam1.project(Y[j:j + 1]))
            lines.append(Y[j] + (ts - depth)[:, None] * d1)
        pts = np.concatenate(lines)
        M = _rows10(h(pts))
        M /= np.linalg.norm(M, axis=1, keepdims=True)
        _, s, vt = np.linalg.svd(M)
        if s[-1] > 1e-6 * s[-2]:
            raise CameraError("the rays of camera 1 through a ray of camera 0 lie on no single quadric "
                              f"(singular values {s[-2]:.2g}, {s[-1]:.2g}): not a quadric family")
        quads.append(vt[-1])
    _, s, vt = np.linalg.svd(np.array(quads))
    return _sym(vt[0]), _sym(vt[1]), float(s[2] / s[1])


def rectify_quadrics(cam0: LinearCamera, cam1: LinearCamera, *, depth: float, width: int | None = None,
                     height: int | None = None, margin: float = 0.0) -> QuadricRectification:
    """Rectify a pair whose epipolar surfaces are doubly ruled quadrics by resampling through a plane.

    :func:`~cameras.epipolar.stereo_compatible` says ``family="quadrics"`` for such pairs (two two-slit cameras
    whose slits form a skew quadrilateral, Pajdla's oblique pairs): no plane retina turns their surfaces into
    rows, so no linear camera is a rectified view. Instead both views are resampled on one plane ``Pi`` normal
    to camera 0's central ray at distance ``depth`` from its retina centre. Rows are the quadrics of the pencil
    ``X^T (cos g A - sin g B) X = 0`` that holds the epipolar surfaces (fitted from the cameras: for eight rays
    ``xi`` of camera 0, the quadric through ``xi`` and the rays of camera 1 through three of its points; the eight
    quadrics span the pencil); columns are positions on ``Pi`` along ``e_c``, the direction of the row conic
    ``Q(g) ^ Pi`` at ``Pi``'s centre. Corresponding pixels share their row exactly, and a point on ``Pi`` has
    disparity 0; the columns are oriented so that points between the retinas and ``Pi`` have positive disparity
    ``x0 - x1`` (put ``Pi`` behind the scene for disparities of one sign, as stereo matchers expect).

    Parameters
    ----------
    cam0, cam1 : LinearCamera
        A quadric-family pair.
    depth : float
        Distance of ``Pi`` from camera 0's retina centre along its central ray (world units, > 0).
    width, height : int, optional
        Size of the rectified images (default: camera 0's).
    margin : float, optional
        Extra border, as a fraction of the size, around the part of ``Pi`` that camera 0's image covers.

    Returns
    -------
    QuadricRectification

    Raises
    ------
    TypeError
        ``cam0`` or ``cam1`` is not a :class:`cameras.LinearCamera`.
    CameraError
        The pair is not a quadric family (a pencil-of-planes pair is rectified by :func:`~cameras.epipolar.rectify`
        with linear cameras), ``depth`` is not a positive finite number, a size is not a positive integer, or the
        view's conics on ``Pi`` are not graphs along ``e_c`` (a row would cross a column twice inside the view:
        checked on 17 x 17 points of camera 0's view). The columns are positions along one direction of ``Pi``, so
        this rectification serves pairs whose conics bend gently across the view (Pajdla-like oblique pairs with
        the twist axis outside the view); a skew quadrilateral of slits seen head-on folds and is refused.

    Examples
    --------
    >>> import numpy as np, cameras
    >>> from cameras.epipolar.quadric import rectify_quadrics
    >>> S = np.array([[0.0, -1.0], [1.0, 0.0]]); J0 = np.zeros((4, 4)); J1 = np.zeros((4, 4))
    >>> J0[:2, :2] = J0[2:, 2:] = S; J1[:2, :2], J1[2:, 2:] = S, -S
    >>> r0 = cameras.look_at_retina([1.5, 0, 0.0], [1.5, 0, 1.0], [0, 1, 0], 0.6, 64, 48)
    >>> r1 = cameras.look_at_retina([1.5, 0.2, 0.0], [1.5, 0.2, 1.0], [0, 1, 0], 0.6, 64, 48)
    >>> c0 = cameras.from_map(J0, retina=r0, width=64, height=48)
    >>> c1 = cameras.from_map(J1, retina=r1, width=64, height=48)
    >>> rect = rectify_quadrics(c0, c1, depth=3.0)
    >>> X = np.array([[1.4, 0.1, 2.0]])
    >>> y0, y1 = rect.rectified_coordinates(0, X)[0, 1], rect.rectified_coordinates(1, X)[0, 1]
    >>> bool(abs(y0 - y1) < 1e-9)
    True
    """
    cam0 = _check_camera("cam0", cam0)
    cam1 = _check_camera("cam1", cam1)
    if not is_number(depth) or not np.isfinite(depth) or depth <= 0:
        raise CameraError(f"`depth`: expected a positive distance in world units, got {depth!r}")
    W = cam0.width if width is None else width
    H = cam0.height if height is None else height
    for name, v in (("width", W), ("height", H)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
            raise CameraError(f"`{name}`: expected a positive number of pixels, got {v!r}")
    if not isinstance(margin, (int, float)) or not 0 <= margin < 1:
        raise CameraError(f"`margin`: expected a fraction in [0, 1), got {margin!r}")
    comp = stereo_compatible(cam0, cam1)
    if not comp or comp.family != "quadrics":
        why = ("its epipolar surfaces are planes: rectify it with cameras.epipolar.rectify (linear cameras)"
               if comp.family == "planes" else comp.reason)
        raise CameraError(f"not a quadric-family pair ({comp.case}): {why}")

    # the plane: normal to camera 0's central ray, ``depth`` from its retina centre
    mid = np.array([[0.5 * cam0.width, 0.5 * cam0.height]])
    o, d = cam0.rays(mid)
    o, d = o[0], d[0]
    centre = o + depth * d
    normal = d / np.linalg.norm(d)
    origin = 0.5 * (centre + o)
    scale = float(max(depth, np.linalg.norm(cam0.ex) * cam0.width, np.linalg.norm(cam0.ey) * cam0.height))
    try:
        A, B, gap = _pencil(cam0, cam1, float(depth), origin, scale)
    except CameraError as e:  # the pair is a quadric family (checked): at this depth the fit is ill-conditioned
        raise CameraError(f"`depth`: {depth!r} is too far from the cameras' scale to fit their pencil of quadrics "
                          f"({e}); choose a depth within the scene") from None
    if gap > 1e-6:
        raise CameraError(f"`depth`: at {depth!r} the fitted epipolar quadrics do not form a pencil (third singular "
                          f"value {gap:.2g} of the second: an ill-conditioned fit); choose a depth within the scene")

    # the view's part of the plane: camera 0's border rays met with it
    n = 9
    fx = np.linspace(0, 1, n)
    border = np.concatenate([np.stack([fx * cam0.width, np.zeros(n)], 1),
                             np.stack([fx * cam0.width, np.full(n, cam0.height)], 1),
                             np.stack([np.zeros(n), fx * cam0.height], 1),
                             np.stack([np.full(n, cam0.width), fx * cam0.height], 1)])
    grid = np.stack(np.meshgrid(fx * cam0.width, fx * cam0.height), -1).reshape(-1, 2)
    ob, db = cam0.rays(np.concatenate([border, grid]))
    tb = ((centre - ob) @ normal) / (db @ normal)
    if np.any(~np.isfinite(tb)) or np.any(tb <= 0):
        raise CameraError(f"`depth`: camera 0's rays do not all reach the plane at depth {depth!r}")
    Pb = ob + tb[:, None] * db

    # the rotation ``mu`` of the pencil: the view's quadric angles centred (doubled angles, circular mean)
    # (``tmp``: unit coordinates, filled in below as they are found; the last ``replace`` is the result)
    tmp = QuadricRectification(cam0, cam1, int(W), int(H), centre, normal, normal, normal, 0.0, 1.0, 0.0, 1.0, 0.0,
                               1.0, A, B, origin, scale, 0.0)
    g = tmp.quadric_angle(Pb)
    tmp = replace(tmp, mu=float(np.angle(np.mean(np.exp(2j * g)))))
    # the directions: e_n along the in-plane gradient of the centre's quadric, e_c along its conic
    gc = tmp.quadric_angle(centre[None])[0]
    grad = (tmp._Q(gc) @ tmp._h(centre[None])[0])[:3]
    e_n = grad - (grad @ normal) * normal
    if np.linalg.norm(e_n) <= 1e-12 * np.linalg.norm(grad):
        raise CameraError("the quadric through the plane's centre touches the plane there: choose another `depth`")
    e_n /= np.linalg.norm(e_n)
    if e_n @ cam0.ey < 0:  # across the rows the way camera 0's rows run (its image's down): the picture upright
        e_n = -e_n
    e_c = np.cross(normal, e_n)
    # orientation: a point between camera 0 and the plane has positive disparity x0 - x1
    Xn = o + 0.5 * depth * d
    for cam_probe in (cam0, cam1):
        if not np.all(np.isfinite(cam_probe.project(Xn[None]))):
            raise CameraError("the probe point halfway to the plane is not seen by both cameras")
    tmp = replace(tmp, e_c=e_c, e_n=e_n)
    x0, x1 = tmp.rectified_coordinates(0, Xn[None])[0, 0], tmp.rectified_coordinates(1, Xn[None])[0, 0]
    if x0 - x1 < 0:
        tmp = replace(tmp, e_c=-e_c)
    # rows: the quadric angle over camera 0's view; columns: s along e_c; the view's w range for the roots
    sg = tmp.rectified_coordinates(0, Pb)
    if not np.all(np.isfinite(sg)):
        raise CameraError("camera 0's view meets the pencil's base curve on the plane (no quadric angle there): "
                          "choose another `depth`")
    w = (Pb - centre) @ e_n
    s0, s1 = float(sg[:, 0].min()), float(sg[:, 0].max())
    g0, g1 = float(sg[:, 1].min()), float(sg[:, 1].max())
    w0, w1 = float(w.min()), float(w.max())
    if not (g1 - g0 > 1e-12 and s1 - s0 > 1e-12 * scale):
        raise CameraError("camera 0's view covers no extent of rows or columns on the plane: choose another `depth`")
    ps, pg, pw = margin * (s1 - s0), margin * (g1 - g0), margin * (w1 - w0)
    s0, s1, g0, g1, w0, w1 = s0 - ps, s1 + ps, g0 - pg, g1 + pg, w0 - pw, w1 + pw
    # rows run the way w runs (the picture is not flipped): the angle at the top is the one of the smallest w
    if np.corrcoef(w, sg[:, 1])[0, 1] < 0:
        g0, g1 = g1, g0
    rect = replace(tmp, s_left=s0, ds=(s1 - s0) / W, g_top=g0, dg=(g1 - g0) / H, w_top=w0, dw=(w1 - w0) / H)
    # one rectified pixel per point of camera 0's view: a row's conic crossing a column's line twice inside the
    # view would give two points one pixel (the columns fold)
    fx = (np.arange(17) + 0.5) / 17
    gp = np.stack(np.meshgrid(fx * cam0.width, fx * cam0.height), -1).reshape(-1, 2)
    og, dg_ = cam0.rays(gp)
    Pg = og + (((centre - og) @ normal) / (dg_ @ normal))[:, None] * dg_
    back = rect.plane_points(rect.rectified_coordinates(0, Pg))
    miss = np.linalg.norm(back - Pg, axis=1) > 1e-6 * scale
    if np.any(~np.isfinite(back).all(1) | miss):
        raise CameraError(f"the columns fold: on {int(np.sum(miss | ~np.isfinite(back).all(1)))} of {len(Pg)} "
                          "sampled points of camera 0's view the row's conic crosses the column's line twice "
                          "inside the view (the conics are not graphs along one direction of the plane): choose "
                          "another `depth` or a narrower view")
    return rect
