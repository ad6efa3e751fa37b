"""The standard cameras of Table 3 (corrected in docs/camera-model.md, section 5): maps, retinas, lines, lifts."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .errors import CameraError
from .lines import join

__all__ = [
    "STANDARD_KINDS",
    "standard_map",
    "standard_retina",
    "standard_retina_basis",
    "standard_lines",
    "standard_lift",
    "standard_lift_jacobian",
    "standard_project",
]

STANDARD_KINDS = ("pinhole", "two-slit", "pencil", "oblique")

_E = np.eye(4)


def _kind(kind: str) -> str:
    if kind not in STANDARD_KINDS:
        raise CameraError(f"`kind`: expected one of {', '.join(STANDARD_KINDS)}, got {kind!r}")
    return kind


def standard_map(kind: str) -> np.ndarray:
    """The standard admissible map ``A^s`` (columns are the images of ``e0..e3``)."""
    kind = _kind(kind)
    if kind == "pinhole":
        return np.diag([0.0, 0, 0, 1])
    if kind == "two-slit":
        return np.diag([0.0, 0, 1, 1])
    if kind == "pencil":
        return np.array([[0.0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0]])
    return np.array([[0.0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, -1], [0, 0, 1, 0]])


def standard_retina(kind: str) -> np.ndarray:
    """The standard retinal plane ``R^s`` as a dual 4-vector."""
    kind = _kind(kind)
    if kind == "two-slit":
        return np.array([0.0, -1, 1, 0])  # x2 - x1 = 0
    return np.array([0.0, 0, 0, 1])  # x3 = 0


def standard_retina_basis(kind: str) -> np.ndarray:
    """The standard retina basis ``(y0, y1, y2)`` as the columns of a 4x3 matrix."""
    kind = _kind(kind)
    if kind == "two-slit":
        return np.stack([_E[0], _E[3], _E[1] + _E[2]], axis=1)
    return _E[:, :3].copy()


def standard_lines(kind: str, M: ArrayLike | None = None) -> np.ndarray:
    """The lines ``xi_0..xi_k`` of Table 3 (columns, 6 x 3 or 6 x 4), with ``p_i = M e_i`` for ``e_i``.

    The camera's line of normalized point ``u`` is ``standard_lines(kind, M) @ standard_lift(kind, u)``.
    """
    kind = _kind(kind)
    P = _E if M is None else np.asarray(M, dtype=np.float64)
    p = [P[:, i] for i in range(4)]

    def j(a: int, b: int) -> np.ndarray:
        return join(p[a], p[b])

    if kind == "pinhole":
        cols = [j(0, 3), j(1, 3), j(2, 3)]
    elif kind == "two-slit":
        cols = [j(0, 3), j(0, 2), j(1, 2), j(1, 3)]
    elif kind == "pencil":
        cols = [j(0, 1), j(2, 3), j(2, 1) + j(0, 3), j(1, 3)]
    else:
        cols = [j(0, 1), j(2, 3), j(2, 1) + j(0, 3), j(0, 2) + j(1, 3)]
    return np.stack(cols, axis=1)


def standard_lift(kind: str, u: ArrayLike) -> np.ndarray:
    """The standard lift ``mu^s(u)`` of Table 3 ((..., 3) for pinhole, (..., 4) otherwise)."""
    kind = _kind(kind)
    u = np.asarray(u, dtype=np.float64)
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    if kind == "pinhole":
        return u.copy()
    if kind == "two-slit":
        return np.stack([u0 * u1, u0 * u2, u2 * u2, u1 * u2], axis=-1)
    if kind == "pencil":
        return np.stack([u0 * u0, u2 * u2, u0 * u2, u1 * u2], axis=-1)
    return np.stack([u0 * u0 + u1 * u1, u2 * u2, u0 * u2, u1 * u2], axis=-1)


def standard_lift_jacobian(kind: str, u: ArrayLike) -> np.ndarray:
    """Derivative of :func:`standard_lift` with respect to ``u``: (..., 3, 3) or (..., 4, 3)."""
    kind = _kind(kind)
    u = np.asarray(u, dtype=np.float64)
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    z = np.zeros_like(u0)
    o = np.ones_like(u0)
    if kind == "pinhole":
        rows = [[o, z, z], [z, o, z], [z, z, o]]
    elif kind == "two-slit":
        rows = [[u1, u0, z], [u2, z, u0], [z, z, 2 * u2], [z, u2, u1]]
    elif kind == "pencil":
        rows = [[2 * u0, z, z], [z, z, 2 * u2], [u2, z, u0], [z, u2, u1]]
    else:
        rows = [[2 * u0, 2 * u1, z], [z, z, 2 * u2], [u2, z, u0], [z, u2, u1]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def standard_project(kind: str, x: ArrayLike) -> np.ndarray:
    """The standard direct projection ``pi_d^s(x)`` of Table 3 for (..., 4) points in the basis ``e``."""
    kind = _kind(kind)
    x = np.asarray(x, dtype=np.float64)
    x0, x1, x2, x3 = (x[..., i] for i in range(4))
    if kind == "pinhole":
        return np.stack([x0, x1, x2], axis=-1)
    if kind == "two-slit":
        return np.stack([x0 * x2, x1 * x3, x1 * x2], axis=-1)
    if kind == "pencil":
        return np.stack([x0 * x2, x1 * x2 - x0 * x3, x2 * x2], axis=-1)
    return np.stack([x0 * x2 + x1 * x3, x1 * x2 - x0 * x3, x2 * x2 + x3 * x3], axis=-1)
