"""Admissible linear maps: minimal polynomial, classification (Prop. 4, Table 2, Table 4), loci."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_float_array, describe
from .errors import NotAdmissibleError
from .lines import join

__all__ = [
    "DEFAULT_RTOL",
    "MinimalPolynomial",
    "AmbiguityLocus",
    "Classification",
    "ClassificationND",
    "minimal_polynomial",
    "classify",
    "classify_nd",
    "KINDS",
]

#: Relative tolerance of the rank and degree decisions; noise well below it is ignored.
DEFAULT_RTOL = 1e-7

#: The kinds :func:`classify` returns for a 4x4 admissible map (Table 2 of the seed).
KINDS = ("pinhole", "two-slit", "pencil", "oblique", "degenerate")


@dataclass(frozen=True)
class MinimalPolynomial:
    """Minimal polynomial of a square matrix, with its real or complex roots.

    ``coefficients`` are ``(c0, c1, ..., 1)`` (lowest degree first) of the monic polynomial of the
    original (unshifted) matrix; ``roots`` its roots (complex when ``discriminant < 0``).
    """

    degree: int
    coefficients: tuple[float, ...]
    roots: tuple[complex, ...]
    discriminant: float
    residual: float
    raw_discriminant: float = 0.0


@dataclass(frozen=True)
class AmbiguityLocus:
    """The ambiguity locus of a camera as projective subspaces.

    ``kind`` is one of ``"point"`` (pinhole centre), ``"lines"`` (two slits), ``"line"`` (pencil
    axis), ``"plane"`` (degenerate map) or ``"empty"`` (oblique). ``components`` holds one
    ``(k, 4)`` array of homogeneous points spanning each component; ``lines`` the Plücker
    coordinates of line components.
    """

    kind: str
    components: tuple[np.ndarray, ...] = ()

    @property
    def lines(self) -> tuple[np.ndarray, ...]:
        """Plücker ``(d; m)`` of each line component (normalized to unit length)."""
        out = []
        for c in self.components:
            if c.shape[0] == 2:
                xi = join(c[0], c[1])
                out.append(xi / np.linalg.norm(xi))
        return tuple(out)

    @property
    def point(self) -> np.ndarray | None:
        """The homogeneous point of a point locus (w = 1 when finite), else None."""
        if self.kind != "point":
            return None
        p = np.array(self.components[0][0], dtype=np.float64)
        if abs(p[3]) > 1e-12 * np.linalg.norm(p):
            return p / p[3]
        p[3] = 0.0
        return p / np.linalg.norm(p)

    def describe(self) -> str:
        """Human-readable description, e.g. for ``lincam classify``."""
        if self.kind == "empty":
            return "empty (no real point lies on two rays)"
        if self.kind == "point":
            p = self.point
            if abs(p[3]) > 0:
                return f"centre point ({_fmt(p[:3])})"
            return f"centre at infinity, direction ({_fmt(p[:3])})"
        parts = []
        for xi in self.lines:
            d, m = xi[:3], xi[3:]
            if np.linalg.norm(d) < 1e-12:
                parts.append(f"line at infinity (directions normal to ({_fmt(m)}))")
            else:
                p = np.cross(d, m) / np.dot(d, d)
                parts.append(f"line through ({_fmt(p)}) direction ({_fmt(d / np.linalg.norm(d))})")
        if self.kind == "plane":
            c = self.components[0]
            _, _, vt = np.linalg.svd(c)
            parts = [f"plane with equation ({_fmt(vt[-1])}) . X = 0"]
        name = {"lines": "slits", "line": "axis", "plane": "plane"}[self.kind]
        return f"{name}: " + "; ".join(parts)


def _fmt(v: np.ndarray) -> str:
    return ", ".join(f"{x:.6g}" for x in np.asarray(v))


@dataclass(frozen=True)
class Classification:
    """Result of :func:`classify`: ``A = basis @ reduced @ inv(basis)`` (up to ``sA + tI``)."""

    kind: str
    reduced: np.ndarray
    basis: np.ndarray
    eigenvalues: tuple[complex, ...]
    locus: AmbiguityLocus
    minimal_polynomial: MinimalPolynomial
    eigenspace_dims: tuple[int, ...] = field(default=())

    @property
    def is_camera(self) -> bool:
        """False for the degenerate kind (a plane of ambiguity: not a camera)."""
        return self.kind != "degenerate"


@dataclass(frozen=True)
class ClassificationND:
    """Result of :func:`classify_nd`: type ``A_k``, ``B_k`` or ``C`` of Table 4 and locus dimensions."""

    type: str
    k: int
    dimension: int
    locus_dims: tuple[int, ...]
    eigenvalues: tuple[complex, ...]
    minimal_polynomial: MinimalPolynomial


def _check_square(A: ArrayLike, name: str) -> np.ndarray:
    A = as_float_array(name, A, error=NotAdmissibleError)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] < 3:
        raise NotAdmissibleError(f"`{name}`: expected a square matrix of size >= 3 (4x4 for a camera), "
                                 f"got {describe(A)}")
    return A


def minimal_polynomial(A: ArrayLike, rtol: float = DEFAULT_RTOL) -> MinimalPolynomial:
    """Minimal polynomial of ``A`` up to degree 2, robust to noise and scale.

    ``A`` is shifted by ``tr(A)/n`` and scaled to unit norm (``A`` and ``sA + tI`` have the same
    lines), then the degree is the least ``k`` with ``I, B, ..., B^k`` linearly dependent, judged
    with relative tolerance ``rtol``. Degrees above 2 are reported as 3 (``roots`` empty): such a map
    is not a camera.

    Parameters
    ----------
    A : (n, n) array_like
    rtol : float
        Relative tolerance of the dependence test.

    Returns
    -------
    MinimalPolynomial

    Examples
    --------
    >>> minimal_polynomial(np.diag([2.0, 2, 5, 5])).roots
    ((2+0j), (5+0j))
    """
    A = _check_square(A, "A")
    n = A.shape[0]
    shift = np.trace(A) / n
    B = A - shift * np.eye(n)
    scale = np.linalg.norm(B)
    ref = max(np.linalg.norm(A), 1e-300)
    if scale <= rtol * ref:
        return MinimalPolynomial(1, (-shift, 1.0), (complex(shift),), 0.0, scale / ref)
    B = B / scale
    B2 = B @ B
    # B^2 = p B + q I (least squares over the entries), residual relative to |B^2|
    V = np.stack([B.ravel(), np.eye(n).ravel()], axis=1)
    coef, *_ = np.linalg.lstsq(V, B2.ravel(), rcond=None)
    p, q = coef
    resid = np.linalg.norm(B2.ravel() - V @ coef) / max(np.linalg.norm(B2), 1.0)
    if resid > max(rtol, 1e-12) * 10:
        return MinimalPolynomial(3, (), (), float("nan"), float(resid))
    disc = raw = p * p + 4 * q
    # a double root when the discriminant is zero to within the noise of the fit
    if abs(disc) <= 1e3 * rtol * (p * p + abs(q) + 1.0):
        disc = 0.0
    if disc >= 0:
        r = np.sqrt(disc)
        roots = (complex((p - r) / 2 * scale + shift), complex((p + r) / 2 * scale + shift))
    else:
        r = np.sqrt(-disc)
        roots = (complex(p / 2 * scale + shift, -r / 2 * scale), complex(p / 2 * scale + shift, r / 2 * scale))
    # monic polynomial of A: (X - r1)(X - r2)
    s = roots[0] + roots[1]
    pr = roots[0] * roots[1]
    return MinimalPolynomial(2, (float(pr.real), float(-s.real), 1.0), roots, float(disc * scale * scale),
                             float(resid), float(raw * scale * scale))


def _orth(M: np.ndarray, rank: int) -> np.ndarray:
    """Orthonormal basis (columns) of the dominant ``rank``-dimensional column space of ``M``."""
    u, _, _ = np.linalg.svd(M)
    return u[:, :rank]


def _complement(cols: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the orthogonal complement of the column span."""
    u, _, _ = np.linalg.svd(cols, full_matrices=True)
    return u[:, cols.shape[1]:]


