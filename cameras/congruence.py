"""Linear line congruences (Section 3.1, Table 1, Prop. 5) and Yu-McMillan's General Linear Cameras."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_float_array, describe
from .admissible import classify
from .errors import CameraError, NotAdmissibleError
from .lines import homogeneous, is_line, join, plucker_matrix, star

__all__ = ["LinearCongruence", "glc_congruence", "glc_rays"]


def _nullspace(M: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Orthonormal basis (rows) of the null space of M, with a relative singular value threshold."""
    _, s, vt = np.linalg.svd(M)
    rank = int(np.sum(s > rtol * (s[0] if s.size else 1.0)))
    return vt[rank:]


def _common_point(lines: np.ndarray, rtol: float = 1e-9) -> np.ndarray | None:
    """The homogeneous point on all lines (x x d = w m for each), or None."""
    rows = []
    for xi in lines:
        d, m = xi[:3], xi[3:]
        cx = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        rows.append(np.concatenate([-cx, -m[:, None]], axis=1))
    ns = _nullspace(np.concatenate(rows), rtol)
    return ns[0] if ns.shape[0] == 1 else None


@dataclass(frozen=True)
class LinearCongruence:
    """A linear line congruence: the lines of a projective subspace ``H`` of Plücker space.

    ``basis`` holds Plücker ``(d; m)`` rows spanning ``H`` (4 rows for a P^3, 3 for a bundle);
    ``conjugate`` the rows spanning ``H° = {x : <x, h*> = 0 for all h in H}``. ``kind`` is the camera
    type: ``"two-slit"`` (hyperbolic: two real points of ``H° ∩ G``, the slits), ``"pencil"``
    (parabolic: one, the axis), ``"oblique"`` (elliptic: none), ``"degenerate"`` (``H°`` inside G),
    or ``"pinhole"`` (a bundle of lines through ``centre``).
    """

    basis: np.ndarray
    conjugate: np.ndarray
    kind: str
    special_lines: tuple[np.ndarray, ...] = ()
    centre: np.ndarray | None = None

    @classmethod
    def from_lines(cls, lines: ArrayLike, rtol: float = 1e-9) -> LinearCongruence:
        """The congruence spanned by 3 or 4 lines, typed by the real points of ``H° ∩ G`` (Table 1).

        Parameters
        ----------
        lines : (3, 6) or (4, 6) array_like
            Plücker coordinates ``(d; m)``; each must be a line (``d . m = 0``).

        Raises
        ------
        CameraError
            Screws among the lines, three lines that do not pass through one point, four lines that
            span less than a P^2, or coplanar lines (a line field: not a camera).
        """
        L = as_float_array("lines", lines)
        if L.ndim != 2 or L.shape[1] != 6 or L.shape[0] not in (3, 4):
            raise CameraError(f"`lines`: expected 3 or 4 Plücker lines (shape (3, 6) or (4, 6)), got {describe(L)}")
        bad = ~is_line(L, 1e-8)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise CameraError(f"`lines[{i}]`: expected a line (d . m = 0), got a screw with d . m = "
                              f"{np.dot(L[i, :3], L[i, 3:]):.3g}")
        Ln = L / np.linalg.norm(L, axis=1, keepdims=True)
        s = np.linalg.svd(Ln, compute_uv=False)
        rank = int(np.sum(s > 1e-9 * s[0]))
        if rank == 4:
            return cls._from_p3(Ln, rtol)
        if rank == 3:
            C = _common_point(Ln)
            if C is None:
                raise CameraError("`lines`: the lines span a P^2 but do not pass through one point (three skew "
                                  "lines give a regulus, coplanar lines a line field): not a camera")
            C = C / C[3] if abs(C[3]) > 1e-12 else C / np.linalg.norm(C)
            _, _, vt = np.linalg.svd(Ln)
            H = vt[:3]
            return cls(H, _nullspace(np.stack([star(h) for h in H]), 1e-9), "pinhole", (), C)
        raise CameraError(f"`lines`: the lines span only a projective space of dimension {rank - 1}; "
                          "a congruence needs 4 independent lines (or 3 through one point)")

    @classmethod
    def _from_p3(cls, Ln: np.ndarray, rtol: float) -> LinearCongruence:
        _, _, vt = np.linalg.svd(Ln)
        H = vt[:4]
        Hc = _nullspace(np.stack([star(h) for h in H]), 1e-9)
        h1, h2 = Hc[0], Hc[1]
        q11 = np.dot(h1[:3], h1[3:])
        q22 = np.dot(h2[:3], h2[3:])
        q12 = 0.5 * (np.dot(h1[:3], h2[3:]) + np.dot(h2[:3], h1[3:]))
        if max(abs(q11), abs(q22), abs(q12)) <= 1e-10:
            return cls(H, Hc, "degenerate")
        disc = q12 * q12 - q11 * q22
        tol = 1e-9 * (q11 * q11 + q22 * q22 + q12 * q12)
        # roots of q11 a^2 + 2 q12 a b + q22 b^2 = 0 as (a, b)
        if abs(q11) >= abs(q22):
            def root(r: float) -> np.ndarray:
                return (-q12 + r) / q11 * h1 + h2
        else:
            def root(r: float) -> np.ndarray:
                return h1 + (-q12 + r) / q22 * h2
        if disc > tol:
            r = np.sqrt(disc)
            lines = tuple(x / np.linalg.norm(x) for x in (root(r), root(-r)))
            return cls(H, Hc, "two-slit", lines)
        if disc >= -tol:
            x = root(0.0)
            return cls(H, Hc, "pencil", (x / np.linalg.norm(x),))
        return cls(H, Hc, "oblique")

    @classmethod
    def from_map(cls, A: ArrayLike) -> LinearCongruence:
        """The congruence ``L_A`` of an admissible map: the span of ``x v Ax`` for generic ``x``."""
        A = as_float_array("map", A, (4, 4))
        c = classify(A)
        if c.kind == "pinhole":
            C = c.locus.point
            E = np.eye(4)
            lines = np.stack([join(E[i], C) for i in range(4)])
            lines = lines[np.argsort(-np.linalg.norm(lines, axis=1))[:3]]
            return cls.from_lines(lines)
        rng = np.random.default_rng(12345)
        X = rng.standard_normal((8, 4))
        return cls.from_lines(_span_rows(join(X, X @ A.T), 4))

    def to_map(self) -> np.ndarray:
        """An admissible map inducing this congruence (Prop. 5): ``A`` with ``W(h°) A`` antisymmetric.

        For every ``h°`` in ``H°`` the incidence ``<x v Ax, h°*> = x^T W(h°) A x`` must vanish for all
        ``x``; the solutions form ``span(I, A0)`` and ``A0`` is returned. A bundle gives ``C w^T``.
        """
        if self.kind == "degenerate":
            raise NotAdmissibleError("`lines`: degenerate congruence (H° lies in the Plücker quadric): not a camera")
        if self.kind == "pinhole":
            C = self.centre
            w = np.array([0.0, 0, 0, 1]) if abs(C[3]) > 0 else np.append(C[:3], 1.0)
            return np.outer(C, w)
        rows = []
        for h in self.conjugate:
            W = plucker_matrix(h)
            # symmetric part of W A, as linear equations in vec(A) (row-major)
            for i in range(4):
                for j in range(i, 4):
                    r = np.zeros((4, 4))
                    r[:, j] += W[i, :]  # (W A)_ij = sum_k W_ik A_kj
                    r[:, i] += W[j, :]  # (W A)_ji
                    rows.append(r.ravel())
        ns = _nullspace(np.array(rows), 1e-9)
        if ns.shape[0] != 2:
            raise NotAdmissibleError(f"`lines`: expected a 2-dimensional family of maps sA + tI, found dimension "
                                     f"{ns.shape[0]}")
        eye = np.eye(4).ravel() / 2.0
        # the component orthogonal to I
        B = ns - np.outer(ns @ eye, eye)
        A0 = B[int(np.argmax(np.linalg.norm(B, axis=1)))]
        A0 = A0.reshape(4, 4)
        return A0 / np.linalg.norm(A0)

    def contains(self, xi: ArrayLike, tol: float = 1e-9) -> np.ndarray:
        """True for lines of the congruence (in ``H``: reciprocal product zero with all of ``H°``)."""
        xi = np.asarray(xi, dtype=np.float64)
        r = xi @ np.stack([star(h) for h in self.conjugate]).T
        return (np.max(np.abs(r), axis=-1) <= tol * np.linalg.norm(xi, axis=-1)) & is_line(xi, 1e-8)


