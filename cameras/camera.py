"""`LinearCamera`: an admissible map and a retina frame; direct and inverse projection, normalized coordinates."""

from __future__ import annotations

import json
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_float_array, as_positive_int, as_vector
from .admissible import DEFAULT_RTOL, Classification, classify
from .errors import CameraError, NotAdmissibleError
from .lines import homogeneous, join, meet_plane
from .projection import inverse_projection_matrix

__all__ = ["LinearCamera", "CAMERA_TYPES"]

#: Values of ``LinearCamera.type``: the four kinds, with the two special cases at infinity.
CAMERA_TYPES = ("pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique")

#: Points per block in the vectorized kernels (keeps the temporaries in cache).
_CHUNK = 1 << 14
_RAY_CHUNK = 1 << 13


class LinearCamera:
    """A linear camera in canonical form: admissible map ``A`` and a retina frame.

    The retina point of continuous pixel coordinates ``(px, py)`` is ``o + px ex + py ey``; pixel
    ``(i, j)`` covers ``[i, i+1) x [j, j+1)``. Rays start on the retina and leave it on the side of
    ``n = ex x ey``. In homogeneous pixel coordinates ``u = (px, py, 1)`` the retina basis is
    ``Y = [ex, ey, o]`` (4x3, w last).

    Parameters
    ----------
    map : (4, 4) array_like
        Admissible map in world coordinates (w last); any ``sA + tI`` gives the same camera.
    retina_origin : (3,) array_like
        World position of the image's top-left corner.
    ex, ey : (3,) array_like
        World step of one pixel along a row and down a column.
    width, height : int
        Image size in pixels.
    rtol : float, optional
        Tolerance of the classification (see :func:`cameras.classify`).
    map_eps : float, optional
        Relative rounding of the map's entries (default float64's; ``2**-24`` for a map read back from
        float32), added to the classification's tolerance.

    Raises
    ------
    NotAdmissibleError
        ``map`` is not admissible, or degenerate.
    CameraError
        Bad sizes, non-finite values, ``ex`` parallel to ``ey``, or a retina that contains the centre,
        a slit or the axis, or that is parallel to all rays.

    Examples
    --------
    >>> import numpy as np
    >>> cam = LinearCamera(np.diag([0.0, 0, 1, 1]) , [-1, -0.75, 5], [0.003125, 0, 0], [0, 0.003125, 0],
    ...                    640, 480)  # doctest: +SKIP
    """

    def __init__(self, map: ArrayLike, retina_origin: ArrayLike, ex: ArrayLike, ey: ArrayLike,
                 width: int, height: int, *, rtol: float = DEFAULT_RTOL, map_eps: float | None = None) -> None:
        A = as_float_array("map", map, (4, 4))
        self._o = as_vector("retina_origin", retina_origin)
        self._ex = as_vector("ex", ex, nonzero=True)
        self._ey = as_vector("ey", ey, nonzero=True)
        self._width = as_positive_int("width", width)
        self._height = as_positive_int("height", height)
        n = np.cross(self._ex, self._ey)
        if np.linalg.norm(n) <= 1e-12 * np.linalg.norm(self._ex) * np.linalg.norm(self._ey):
            raise CameraError(f"`ex`, `ey`: expected two non-parallel vectors spanning the retina, got "
                              f"ex={self._ex.tolist()} and ey={self._ey.tolist()}")
        self._n = n / np.linalg.norm(n)
        self._A = A
        self._rtol = rtol
        self._cls = classify(A, rtol, frame=self.retina_frame, entry_eps=map_eps)
        # sA is the same camera: compute with A / 2^e (largest entry in [0.5, 1), exact), whatever A's scale
        e = int(np.frexp(np.max(np.abs(A)))[1])
        self._An = np.ldexp(A, -e)
        self._map_scale = float(np.ldexp(1.0, e))
        if self._cls.kind == "degenerate":
            raise NotAdmissibleError(
                "`map`: degenerate admissible map (minimal polynomial (X-a)^2 with a 3-dimensional eigenspace): "
                "its lines all meet a plane, which is not a camera; " + self._cls.locus.describe())
        self._R = np.concatenate([self._n, [-self._n @ self._o]])
        self._Y = np.stack([np.append(self._ex, 0.0), np.append(self._ey, 0.0), np.append(self._o, 1.0)], axis=1)
        # exact left inverse of Y on the retina: dual vectors of (ex, ey) within the plane
        ex_d = np.cross(self._ey, self._n) / np.dot(self._ex, np.cross(self._ey, self._n))
        ey_d = np.cross(self._n, self._ex) / np.dot(self._ey, np.cross(self._n, self._ex))
        self._L = np.array([np.append(ex_d, -ex_d @ self._o), np.append(ey_d, -ey_d @ self._o), [0, 0, 0, 1.0]])
        self._check_retina()
        if self._cls.kind == "pinhole":
            C = self.centre
            # the lines through C: x v C. Effective map C w^T with w . C != 0 and w constant on the retina
            w = np.array([0.0, 0, 0, 1]) if abs(C[3]) > 0 else np.append(self._n, 1.0 - self._n @ self._o)
            self._A_eff = np.outer(C, w)
        else:
            self._A_eff = self._An
        self._local_kernels()

    def _local_kernels(self) -> None:
        """Projection and ray coefficients computed in the retina frame (float64 to the last step).

        The coefficients are those of the camera in its retina frame ``F`` (float64), folded back to the world
        (``W F^-1``, directions ``G d_local``): the only rounding that grows with the distance from the origin
        is then that of the positions themselves (``eps |x|``), not that of the world map's products of
        large coordinates (``eps |x|^2``).
        """
        F = self.retina_frame
        G, c = F[:3, :3], F[:3, 3]
        Gi = np.linalg.inv(G)
        o, ex, ey = Gi @ (self._o - c), Gi @ self._ex, Gi @ self._ey
        n = np.array([0.0, 0.0, 1.0])  # the retina normal in its own frame
        R = np.append(n, -n @ o)
        ex_d = np.cross(ey, n) / np.dot(ex, np.cross(ey, n))
        ey_d = np.cross(n, ex) / np.dot(ey, np.cross(n, ex))
        L = np.array([np.append(ex_d, -ex_d @ o), np.append(ey_d, -ey_d @ o), [0, 0, 0, 1.0]])
        Fi = np.eye(4)
        Fi[:3, :3], Fi[:3, 3] = Gi, -Gi @ c
        if self._cls.kind == "pinhole":
            C = self.centre
            w = np.array([0.0, 0, 0, 1]) if abs(C[3]) > 0 else np.append(self._n, 1.0 - self._n @ self._o)
            Cl, wl = Fi @ C, F.T @ w
            A = np.outer(Cl, wl)
            # u = L ((C.R) X - (X.R) C): linear, a 3x4 camera matrix (also right on the map's eigen-plane)
            W = (L @ ((R @ Cl) * np.eye(4) - np.outer(Cl, R))).T  # (4, 3)
        else:
            A = Fi @ self._An @ F
            A = np.ldexp(A, -int(np.frexp(np.max(np.abs(A)))[1]))
            # u = (R.AX) L X - (R.X) L A X (Eq. 1-2): one (4, 8) product, then 6 multiply-adds per point
            W = np.concatenate([L.T, (L @ A).T, (A.T @ R)[:, None], R[:, None]], axis=1)
        # folded back to world coordinates: each linear form is then off by eps |x| / size relative, the
        # rounding of the position itself (the world map's own products would cost eps (|x| / size)^2)
        self._Wt = np.ascontiguousarray(W.T @ Fi)
        self._Wt3 = np.ascontiguousarray(self._Wt[:, :3])
        self._wt_bias = np.ascontiguousarray(self._Wt[:, 3:4])
        # ray directions: d_local = (A y)_xyz - (A y)_w y, quadratic in (px, py); d_world = G d_local
        A3, a3, aw, aww = A[:3, :3], A[:3, 3], A[3, :3], A[3, 3]
        L0, Lx, Ly = A3 @ o + a3, A3 @ ex, A3 @ ey
        q0, qx, qy = aw @ o + aww, aw @ ex, aw @ ey
        Cl = np.stack([L0 - q0 * o, Lx - q0 * ex - qx * o, Ly - q0 * ey - qy * o, -qx * ex,
                       -(qx * ey + qy * ex), -qy * ey])
        Cw = Cl @ G.T
        Cw = np.ldexp(Cw, -int(np.frexp(np.max(np.abs(Cw)))[1]))
        self._ray_poly = (Cw, np.ascontiguousarray(Cw.T), Cw @ self._n, np.stack([self._o, self._ex, self._ey]))

    # ------------------------------------------------------------------ validation
    @cached_property
    def retina_frame(self) -> np.ndarray:
        """The retina's own frame (4x4 affine): origin at the retina's centre, orthonormal axes along ``ex``,
        ``n x ex`` and ``n``, unit length the retina's size (the larger of its width and height).

        World point ``F x`` for frame point ``x``. The map is classified in this frame (then balanced, see
        :func:`cameras.conditioning_frame`), so that a camera's kind does not depend on its placement.
        """
        size = max(np.linalg.norm(self._ex) * self._width, np.linalg.norm(self._ey) * self._height)
        e1 = self._ex / np.linalg.norm(self._ex)
        e2 = np.cross(self._n, e1)
        F = np.eye(4)
        F[:3, :3] = np.stack([e1, e2, self._n], axis=1) * size
        F[:3, 3] = self._o + 0.5 * self._width * self._ex + 0.5 * self._height * self._ey
        return F

    def _check_retina(self) -> None:
        cls = self._cls
        R = self._R
        # distances are judged against the retina's size, plus the float64 rounding of the positions
        size = max(np.linalg.norm(self._ex) * self._width, np.linalg.norm(self._ey) * self._height)
        eps = np.finfo(np.float64).eps

        def on_retina(p: np.ndarray) -> bool:
            if abs(p[3]) > 0:  # finite point (w = 1): signed distance to the retina plane
                q = p / p[3]
                return abs(R @ q) <= 1e-10 * size + 64 * eps * max(np.linalg.norm(q[:3]), np.linalg.norm(self._o))
            return abs(self._n @ p[:3]) <= 1e-10 * np.linalg.norm(p[:3])  # a direction parallel to the plane

        if cls.kind == "pinhole":
            C = cls.locus.point
            if abs(C[3]) > 0:
                if on_retina(C):
                    raise CameraError(f"`retina`: the retina plane contains the pinhole centre {C[:3].tolist()}; "
                                      "move the retina off the centre")
            elif on_retina(C):
                raise CameraError(f"`retina`: the retina is parallel to all rays (orthographic direction "
                                  f"{C[:3].tolist()} lies in the retina plane)")
        elif cls.kind in ("two-slit", "pencil"):
            name = "slit" if cls.kind == "two-slit" else "axis"
            for comp in cls.locus.components:
                if all(on_retina(p) for p in comp):
                    raise CameraError(f"`retina`: the retina plane contains the {name} "
                                      f"({cls.locus.describe()}); the image would be undefined")

    # ------------------------------------------------------------------ properties
    @property
    def map(self) -> np.ndarray:
        """The admissible map as given (4x4, world coordinates)."""
        return self._A.copy()

    @property
    def retina_origin(self) -> np.ndarray:
        """World position of the image's top-left corner."""
        return self._o.copy()

    @property
    def ex(self) -> np.ndarray:
        """World step of one pixel along a row."""
        return self._ex.copy()

    @property
    def ey(self) -> np.ndarray:
        """World step of one pixel down a column."""
        return self._ey.copy()

    @property
    def width(self) -> int:
        """Image width in pixels."""
        return self._width

    @property
    def height(self) -> int:
        """Image height in pixels."""
        return self._height

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``ex x ey / |ex x ey|`` of the retina: the side rays leave on."""
        return self._n.copy()

    @property
    def retina_plane(self) -> np.ndarray:
        """The retina as a dual 4-vector ``(n, -n.o)``."""
        return self._R.copy()

    @property
    def retina_basis(self) -> np.ndarray:
        """``Y = [ex, ey, o]`` as homogeneous columns (4x3): retina point ``Y (px, py, 1)``."""
        return self._Y.copy()

    @property
    def classification(self) -> Classification:
        """The :func:`cameras.classify` result of the map."""
        return self._cls

    @property
    def kind(self) -> str:
        """``"pinhole"``, ``"two-slit"``, ``"pencil"`` or ``"oblique"`` (Table 2)."""
        return self._cls.kind

    @property
    def type(self) -> str:
        """The kind, refined: ``"orthographic"`` (centre at infinity) and ``"pushbroom"`` (a slit at infinity)."""
        return self._cls.type

    @cached_property
    def centre(self) -> np.ndarray | None:
        """Pinhole centre, homogeneous (w = 1 if finite, w = 0 for orthographic); None otherwise."""
        if self.kind != "pinhole":
            return None
        p = self._cls.locus.point.copy()
        if abs(p[3]) <= 1e-12 * np.linalg.norm(p[:3]):
            p[3] = 0.0
        return p

    @property
    def slits(self) -> tuple[np.ndarray, ...]:
        """Plücker ``(d; m)`` of the two slits (two-slit cameras), else ``()``."""
        return self._cls.locus.lines if self.kind == "two-slit" else ()

    @property
    def axis(self) -> np.ndarray | None:
        """Plücker ``(d; m)`` of the pencil's axis, else None."""
        return self._cls.locus.lines[0] if self.kind == "pencil" else None

    @property
    def effective_map(self) -> np.ndarray:
        """The map used for rays: ``A`` itself, or ``C w^T`` for a pinhole (no eigen-plane on the retina)."""
        return self._A_eff.copy()

    def __repr__(self) -> str:
        return (f"LinearCamera(type={self.type!r}, width={self.width}, height={self.height}, "
                f"retina_origin={self._o.tolist()}, ex={self._ex.tolist()}, ey={self._ey.tolist()})")

    # ------------------------------------------------------------------ direct projection
    def project_homogeneous(self, points: ArrayLike) -> np.ndarray:
        """Homogeneous pixel coordinates ``u ~ (px, py, 1)`` of scene points (Eq. 1-2).

        Parameters
        ----------
        points : (..., 3) or (..., 4) array_like

        Returns
        -------
        (..., 3) ndarray
            ``u`` with ``Y u = ((AX).R) X - (X.R) AX`` (for a pinhole ``(C.R) X - (X.R) C``, which also
            covers the eigen-plane of its map). Zero for points on the ambiguity locus.
        """
        X = np.asarray(points, dtype=np.float64)
        if X.shape[-1] not in (3, 4):
            raise CameraError(f"`points`: expected shape (N, 3) or (N, 4), got shape {X.shape}")
        lead = X.shape[:-1]
        flat = X.reshape(-1, X.shape[-1])
        out = np.empty((flat.shape[0], 3))
        for s in range(0, flat.shape[0], _CHUNK):
            out[s:s + _CHUNK] = self._project_block(flat[s:s + _CHUNK], homogeneous_out=True)
        return out.reshape(lead + (3,))

    def _project_block(self, xc: np.ndarray, homogeneous_out: bool = False,
                       out: np.ndarray | None = None) -> np.ndarray:
        if xc.shape[1] == 3:
            G = self._Wt3 @ xc.T  # (3 or 8, c)
            G += self._wt_bias
        else:
            G = self._Wt @ xc.T
        if G.shape[0] == 3:
            u0, u1, u2 = G[0], G[1], G[2]
        else:
            a, b = G[6], G[7]
            u0 = a * G[0]
            u0 -= b * G[3]
            u1 = a * G[1]
            u1 -= b * G[4]
            u2 = a * G[2]
            u2 -= b * G[5]
        if homogeneous_out:
            return np.stack([u0, u1, u2], axis=1)
        if out is None:
            out = np.empty((xc.shape[0], 2))
        inv = np.reciprocal(u2)
        np.multiply(u0, inv, out=out[:, 0])
        np.multiply(u1, inv, out=out[:, 1])
        return out

    def project(self, points: ArrayLike) -> np.ndarray:
        """Continuous pixel coordinates ``(px, py)`` of scene points (direct projection, Eq. 1-2).

        Parameters
        ----------
        points : (N, 3) or (N, 4) array_like
            Affine points or homogeneous ``(x, y, z, w)``.

        Returns
        -------
        (N, 2) ndarray
            A point seen at pixel ``(i, j)`` projects into ``[i, i+1) x [j, j+1)``. Points on the
            ambiguity locus give NaN; use :meth:`visible` for the side of the retina.

        Examples
        --------
        >>> from cameras import pinhole
        >>> cam = pinhole([0, 0, 0], target=[0, 0, 1], fov=90, width=4, height=4)
        >>> cam.project([[0.0, 0.0, 5.0]])
        array([[2., 2.]])
        """
        X = np.asarray(points, dtype=np.float64)
        if X.shape[-1] not in (3, 4):
            raise CameraError(f"`points`: expected shape (N, 3) or (N, 4), got shape {X.shape}")
        lead = X.shape[:-1]
        flat = X.reshape(-1, X.shape[-1])
        out = np.empty((flat.shape[0], 2))
        with np.errstate(divide="ignore", invalid="ignore"):
            for s in range(0, flat.shape[0], _CHUNK):
                self._project_block(flat[s:s + _CHUNK], out=out[s:s + _CHUNK])
        return out.reshape(lead + (2,))

    def visible(self, points: ArrayLike) -> np.ndarray:
        """True for points strictly on the ray side of the retina (``n . (X - o) > 0``)."""
        X = homogeneous(points)
        return (X @ self._R) * np.sign(X[..., 3]) > 0

    def in_image(self, pixels: ArrayLike) -> np.ndarray:
        """True where continuous pixel coordinates lie inside ``[0, W) x [0, H)``."""
        p = np.asarray(pixels, dtype=np.float64)
        return (p[..., 0] >= 0) & (p[..., 0] < self._width) & (p[..., 1] >= 0) & (p[..., 1] < self._height)

    # ------------------------------------------------------------------ inverse projection
    def retina_points(self, pixels: ArrayLike) -> np.ndarray:
        """World points ``o + px ex + py ey`` of continuous pixel coordinates, (..., 2) -> (..., 3)."""
        p = np.asarray(pixels, dtype=np.float64)
        if p.shape[-1] != 2:
            raise CameraError(f"`pixels`: expected shape (N, 2), got shape {p.shape}")
        return self._o + p[..., :1] * self._ex + p[..., 1:2] * self._ey

    def rays(self, pixels: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Rays of continuous pixel coordinates: origin on the retina, unit direction with ``d . n > 0``.

        The direction is that of the line ``y v Ay``: ``d = y_w (Ay)_xyz - (Ay)_w y_xyz`` (a pinhole
        uses its centre: ``y v C``).

        Parameters
        ----------
        pixels : (N, 2) array_like

        Returns
        -------
        origins : (N, 3) ndarray
        directions : (N, 3) ndarray
        """
        p = np.asarray(pixels, dtype=np.float64)
        if p.shape[-1] != 2:
            raise CameraError(f"`pixels`: expected shape (N, 2), got shape {p.shape}")
        lead = p.shape[:-1]
        p = p.reshape(-1, 2)
        n = p.shape[0]
        C, Ct, Cn, Ob = self._ray_poly
        k = 3 if not np.any(C[3:]) else 6  # central cameras: d is affine in (px, py)
        C, Ct, Cn = C[:k], np.ascontiguousarray(Ct[:, :k]), Cn[:k]
        origins = np.empty((n, 3))
        dirs = np.empty((n, 3))
        # monomials (1, px, py, px^2, px py, py^2) in (k, c) rows; d = mono^T C, scaled by sign / |d| first
        mono = np.empty((k, min(_RAY_CHUNK, max(n, 1))))
        with np.errstate(divide="ignore", invalid="ignore"):
            for s in range(0, n, _RAY_CHUNK):
                pc = p[s:s + _RAY_CHUNK]
                mo = mono[:, :pc.shape[0]]
                mo[0] = 1.0
                mo[1:3] = pc.T
                if k == 6:
                    np.multiply(mo[1], mo[1], out=mo[3])
                    np.multiply(mo[1], mo[2], out=mo[4])
                    np.multiply(mo[2], mo[2], out=mo[5])
                np.matmul(mo[:3].T, Ob, out=origins[s:s + _RAY_CHUNK])
                dT = Ct @ mo
                len2 = dT[0] * dT[0]
                len2 += dT[1] * dT[1]
                len2 += dT[2] * dT[2]
                scale = np.copysign(1.0, Cn @ mo)
                scale /= np.sqrt(len2)
                mo *= scale
                np.matmul(mo.T, C, out=dirs[s:s + _RAY_CHUNK])
        return origins.reshape(lead + (3,)), dirs.reshape(lead + (3,))

    def plucker(self, pixels: ArrayLike) -> np.ndarray:
        """Plücker coordinates ``y v Ay`` of the lines of continuous pixel coordinates, (N, 2) -> (N, 6)."""
        y = homogeneous(self.retina_points(pixels))
        return join(y, y @ self._A_eff.T)

    def inverse_projection_matrix(self) -> np.ndarray:
        """The 6x6 ``P~`` of Eq. 5 for pixel coordinates: ``plucker(px, py) = P~ lift((px, py, 1))``."""
        return inverse_projection_matrix(self._A_eff, self._Y)

    # ------------------------------------------------------------------ calibration
    def pixel_of(self, y: ArrayLike) -> np.ndarray:
        """Homogeneous pixel coordinates ``L y`` of homogeneous retina points (..., 4) -> (..., 3)."""
        return np.asarray(y, dtype=np.float64) @ self._L.T

    def _generic_retina_points(self) -> list[np.ndarray]:
        W, H = self._width, self._height
        cands = [(0.5 * W, 0.5 * H), (0.0, 0.0), (W, 0.0), (0.0, H), (W, H), (0.3 * W, 0.7 * H)]
        return [np.append(self._o + px * self._ex + py * self._ey, 1.0) for px, py in cands]

    @cached_property
    def _normalized(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kind = self.kind
        A, R, I4 = self._An, self._R, np.eye(4)
        if kind == "pinhole":
            C = self.centre
            n = self._n
            r0 = self._ex / np.linalg.norm(self._ex)
            r1 = np.cross(n, r0)
            if C[3] != 0:
                cols = [np.append(r0, 0), np.append(r1, 0), np.append(n, 0), C]
            else:
                d = C[:3] / np.linalg.norm(C[:3])
                u0 = self._ex - (self._ex @ d) * d
                u0 /= np.linalg.norm(u0)
                u1 = np.cross(d, u0)
                cols = [np.append(u0, 0), np.append(u1, 0), np.append(self._o, 1), np.append(d, 0)]
            M = np.stack(cols, axis=1)
            K = (np.linalg.solve(M, self._Y))[:3]
            return M, K, M[:, :3]
        best = None
        a, b = (v / self._map_scale for v in self._cls.eigenvalues[:2])
        for y2 in self._generic_retina_points():
            if kind == "two-slit":
                Ap = (A - a.real * I4) / (b.real - a.real)
                s1, s2 = self._cls.locus.lines
                y0 = meet_plane(s1, R)
                y1 = meet_plane(s2, R)
                M = np.stack([y0, y2 - Ap @ y2, Ap @ y2, y1], axis=1)
                Yn = np.stack([y0, y1, y2], axis=1)
            elif kind == "pencil":
                N = A - a.real * I4
                y1 = meet_plane(self.axis, R)
                _, _, vt = np.linalg.svd(np.stack([R, N.T @ R]))
                line = vt[2:]
                y0 = line[0] - (line[0] @ y1) / (y1 @ y1) * y1
                if np.linalg.norm(y0) < 1e-9 * np.linalg.norm(line[0]):
                    y0 = line[1] - (line[1] @ y1) / (y1 @ y1) * y1
                Ny0 = N @ y0
                c = (Ny0 @ y1) / (y1 @ y1)
                M = np.stack([y0 / c, y1, y2, N @ y2], axis=1)
                Yn = np.stack([y0 / c, y1, y2], axis=1)
            else:
                J = (A - a.real * I4) / b.imag
                _, _, vt = np.linalg.svd(np.stack([R, J.T @ R]))
                y0 = vt[2]
                M = np.stack([y0, J @ y0, y2, J @ y2], axis=1)
                Yn = M[:, :3]
            Mn = M / np.linalg.norm(M, axis=0)
            score = abs(np.linalg.det(Mn))
            if best is None or score > best[0]:
                best = (score, M, Yn)
        _, M, Yn = best
        K = np.linalg.lstsq(Yn, self._Y, rcond=None)[0]
        return M, K, Yn

    def normalized(self) -> tuple[np.ndarray, np.ndarray]:
        """The normalized basis ``M`` (4x4) and ``K`` (3x3, pixel -> normalized coordinates) of Prop. 6.

        With ``u_n ~ K (px, py, 1)``, the camera's direct projection is ``u_n ~ pi_d^s(M^-1 X)`` and its
        inverse projection ``xi ~ standard_lines(kind, M) @ standard_lift(kind, u_n)`` (Table 3).
        For a pinhole, ``M`` is a Euclidean frame at the centre (columns: two retina axes, the normal,
        the centre) and ``K u`` is the ray direction in that frame (classical calibrated coordinates);
        for an orthographic camera it is the position on a plane normal to the rays.

        Returns
        -------
        M : (4, 4) ndarray
        K : (3, 3) ndarray
        """
        M, K, _ = self._normalized
        return M.copy(), K.copy()

    def intrinsics(self) -> dict[str, Any]:
        """Intrinsic parameters (Section 4.3) in pixel coordinates.

        * pinhole: ``principal_point`` (foot of the centre on the retina), ``focal_length`` (centre-retina
          distance in units of ``|ex|`` and ``|ey|``), ``skew`` (cosine of the angle between ex and ey);
        * orthographic: ``direction`` of the rays;
        * two-slit: ``slit_points``, the homogeneous pixel coordinates of the retina's meets with the slits;
        * pencil: ``axis_point`` (retina meets axis) and ``line``, the coefficients ``l`` of the camera line
          contained in the retina (``l . (px, py, 1) = 0``);
        * oblique: ``complex_point``, the complex homogeneous pixel coordinates ``y0 + i y1`` of the
          retina's meet with a complex focal line.
        """
        _, _, Yn = self._normalized
        kind = self.type
        if kind == "pinhole":
            C = self.centre[:3]
            dist = (C - self._o) @ self._n
            foot = C - dist * self._n
            pp = self.pixel_of(np.append(foot, 1.0))
            return {"type": kind, "centre": C, "principal_point": pp[:2] / pp[2],
                    "focal_length": (abs(dist) / np.linalg.norm(self._ex), abs(dist) / np.linalg.norm(self._ey)),
                    "skew": float(self._ex @ self._ey / np.linalg.norm(self._ex) / np.linalg.norm(self._ey))}
        if kind == "orthographic":
            return {"type": kind, "direction": self.centre[:3] / np.linalg.norm(self.centre[:3])}
        if self.kind == "two-slit":
            return {"type": kind, "slit_points": (self.pixel_of(Yn[:, 0]), self.pixel_of(Yn[:, 1]))}
        if kind == "pencil":
            p0, p1 = self.pixel_of(Yn[:, 0]), self.pixel_of(Yn[:, 1])
            return {"type": kind, "axis_point": p1, "line": np.cross(p0, p1)}
        return {"type": kind, "complex_point": self.pixel_of(Yn[:, 0]) + 1j * self.pixel_of(Yn[:, 1])}

    # ------------------------------------------------------------------ camera file
    def to_dict(self) -> dict[str, Any]:
        """The canonical camera file (README, "Camera files"): ``type``, ``width``, ``height``, ``map``, ``retina``."""
        return {"type": self.type, "width": self._width, "height": self._height,
                "map": self._A.tolist(),
                "retina": {"origin": self._o.tolist(), "ex": self._ex.tolist(), "ey": self._ey.tolist()}}

    def to_json(self, **kwargs: Any) -> str:
        """The camera file as JSON text (write it with :func:`cameras.save_camera`, read it back with
        :func:`cameras.load_camera` or :func:`cameras.camera_from_dict`: files are a layer above this class)."""
        return json.dumps(self.to_dict(), **kwargs)

    def with_size(self, width: int, height: int) -> LinearCamera:
        """The same field of view at another resolution (the retina's extent is kept)."""
        sx = self._width / as_positive_int("width", width)
        sy = self._height / as_positive_int("height", height)
        return LinearCamera(self._A, self._o, self._ex * sx, self._ey * sy, width, height, rtol=self._rtol)

    def reframed(self, width: int, height: int) -> LinearCamera:
        """The same camera on a pixel grid of ``width`` x ``height`` that keeps its aspect: the retina's
        horizontal extent and centre are kept and both pixel steps scaled by ``W0 / width``, so another aspect
        ratio shows more (or less) above and below instead of squashing the picture (:meth:`with_size` keeps
        both extents). For the same aspect ratio it equals :meth:`with_size`.

        ``ex' = ex W0 / W``, ``ey' = ey W0 / W``, ``o' = c - (W ex' + H ey') / 2`` with the retina centre
        ``c = o + (W0 ex + H0 ey) / 2``.
        """
        W = as_positive_int("width", width)
        H = as_positive_int("height", height)
        s = self._width / W
        c = self._o + 0.5 * (self._width * self._ex + self._height * self._ey)
        ex, ey = self._ex * s, self._ey * s
        return LinearCamera(self._A, c - 0.5 * (W * ex + H * ey), ex, ey, W, H, rtol=self._rtol)

    def transformed(self, world_from_camera: ArrayLike) -> LinearCamera:
        """The camera moved by a 4x4 affine transform ``T``: map ``T A T^-1``, retina frame moved by ``T``."""
        T = as_float_array("world_from_camera", world_from_camera, (4, 4))
        if not np.allclose(T[3], [0, 0, 0, 1]):
            raise CameraError("`world_from_camera`: expected an affine 4x4 (last row 0 0 0 1), got "
                              f"last row {T[3].tolist()}")
        A = T @ self._A @ np.linalg.inv(T)
        o = T[:3, :3] @ self._o + T[:3, 3]
        return LinearCamera(A, o, T[:3, :3] @ self._ex, T[:3, :3] @ self._ey, self._width, self._height,
                            rtol=self._rtol)


    def local(self) -> tuple[LinearCamera, np.ndarray]:
        """The camera in its own rigid frame, and that frame: what :func:`cameras.epipolar.estimate_relative_pose`
        takes.

        The frame ``F`` (4x4, world point ``X_w = F @ X_l`` of local point ``X_l``) is rigid (a rotation and a
        translation, no scale, unlike :attr:`retina_frame`): origin at the retina's centre, axes ``ex / |ex|``,
        ``n x ex / |ex|`` and the retina normal ``n`` (the camera looks along local ``+z``). The local camera is
        ``self.transformed(inv(F))``: the same rays, expressed in ``F``.

        **Relative pose.** For two cameras with frames ``F0``, ``F1``, a point ``X0`` of camera 0's local frame
        is ``X1 = R @ X0 + t`` in camera 1's, with ``[[R, t], [0, 1]] = inv(F1) @ F0`` (the convention of
        ``estimate_relative_pose``'s ``R``, ``t``); the world pose of camera 1 from an estimate is
        ``F1 = F0 @ inv([[R, t], [0, 1]])``. A scaled frame (``retina_frame``) would change the motion's
        rotation and the metric ``t``.

        Returns
        -------
        camera : LinearCamera
            The camera in ``F``.
        frame : (4, 4) ndarray
            ``F``, world from local.

        Examples
        --------
        >>> import numpy as np
        >>> from cameras import look_at
        >>> cam = look_at("two-slit", [1, 2, 3], [1, 2, 8], width=64, height=48)
        >>> loc, F = cam.local()
        >>> bool(np.allclose(F[:3, :3].T @ F[:3, :3], np.eye(3))), bool(np.allclose(loc.normal, [0, 0, 1]))
        (True, True)
        """
        e1 = self._ex / np.linalg.norm(self._ex)
        F = np.eye(4)
        F[:3, :3] = np.stack([e1, np.cross(self._n, e1), self._n], axis=1)
        F[:3, 3] = self._o + 0.5 * self._width * self._ex + 0.5 * self._height * self._ey
        Fi = np.eye(4)
        Fi[:3, :3], Fi[:3, 3] = F[:3, :3].T, -F[:3, :3].T @ F[:3, 3]
        return self.transformed(Fi), F
