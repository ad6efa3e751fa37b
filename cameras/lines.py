"""Plücker lines ``(d; m)`` in w-last homogeneous coordinates: joins, meets, incidence, Λ²M."""

from __future__ import annotations

from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "homogeneous",
    "join",
    "line_from_point_direction",
    "star",
    "reciprocal_product",
    "meets",
    "plucker_quadric",
    "is_line",
    "meet_plane",
    "point_on_line",
    "points_on_line",
    "line_distance",
    "line_map",
    "plucker_matrix",
]

#: Index pairs (i, j), i < j, of the basis joins e_i v e_j, in the order used by :func:`line_map`.
PAIRS = tuple(combinations(range(4), 2))


def homogeneous(points: ArrayLike) -> np.ndarray:
    """Append ``w = 1`` to ``(..., 3)`` points; ``(..., 4)`` arrays are returned as float64.

    Parameters
    ----------
    points : (..., 3) or (..., 4) array_like

    Returns
    -------
    (..., 4) ndarray
    """
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1] == 4:
        return p
    if p.shape[-1] != 3:
        raise ValueError(f"`points`: expected shape (..., 3) or (..., 4), got shape {p.shape}")
    return np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1)


def join(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Plücker coordinates of the line through two homogeneous points.

    .. math:: d = a_w b_{xyz} - b_w a_{xyz}, \\qquad m = a_{xyz} \\times b_{xyz}

    Parameters
    ----------
    a, b : (..., 4) array_like
        Homogeneous points ``(x, y, z, w)``; ``w = 0`` is a point at infinity (a direction).

    Returns
    -------
    (..., 6) ndarray
        ``(d; m)``. Zero when ``a`` and ``b`` are the same projective point.

    Examples
    --------
    >>> join([0, 0, 0, 1], [1, 0, 0, 1])
    array([1., 0., 0., 0., 0., 0.])
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = a[..., 3:4] * b[..., :3] - b[..., 3:4] * a[..., :3]
    m = np.cross(a[..., :3], b[..., :3])
    return np.concatenate([d, m], axis=-1)


def line_from_point_direction(p: ArrayLike, v: ArrayLike) -> np.ndarray:
    """Plücker coordinates ``(v; p x v)`` of the line through affine ``p`` with direction ``v``.

    Parameters
    ----------
    p, v : (..., 3) array_like

    Returns
    -------
    (..., 6) ndarray
    """
    p = np.asarray(p, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    return np.concatenate([np.broadcast_to(v, np.broadcast_shapes(p.shape, v.shape)), np.cross(p, v)], axis=-1)


def star(xi: ArrayLike) -> np.ndarray:
    """Swap the halves: ``(d; m)* = (m; d)``, so that ``<xi, eta*>`` is the incidence form."""
    xi = np.asarray(xi, dtype=np.float64)
    return np.concatenate([xi[..., 3:], xi[..., :3]], axis=-1)


def reciprocal_product(xi: ArrayLike, eta: ArrayLike) -> np.ndarray:
    """The reciprocal (incidence) product ``<xi, eta*> = d . m' + m . d'``.

    Zero iff the two lines meet or are parallel (meet at infinity).

    Parameters
    ----------
    xi, eta : (..., 6) array_like

    Returns
    -------
    (...,) ndarray
    """
    xi = np.asarray(xi, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    return np.sum(xi[..., :3] * eta[..., 3:], axis=-1) + np.sum(xi[..., 3:] * eta[..., :3], axis=-1)


def _scale(xi: np.ndarray) -> np.ndarray:
    return np.linalg.norm(xi[..., :3], axis=-1) * np.linalg.norm(xi[..., 3:], axis=-1) + np.sum(xi * xi, axis=-1)


def meets(xi: ArrayLike, eta: ArrayLike, tol: float = 1e-9) -> np.ndarray:
    """True where the lines meet (or are parallel), with a tolerance relative to their sizes."""
    xi = np.asarray(xi, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    scale = np.linalg.norm(xi, axis=-1) * np.linalg.norm(eta, axis=-1)
    return np.abs(reciprocal_product(xi, eta)) <= tol * scale


def plucker_quadric(xi: ArrayLike) -> np.ndarray:
    """The Plücker quadric ``d . m`` (half of ``<xi, xi*>``); zero for lines, non-zero for screws."""
    xi = np.asarray(xi, dtype=np.float64)
    return np.sum(xi[..., :3] * xi[..., 3:], axis=-1)


def is_line(xi: ArrayLike, tol: float = 1e-9) -> np.ndarray:
    """True where the 6-vector is a line (on the Plücker quadric), False for a screw.

    The test is ``|d . m| <= tol * |xi|^2``; the zero vector is not a line.
    """
    xi = np.asarray(xi, dtype=np.float64)
    n2 = np.sum(xi * xi, axis=-1)
    return (np.abs(plucker_quadric(xi)) <= tol * n2) & (n2 > 0)


def meet_plane(xi: ArrayLike, plane: ArrayLike) -> np.ndarray:
    """Homogeneous intersection point of the line ``xi`` with the plane ``(n, c)``.

    .. math:: X = (n \\times m - c\\, d,\\; n \\cdot d)

    (the join form of the seed, ``(R.b) a - (R.a) b``, written in Plücker coordinates). Zero when
    the line lies in the plane.

    Parameters
    ----------
    xi : (..., 6) array_like
    plane : (..., 4) array_like
        Dual vector ``(n, c)``: the points with ``n . x + c w = 0``.

    Returns
    -------
    (..., 4) ndarray
    """
    xi = np.asarray(xi, dtype=np.float64)
    plane = np.asarray(plane, dtype=np.float64)
    d, m = xi[..., :3], xi[..., 3:]
    n, c = plane[..., :3], plane[..., 3:4]
    xyz = np.cross(n, m) - c * d
    w = np.sum(n * d, axis=-1, keepdims=True)
    return np.concatenate([np.broadcast_to(xyz, np.broadcast_shapes(xyz.shape, w.shape[:-1] + (3,))),
                           np.broadcast_to(w, np.broadcast_shapes(xyz.shape[:-1] + (1,), w.shape))], axis=-1)


def point_on_line(point: ArrayLike, xi: ArrayLike, tol: float = 1e-9) -> np.ndarray:
    """True where the homogeneous point lies on the line: ``x × d = w m`` (relative tolerance)."""
    X = homogeneous(point)
    xi = np.asarray(xi, dtype=np.float64)
    r = np.cross(X[..., :3], xi[..., :3]) - X[..., 3:4] * xi[..., 3:]
    scale = np.linalg.norm(X, axis=-1) * np.linalg.norm(xi, axis=-1)
    return np.linalg.norm(r, axis=-1) <= tol * scale


def points_on_line(xi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Two homogeneous points spanning the line: the point closest to the origin and the direction.

    For a line at infinity (``d = 0``) two independent directions orthogonal to ``m`` are returned.

    Returns
    -------
    p, q : (..., 4) ndarray
    """
    xi = np.asarray(xi, dtype=np.float64)
    d, m = xi[..., :3], xi[..., 3:]
    dd = np.sum(d * d, axis=-1, keepdims=True)
    finite = dd[..., 0] > 1e-300 * np.maximum(np.sum(m * m, axis=-1), 1e-300)
    p = np.concatenate([np.cross(d, m), dd], axis=-1)
    q = np.concatenate([d, np.zeros_like(dd)], axis=-1)
    if not np.all(finite):
        # line at infinity: the directions orthogonal to m
        mm = np.where(finite[..., None], np.array([0.0, 0.0, 1.0]), m)
        a = np.where(np.abs(mm[..., :1]) < 0.9 * np.linalg.norm(mm, axis=-1, keepdims=True),
                     np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        u = np.cross(mm, a)
        v = np.cross(mm, u)
        zero = np.zeros(u.shape[:-1] + (1,))
        p = np.where(finite[..., None], p, np.concatenate([u, zero], axis=-1))
        q = np.where(finite[..., None], q, np.concatenate([v, zero], axis=-1))
    return p, q


def line_distance(xi: ArrayLike, eta: ArrayLike) -> np.ndarray:
    """Euclidean distance between two finite lines.

    Skew or meeting lines: ``|<xi, eta*>| / |d x d'|``. Parallel lines: the distance of one line's
    closest point to the other line.

    Parameters
    ----------
    xi, eta : (..., 6) array_like

    Returns
    -------
    (...,) ndarray
    """
    xi = np.asarray(xi, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    d1, m1, d2, m2 = xi[..., :3], xi[..., 3:], eta[..., :3], eta[..., 3:]
    c = np.cross(d1, d2)
    cn = np.linalg.norm(c, axis=-1)
    n1 = np.linalg.norm(d1, axis=-1)
    n2 = np.linalg.norm(d2, axis=-1)
    parallel = cn <= 1e-12 * n1 * n2
    skew = np.abs(reciprocal_product(xi, eta)) / np.where(parallel, 1.0, cn)
    # parallel: distance from the point of line 1 closest to the origin to line 2
    p1 = np.cross(d1, m1) / (n1 * n1)[..., None]
    par = np.linalg.norm(np.cross(p1, d2) - m2, axis=-1) / n2
    return np.where(parallel, par, skew)


def line_map(M: ArrayLike) -> np.ndarray:
    """The 6x6 action ``Λ²M`` of a 4x4 point map on Plücker lines: ``join(Ma, Mb) = Λ²M join(a, b)``.

    Parameters
    ----------
    M : (4, 4) array_like

    Returns
    -------
    (6, 6) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> np.allclose(line_map(np.eye(4)), np.eye(6))
    True
    """
    M = np.asarray(M, dtype=np.float64)
    E = np.eye(4)
    basis = np.stack([join(E[i], E[j]) for i, j in PAIRS], axis=-1)  # (6, 6) signed permutation
    images = np.stack([join(M[:, i], M[:, j]) for i, j in PAIRS], axis=-1)
    return images @ np.linalg.inv(basis)


def plucker_matrix(eta: ArrayLike) -> np.ndarray:
    """The antisymmetric 4x4 ``W`` with ``x^T W y = <join(x, y), eta*>`` for all points x, y.

    Parameters
    ----------
    eta : (..., 6) array_like

    Returns
    -------
    (..., 4, 4) ndarray
    """
    eta = np.asarray(eta, dtype=np.float64)
    E = np.eye(4)
    W = np.zeros(eta.shape[:-1] + (4, 4))
    for i, j in PAIRS:
        v = reciprocal_product(join(E[i], E[j]), eta)
        W[..., i, j] = v
        W[..., j, i] = -v
    return W