def _span_rows(P: np.ndarray, k: int) -> np.ndarray:
    """``k`` of the rows of ``P`` spanning its row space (greedy, best conditioned first)."""
    Pn = P / np.linalg.norm(P, axis=1, keepdims=True)
    chosen = [int(np.argmax(np.linalg.norm(P, axis=1)))]
    while len(chosen) < k:
        Q, _ = np.linalg.qr(Pn[chosen].T)
        resid = np.linalg.norm(Pn - (Pn @ Q) @ Q.T, axis=1)
        resid[chosen] = -1
        chosen.append(int(np.argmax(resid)))
    return P[chosen]


def glc_rays(generators: ArrayLike, weights: ArrayLike, world_from_glc: ArrayLike | None = None) -> np.ndarray:
    """Plücker lines of GLC rays: affine combinations (barycentric ``weights``, (N, 3)) of the generators.

    Parameters
    ----------
    generators : (3, 4) array_like
        ``(s, t, u, v)``: the ray through ``(s, t, 0)`` and ``(u, v, 1)``.
    weights : (N, 3) array_like
    world_from_glc : (4, 4) array_like, optional

    Returns
    -------
    (N, 6) ndarray
    """
    G = as_float_array("rays", generators, (3, 4))
    w = np.asarray(weights, dtype=np.float64)
    stuv = w @ G
    a = homogeneous(np.concatenate([stuv[:, :2], np.zeros((len(stuv), 1))], axis=1))
    b = homogeneous(np.concatenate([stuv[:, 2:], np.ones((len(stuv), 1))], axis=1))
    if world_from_glc is not None:
        T = as_float_array("world_from_glc", world_from_glc, (4, 4))
        a, b = a @ T.T, b @ T.T
    return join(a, b)


