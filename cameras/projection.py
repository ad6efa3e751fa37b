"""Direct and inverse projection for an admissible map and any retina basis (Eq. 1-5 of the seed)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .lines import join

__all__ = [
    "lift",
    "direct_projection",
    "projection_quadrics",
    "inverse_projection_matrix",
    "inverse_projection",
    "retina_plane",
]


def lift(u: ArrayLike) -> np.ndarray:
    """The Veronese lift ``mu(u) = (u0^2, u0 u1, u0 u2, u1^2, u1 u2, u2^2)`` (Eq. 4).

    Parameters
    ----------
    u : (..., 3) array_like
        Homogeneous retinal (or pixel) coordinates.

    Returns
    -------
    (..., 6) ndarray

    Examples
    --------
    >>> lift([1.0, 2.0, 1.0])
    array([1., 2., 1., 4., 2., 1.])
    """
    u = np.asarray(u, dtype=np.float64)
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    return np.stack([u0 * u0, u0 * u1, u0 * u2, u1 * u1, u1 * u2, u2 * u2], axis=-1)


def retina_plane(Y: ArrayLike) -> np.ndarray:
    """The plane ``R`` (dual 4-vector, unit normal part) spanned by the columns of a 4x3 basis."""
    Y = np.asarray(Y, dtype=np.float64)
    _, _, vt = np.linalg.svd(Y.T)
    R = vt[-1]
    return R / max(np.linalg.norm(R[:3]), 1e-300) if np.linalg.norm(R[:3]) > 1e-12 else R


def projection_quadrics(A: ArrayLike, R: ArrayLike, Y: ArrayLike, L: ArrayLike | None = None) -> np.ndarray:
    """The three symmetric 4x4 forms ``Q_k`` with ``u_k = X^T Q_k X`` (docs/camera-model.md, section 4).

    ``y_m = sum_ij X_i X_j B_m[i, j]`` with ``B_m[i, j] = delta_mi (A^T R)_j - A_mi R_j`` is Eq. 1-2,
    ``y = ((AX).R) X - (X.R) AX``; then ``u = L y`` with ``L`` a left inverse of ``Y``.

    Returns
    -------
    (3, 4, 4) ndarray
    """
    A = np.asarray(A, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    Y = np.asarray(Y, dtype=np.float64)
    if L is None:
        L = np.linalg.pinv(Y)
    L = np.asarray(L, dtype=np.float64)
    AtR = A.T @ R
    # B[m, i, j] = delta_mi AtR_j - A_mi R_j
    B = np.einsum("mi,j->mij", np.eye(4), AtR) - np.einsum("mi,j->mij", A, R)
    Q = np.einsum("km,mij->kij", L, B)
    return 0.5 * (Q + np.transpose(Q, (0, 2, 1)))


def direct_projection(A: ArrayLike, R: ArrayLike, Y: ArrayLike, X: ArrayLike) -> np.ndarray:
    """Homogeneous retinal coordinates ``u`` of points ``X`` (Eq. 1-2): ``Y u = ((AX).R) X - (X.R) AX``.

    The reference implementation (one point at a time in matrix form, no precomputation);
    :class:`~cameras.LinearCamera.project` is the fast path.

    Parameters
    ----------
    A : (4, 4) array_like
    R : (4,) array_like
        Retinal plane.
    Y : (4, 3) array_like
        Retina basis (columns on ``R``).
    X : (..., 4) array_like

    Returns
    -------
    (..., 3) ndarray
    """
    A = np.asarray(A, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    X = np.asarray(X, dtype=np.float64)
    AX = X @ A.T
    y = (AX @ R)[..., None] * X - (X @ R)[..., None] * AX
    return y @ np.linalg.pinv(np.asarray(Y, dtype=np.float64)).T


def inverse_projection_matrix(A: ArrayLike, Y: ArrayLike) -> np.ndarray:
    """The 6x6 ``P~ = [zeta_00, zeta_01, zeta_02, zeta_11, zeta_12, zeta_22]`` of Eq. 3-5.

    ``zeta_ii = y_i v A y_i`` and ``zeta_ij = y_i v A y_j + y_j v A y_i``, so that the line of
    retinal point ``u`` is ``xi = P~ mu(u)``.

    Parameters
    ----------
    A : (4, 4) array_like
    Y : (4, 3) array_like

    Returns
    -------
    (6, 6) ndarray
    """
    A = np.asarray(A, dtype=np.float64)
    Y = np.asarray(Y, dtype=np.float64)
    AY = A @ Y
    cols = []
    for i in range(3):
        for j in range(i, 3):
            z = join(Y[:, i], AY[:, j])
            if i != j:
                z = z + join(Y[:, j], AY[:, i])
            cols.append(z)
    return np.stack(cols, axis=1)


def inverse_projection(A: ArrayLike, Y: ArrayLike, u: ArrayLike) -> np.ndarray:
    """Plücker line ``y v Ay`` of retinal points ``u`` (``y = Y u``).

    Parameters
    ----------
    u : (..., 3) array_like

    Returns
    -------
    (..., 6) ndarray
    """
    A = np.asarray(A, dtype=np.float64)
    y = np.asarray(u, dtype=np.float64) @ np.asarray(Y, dtype=np.float64).T
    return join(y, y @ A.T)