def _rank(M: np.ndarray, rtol: float) -> int:
    s = np.linalg.svd(M, compute_uv=False)
    if s[0] == 0:
        return 0
    return int(np.sum(s > max(rtol, 1e-12) * 1e3 * s[0]))


def _normalize_points(P: np.ndarray) -> np.ndarray:
    """Scale homogeneous points (rows) so finite ones have w = 1, others unit length."""
    P = np.array(P, dtype=np.float64)
    for i, p in enumerate(P):
        if abs(p[3]) > 1e-9 * np.linalg.norm(p):
            P[i] = p / p[3]
        else:
            P[i] = p / np.linalg.norm(p)
    return P


def _line_points(cols: np.ndarray) -> np.ndarray:
    """Two nice homogeneous points spanning the projective line given by a (4, 2) basis."""
    # prefer the point with the largest w and a direction (w = 0) when the line is finite
    w = cols[3]
    if np.linalg.norm(w) > 1e-9 * np.linalg.norm(cols):
        a = cols @ (w / np.dot(w, w))  # w(a) = 1
        dvec = cols @ np.array([-w[1], w[0]])  # w(d) = 0
        return _normalize_points(np.stack([a, dvec]))
    return _normalize_points(cols.T)


def classify(A: ArrayLike, rtol: float = DEFAULT_RTOL) -> Classification:
    """Classify a 4x4 admissible map (Proposition 4 and Table 2 of the seed).

    =========================  ==============  ==========================  ============
    minimal polynomial         eigenspaces     reduced form                kind
    =========================  ==============  ==========================  ============
    (X-a)(X-b)                 dims 3 and 1    diag(a, a, a, b)            pinhole
    (X-a)(X-b)                 dims 2 and 2    diag(a, a, b, b)            two-slit
    (X-a)^2                    dim 2           diag(U, U)                  pencil
    (X-a)^2                    dim 3           diag(a, a, U)               degenerate
    X^2 - 2aX + a^2 + b^2      none real       diag(S, S)                  oblique
    =========================  ==============  ==========================  ============

    with ``U = [[a, 0], [1, a]]`` and ``S = [[a, -b], [b, a]]``.

    Parameters
    ----------
    A : (4, 4) array_like
    rtol : float
        Relative tolerance of the rank decisions (noisy matrices: raise it).

    Returns
    -------
    Classification
        ``kind``, ``reduced``, ``basis`` (the change of basis: ``A ~ basis @ reduced @ inv(basis)``),
        ``eigenvalues``, ``locus`` (centre point, slit lines, axis line, plane, or empty).

    Raises
    ------
    NotAdmissibleError
        Degree 1 (a multiple of the identity) or degree 3-4 (not a camera).

    Examples
    --------
    >>> classify(np.diag([0.0, 0, 1, 1])).kind
    'two-slit'
    """
    A = _check_square(A, "map")
    if A.shape != (4, 4):
        raise NotAdmissibleError(f"`map`: expected a 4x4 matrix, got {describe(A)}; use classify_nd "
                                 "for other dimensions")
    mp = minimal_polynomial(A, rtol)
    _check_degree(mp, A)
    n = 4
    I4 = np.eye(n)
    if mp.discriminant > 0:
        a, b = mp.roots[0].real, mp.roots[1].real
        P_b = (A - a * I4) / (b - a)  # projector on the b-eigenspace
        dim_b = int(round(np.trace(P_b)))
        dim_a = n - dim_b
        if dim_b not in (1, 2, 3):
            raise NotAdmissibleError(f"`map`: eigenspace dimensions {dim_a} and {dim_b} are not a camera's")
        if dim_b == 3:  # name the 3-dim eigenvalue a
            a, b = b, a
            P_b = I4 - P_b
            dim_a, dim_b = dim_b, dim_a
        Ea = _orth(I4 - P_b, dim_a)
        Eb = _orth(P_b, dim_b)
        basis = np.concatenate([Ea, Eb], axis=1)
        reduced = np.diag([a] * dim_a + [b] * dim_b)
        if dim_a == 3:
            kind = "pinhole"
            locus = AmbiguityLocus("point", (_normalize_points(Eb.T),))
        else:
            kind = "two-slit"
            locus = AmbiguityLocus("lines", (_line_points(Ea), _line_points(Eb)))
        return Classification(kind, reduced, basis, (complex(a), complex(b)), locus, mp, (dim_a, dim_b))
    if mp.discriminant == 0:
        a = mp.roots[0].real
        N = A - a * I4
        r = _rank(N, rtol)
        _, _, vt = np.linalg.svd(N)
        if r == 2:
            v0, v2 = vt[0], vt[1]
            v0n, v2n = N @ v0, N @ v2
            basis = np.stack([v0, v0n, v2, v2n], axis=1)
            U = np.array([[a, 0.0], [1.0, a]])
            reduced = np.block([[U, np.zeros((2, 2))], [np.zeros((2, 2)), U]])
            axis = _orth(np.stack([v0n, v2n], axis=1), 2)
            locus = AmbiguityLocus("line", (_line_points(axis),))
            return Classification("pencil", reduced, basis, (complex(a), complex(a)), locus, mp, (2,))
        if r == 1:
            v2 = vt[0]
            v3 = N @ v2
            kernel = vt[1:].T  # (4, 3), contains v3
            rest = kernel - np.outer(v3, v3 @ kernel) / np.dot(v3, v3)
            v01 = _orth(rest, 2)
            basis = np.stack([v01[:, 0], v01[:, 1], v2, v3], axis=1)
            reduced = np.diag([a, a, a, a])
            reduced[3, 2] = 1.0
            locus = AmbiguityLocus("plane", (_normalize_points(kernel.T),))
            return Classification("degenerate", reduced, basis, (complex(a), complex(a)), locus, mp, (3,))
        if mp.raw_discriminant != 0.0:
            # a nearly double root whose nilpotent part has full rank: decide on the discriminant's sign
            return classify(A, rtol * 1e-6)
        raise NotAdmissibleError(f"`map`: nilpotent part of rank {r} is not a camera's")
    # complex roots a +- ib: J = (A - aI)/b has J^2 = -I
    a, b = mp.roots[1].real, mp.roots[1].imag
    J = (A - a * I4) / b
    E = I4
    v0 = E[:, int(np.argmax(np.linalg.norm(J, axis=0)))]
    v1 = J @ v0
    comp = _complement(np.stack([v0, v1], axis=1))
    v2 = comp[:, 0]
    v3 = J @ v2
    basis = np.stack([v0, v1, v2, v3], axis=1)
    S = np.array([[a, -b], [b, a]])
    reduced = np.block([[S, np.zeros((2, 2))], [np.zeros((2, 2)), S]])
    return Classification("oblique", reduced, basis, mp.roots, AmbiguityLocus("empty"), mp, ())