def glc_congruence(generators: ArrayLike, world_from_glc: ArrayLike | None = None) -> LinearCongruence:
    """Yu and McMillan's General Linear Camera of three generator rays, as a linear congruence.

    The Plücker coordinates of all affine combinations span a P^3 for generic generators (a P^2, a
    bundle, when they meet in one point). XSlit, pencil and bilinear GLCs come out as two-slit, pencil
    and oblique; pinhole and orthographic GLCs as bundles.

    Examples
    --------
    >>> glc_congruence([[0, 0, 0, 0], [1, 0, 1, 0], [0, 1, 0, 1]]).kind  # three parallel rays
    'pinhole'
    """
    W = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1 / 3, 1 / 3, 1 / 3], [0.5, 0.5, 0], [0, 0.5, 0.5],
                  [0.5, 0, 0.5], [0.2, 0.3, 0.5], [0.6, -0.1, 0.5], [-0.3, 0.8, 0.5]])
    P = glc_rays(generators, W, world_from_glc)
    Pn = P / np.linalg.norm(P, axis=1, keepdims=True)
    s = np.linalg.svd(Pn, compute_uv=False)
    rank = int(np.sum(s > 1e-9 * s[0]))
    if rank == 3:
        C = _common_point(Pn)
        if C is None:
            raise CameraError("`rays`: the generator rays span a line field, not a camera")
        return LinearCongruence.from_lines(_span_rows(Pn, 3))
    if rank != 4:
        raise CameraError(f"`rays`: the generator rays span a space of rank {rank}, not a camera")
    return LinearCongruence.from_lines(_span_rows(Pn, 4))