def _check_degree(mp: MinimalPolynomial, A: np.ndarray) -> None:
    if mp.degree == 1:
        raise NotAdmissibleError(
            f"`map`: not admissible: it is a multiple of the identity ({mp.roots[0].real:.6g} I; minimal "
            "polynomial of degree 1), so x v Ax is never a line")
    if mp.degree > 2:
        raise NotAdmissibleError(
            "`map`: not admissible: its minimal polynomial has degree 3 or 4 (a camera's has degree 2; "
            f"the fit of A^2 on span(A, I) leaves a relative residual {mp.residual:.3g}); "
            f"eigenvalues {np.round(np.linalg.eigvals(A), 6).tolist()}")


def classify_nd(A: ArrayLike, rtol: float = DEFAULT_RTOL) -> ClassificationND:
    """Classify an admissible map of R^{d+1}, d >= 2 (appendix B, Table 4 of the seed).

    ======  ==================================  ==========================================
    type    minimal polynomial                  dimensions of the ambiguity locus
    ======  ==================================  ==========================================
    A_1     (X-a)(X-b), eigenspace dims 1, d    0 (a point: the centre)
    A_k     (X-a)(X-b), eigenspace dims k, d+1-k  k-1 and d-k
    B_k     (X-a)^2, k Jordan blocks of size 2  d-k
    C       no real root (d + 1 even)           -1 (empty)
    ======  ==================================  ==========================================

    Parameters
    ----------
    A : (d+1, d+1) array_like

    Returns
    -------
    ClassificationND

    Examples
    --------
    >>> classify_nd(np.diag([0.0, 0, 1, 1, 1])).type
    'A_2'
    """
    A = _check_square(A, "map")
    n = A.shape[0]
    d = n - 1
    mp = minimal_polynomial(A, rtol)
    _check_degree(mp, A)
    if mp.discriminant > 0:
        a, b = mp.roots[0].real, mp.roots[1].real
        dim_b = int(round(np.trace((A - a * np.eye(n)) / (b - a))))
        k = min(dim_b, n - dim_b)
        if k < 1:
            raise NotAdmissibleError(f"`map`: eigenspace dimensions {n - dim_b} and {dim_b} are not a camera's")
        dims = (0,) if k == 1 else (k - 1, d - k)
        return ClassificationND(f"A_{k}", k, d, dims, mp.roots, mp)
    if mp.discriminant == 0:
        k = _rank(A - mp.roots[0].real * np.eye(n), rtol)
        return ClassificationND(f"B_{k}", k, d, (d - k,), mp.roots, mp)
    return ClassificationND("C", n // 2, d, (-1,), mp.roots, mp)
