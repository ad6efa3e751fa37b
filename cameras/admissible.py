"""Admissible linear maps: minimal polynomial, classification (Prop. 4, Table 2, Table 4), loci."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_float_array, describe
from .errors import IllConditionedWarning, NotAdmissibleError
from .lines import join

__all__ = [
    "DEFAULT_RTOL",
    "WARN_CONDITION",
    "MinimalPolynomial",
    "AmbiguityLocus",
    "Classification",
    "ClassificationND",
    "minimal_polynomial",
    "classify",
    "classify_nd",
    "conditioning_frame",
    "KINDS",
]

#: Relative tolerance of the rank and degree decisions; noise well below it is ignored.
DEFAULT_RTOL = 1e-7

#: :func:`classify` warns (:class:`IllConditionedWarning`) when the squared condition number of its decision
#: times the effective tolerance exceeds this (within a factor 100 of a map whose kind the tolerance
#: cannot decide: a two-slit or pinhole of condition ``kappa`` is ``1 / kappa^2`` from a double root).
WARN_CONDITION = 1e-3

_EPS = float(np.finfo(np.float64).eps)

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
    #: The affine frame ``F`` (4x4) the map was classified in: ``F^-1 A F`` (see :func:`conditioning_frame`).
    frame: np.ndarray = field(default_factory=lambda: np.eye(4))
    #: Condition number of the decision (1 = ideal; large = close to another kind or to a degenerate map).
    condition: float = 1.0
    #: Relative float64 rounding error of the map in that frame, from the rounding of ``A``'s entries.
    noise: float = 0.0
    #: The tolerance actually used: ``max(rtol, 100 noise)``.
    tolerance: float = DEFAULT_RTOL

    @property
    def is_camera(self) -> bool:
        """False for the degenerate kind (a plane of ambiguity: not a camera)."""
        return self.kind != "degenerate"

    @property
    def type(self) -> str:
        """The kind as camera files name it: :attr:`kind`, refined to ``"orthographic"`` (a pinhole whose centre
        is at infinity) and ``"pushbroom"`` (a two-slit map with a slit at infinity)."""
        if self.kind == "pinhole":
            p = self.locus.point
            if p is not None and abs(p[3]) <= 1e-12 * np.linalg.norm(p[:3]):
                return "orthographic"
        if self.kind == "two-slit" and any(np.linalg.norm(x[:3]) < 1e-9 * np.linalg.norm(x) for x in self.locus.lines):
            return "pushbroom"
        return self.kind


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
    A, e = _pow2_normalize(A)
    if e is None:
        return MinimalPolynomial(1, (0.0, 1.0), (0j,), 0.0, 0.0)
    return _rescale_mp(_minimal_polynomial(A, rtol), np.ldexp(1.0, e))


def _pow2_normalize(A: np.ndarray) -> tuple[np.ndarray, int | None]:
    """``A / 2^e`` with the largest entry in [0.5, 1) (exact: no rounding), and ``e`` (None for A = 0)."""
    m = float(np.max(np.abs(A)))
    if m == 0.0:
        return A, None
    e = int(np.frexp(m)[1])
    return np.ldexp(A, -e), e


def _rescale_mp(mp: MinimalPolynomial, sigma: float) -> MinimalPolynomial:
    """The minimal polynomial of ``sigma A`` from that of ``A``."""
    sg = np.float64(sigma)
    with np.errstate(over="ignore", invalid="ignore"):
        roots = tuple(complex(r) * sigma for r in mp.roots)
        coef = tuple(float(c * sg ** (len(mp.coefficients) - 1 - i)) for i, c in enumerate(mp.coefficients))
        return MinimalPolynomial(mp.degree, coef, roots, float(mp.discriminant * sg * sg), mp.residual,
                                 float(mp.raw_discriminant * sg * sg))


def _minimal_polynomial(A: np.ndarray, rtol: float, noise: float = 0.0,
                        exact_sign: bool = False) -> MinimalPolynomial:
    """The degree-<=2 minimal polynomial of ``A`` (largest entry about 1).

    ``noise`` is an absolute bound on the rounding error of ``A``'s entries (Frobenius norm); the
    decisions allow for it on top of ``rtol``. ``exact_sign`` decides distinct/complex roots on the sign of
    the discriminant alone (no double root).
    """
    n = A.shape[0]
    shift = np.trace(A) / n
    B = A - shift * np.eye(n)
    scale = np.linalg.norm(B)
    ref = max(np.linalg.norm(A), 1e-300)
    if scale <= rtol * ref + 100 * noise:
        return MinimalPolynomial(1, (-shift, 1.0), (complex(shift),), 0.0, scale / ref)
    nrel = noise / scale
    B = B / scale
    B2 = B @ B
    # B^2 = p B + q I (least squares over the entries), residual relative to |B^2|
    V = np.stack([B.ravel(), np.eye(n).ravel()], axis=1)
    coef, *_ = np.linalg.lstsq(V, B2.ravel(), rcond=None)
    p, q = coef
    resid = np.linalg.norm(B2.ravel() - V @ coef) / max(np.linalg.norm(B2), 1.0)
    if resid > max(rtol, 1e-12) * 10 + 100 * nrel:
        return MinimalPolynomial(3, (), (), float("nan"), float(resid))
    disc = raw = p * p + 4 * q
    # a double root when the discriminant is zero to within the noise of the fit
    if not exact_sign and abs(disc) <= (10 * rtol + 30 * nrel) * (p * p + abs(q) + 1.0):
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


def _rank(M: np.ndarray, rtol: float, nrel: float = 0.0) -> int:
    """Numerical rank; ``nrel`` is the relative noise of the matrix the (shifted) ``M`` came from."""
    s = np.linalg.svd(M, compute_uv=False)
    if s[0] == 0:
        return 0
    return int(np.sum(s > (max(rtol, 1e-12) * 1e3 + 10 * np.sqrt(nrel)) * s[0]))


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


def _affine_inverse(F: np.ndarray) -> np.ndarray:
    """Inverse of an affine 4x4 ``[[L, c], [0, 1]]``."""
    Li = np.linalg.inv(F[:3, :3])
    out = np.eye(4)
    out[:3, :3] = Li
    out[:3, 3] = -Li @ F[:3, 3]
    return out


def _frame_cost(B: np.ndarray) -> tuple[float, float]:
    """``|D_s^-1 B D_s|_F / sigma_2(D_s^-1 B D_s)`` at the balancing scale ``s`` of the xyz axes, and ``s``.

    With ``B = [[M, f], [r^T, k]]`` the scale turns ``f`` into ``f / s`` and ``r`` into ``s r``. When
    ``sqrt(|f| |r|)`` exceeds ``|M|`` (a far or oversized frame), ``s^2 = |f| / |r|`` balances them;
    otherwise ``s`` moves as little as possible from 1 into the interval where neither exceeds ``|M|``
    (so a structural ``f`` or ``r`` is never scaled down to nothing).
    """
    f, r = B[:3, 3], B[3, :3]
    nf, nr = float(np.linalg.norm(f)), float(np.linalg.norm(r))
    m = float(np.sqrt(np.linalg.norm(B[:3, :3]) ** 2 + B[3, 3] ** 2))
    if nf * nr > m * m:
        s = float(np.sqrt(nf / nr))
    else:
        lo = nf / m if m > 0 else 0.0
        hi = m / nr if nr > 0 else np.inf
        s = float(min(max(1.0, lo), hi)) if lo <= hi else float(np.sqrt(nf / nr))
    if not (np.isfinite(s) and s > 0):
        s = 1.0
    D = np.array([s, s, s, 1.0])
    Bs = B * D[None, :] / D[:, None]
    sv = np.linalg.svd(Bs, compute_uv=False)
    # relative to the second singular value: conjugation can shrink a nilpotent part towards zero, which
    # must not count as an improvement
    return (float(np.linalg.norm(Bs) / sv[1]) if sv[1] > 1e-10 * sv[0] else float("inf")), s


def conditioning_frame(A: ArrayLike, frame: ArrayLike | None = None, rtol: float = DEFAULT_RTOL,
                       iterations: int = 6) -> np.ndarray:
    """An affine frame ``F`` (translation and uniform scale on top of ``frame``) in which ``F^-1 A F`` is
    well balanced, so that its classification does not depend on where the camera is or how big it is.

    The lines ``x v Ax`` are carried to ``F^-1 x v F^-1 A x`` by the change of frame, so the kind of
    ``F^-1 A F`` is the kind of ``A``. Writing the traceless part ``B = [[M, f], [r^T, k]]``, moving the
    origin to ``c`` changes it to ``[[M - c r^T, f(c)], [r^T, k + r.c]]`` with
    ``f(c) = f + (M - kI) c - c (r.c)`` (zero when ``(c, 1)`` is an eigenvector: a point of the centre,
    a slit or the axis), and scaling lengths by ``s`` turns ``f`` into ``f / s`` and ``r`` into ``s r``.
    Each step takes the translation that minimises ``|M - c r^T|^2 + (k + r.c)^2`` (closed form; exact
    for a map that is a translate of a well-balanced one) or the least-squares root of the linear part
    of ``f`` (exact when ``r = 0``: pinhole, orthographic), then the scale ``s^2 = |f| / |r|``; a step is
    kept only when it lowers ``kappa^2 max(rtol, 4 eps gamma)``, with ``kappa = |D_s^-1 B D_s|_F / sigma_2``
    (the second singular value: conjugating can shrink a nilpotent part towards zero, which is no
    improvement) and ``gamma`` the growth of the entrywise rounding of ``A`` in the new frame (so a frame
    that only trades balance for rounding noise above the tolerance is not taken).

    Parameters
    ----------
    A : (4, 4) array_like
        The map (world coordinates).
    frame : (4, 4) array_like, optional
        A first frame (e.g. a camera's retina frame); default the identity.
    rtol : float
        The tolerance the classification will use (weighs balance against rounding noise).
    iterations : int
        Largest number of refinement steps.

    Returns
    -------
    (4, 4) ndarray
        Affine ``F`` (last row ``0 0 0 1``): world point ``F x`` for frame point ``x``.
    """
    A = np.asarray(A, dtype=np.float64)
    F = np.eye(4) if frame is None else np.array(frame, dtype=np.float64)
    I4 = np.eye(4)
    absA = np.abs(A)
    B0 = A - np.trace(A) / 4 * I4

    def amplification(G: np.ndarray) -> float:
        """How much entrywise rounding of ``A`` grows, relative to the map, in frame ``G``."""
        Gi = _affine_inverse(G)
        return float(np.linalg.norm(np.abs(Gi) @ absA @ np.abs(G)) / max(np.linalg.norm(Gi @ B0 @ G), 1e-300))

    for _ in range(iterations):
        Ac, e = _pow2_normalize(_affine_inverse(F) @ A @ F)
        if e is None:
            break
        B = Ac - np.trace(Ac) / 4 * I4
        cost0, s0 = _frame_cost(B)
        cost0 = cost0 * cost0 * max(rtol, 4 * _EPS * amplification(F))
        M, f, r, k = B[:3, :3], B[:3, 3], B[3, :3], B[3, 3]
        cands = [np.zeros(3)]
        nr = np.linalg.norm(r)
        if nr > 0:
            G = nr * nr * np.eye(3) + np.outer(r, r)
            cands.append(np.linalg.solve(G, M @ r - k * r))
        cands.append(np.linalg.lstsq(M - k * np.eye(3), -f, rcond=None)[0])
        best = None
        for c in cands:
            T = I4.copy()
            T[:3, 3] = c
            Bc = _affine_inverse(T) @ B @ T
            cost, s = _frame_cost(Bc)
            step = np.diag([s, s, s, 1.0])
            step[:3, 3] = c
            cost = cost * cost * max(rtol, 4 * _EPS * amplification(F @ step))
            if np.isfinite(cost) and (best is None or cost < best[0]):
                best = (cost, c, s)
        if best is None or not np.isfinite(cost0):
            break  # rank <= 1 (a degenerate map or noise): no frame is better than another
        cost, c, s = best
        improved = cost < 0.999 * cost0
        if not improved:
            c, s = np.zeros(3), s0
            if abs(np.log(s)) < 1e-3:
                break
        step = np.diag([s, s, s, 1.0])
        step[:3, 3] = c
        F = F @ step
        if not improved:
            break
    return F


def classify(A: ArrayLike, rtol: float = DEFAULT_RTOL, *, frame: ArrayLike | None = None,
             warn: bool = True, entry_eps: float | None = None) -> Classification:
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

    The decision is made on a conditioned copy of the map: ``A / 2^e`` (exact, any overall scale),
    moved to the affine frame of :func:`conditioning_frame` (``F^-1 A F``: same kind, entries
    balanced wherever the camera is and whatever its size), so translating, rotating or scaling a camera
    does not change its kind. The rounding of ``A``'s own entries, carried into that frame, is added to
    the tolerance (``noise``); a map whose decision is fragile (condition number times tolerance above
    :data:`WARN_CONDITION`) gets an :class:`IllConditionedWarning` naming its condition number.

    Parameters
    ----------
    A : (4, 4) array_like
    rtol : float
        Relative tolerance of the rank decisions, in the conditioned frame (noisy matrices: raise it).
    frame : (4, 4) array_like, optional
        A first affine frame for the conditioning (a camera passes its retina frame).
    warn : bool
        Emit the :class:`IllConditionedWarning` (default True).
    entry_eps : float, optional
        Relative rounding of ``A``'s entries: float64's ``eps`` by default; ``2^-24`` for a map that went
        through float32 (e.g. a Mitsuba parameter).

    Returns
    -------
    Classification
        ``kind``, ``reduced``, ``basis`` (the change of basis: ``A = basis @ reduced @ inv(basis)``),
        ``eigenvalues``, ``locus`` (centre point, slit lines, axis line, plane, or empty), ``frame``,
        ``condition``, ``noise``.

    Raises
    ------
    NotAdmissibleError
        Degree 1 (a multiple of the identity) or degree 3-4 (not a camera).

    Examples
    --------
    >>> classify(np.diag([0.0, 0, 1, 1])).kind
    'two-slit'
    >>> classify(1e300 * np.diag([0.0, 0, 1, 1])).kind
    'two-slit'
    """
    A = _check_square(A, "map")
    if A.shape != (4, 4):
        raise NotAdmissibleError(f"`map`: expected a 4x4 matrix, got {describe(A)}; use classify_nd "
                                 "for other dimensions")
    if frame is not None:
        frame = as_float_array("frame", frame, error=NotAdmissibleError)
        if frame.shape != (4, 4) or not np.allclose(frame[3], [0, 0, 0, 1]) or \
                abs(np.linalg.det(frame[:3, :3])) == 0:
            raise NotAdmissibleError(f"`frame`: expected an invertible affine 4x4 (last row 0 0 0 1), got "
                                     f"{describe(frame)}")
    An, e = _pow2_normalize(A)
    if e is None:
        raise NotAdmissibleError("`map`: not admissible: it is the zero matrix (a multiple of the identity, "
                                 "minimal polynomial of degree 1), so x v Ax is never a line")
    F = conditioning_frame(An, frame, rtol)
    Fi = _affine_inverse(F)
    Ac = Fi @ An @ F
    # rounding of A's entries (and of the products) carried into the frame, in absolute terms
    eps_a = _EPS if entry_eps is None else max(float(entry_eps), _EPS)
    err = 4 * eps_a * (np.abs(Fi) @ np.abs(An) @ np.abs(F)) + 4 * _EPS * np.abs(Ac)
    Ac, e2 = _pow2_normalize(Ac)
    if e2 is None:
        raise NotAdmissibleError("`map`: not admissible: it is zero in its own frame")
    noise = float(np.linalg.norm(np.ldexp(err, -e2)))
    sigma = float(np.ldexp(1.0, e + e2))
    bc = np.linalg.norm(Ac - np.trace(Ac) / 4 * np.eye(4))
    nrel = noise / bc if bc > 0 else 0.0
    if 1e-2 < nrel < np.inf and bc > 1e-6:
        digits = "float32 (7 digits)" if eps_a > 1e-10 else "16 digits"
        raise NotAdmissibleError(
            f"`map`: cannot be classified: rounding its entries to {digits} leaves it uncertain to {nrel:.1e} "
            f"relative in its own frame (a camera whose geometry is roughly {np.sqrt(nrel / eps_a):.0e} times "
            "smaller than its distance from the origin, or nearly degenerate); build it closer to the origin, "
            "or give its map in float64")
    c = _classify_core(Ac, rtol, noise, A)
    tol = max(rtol, nrel)
    # back to A's frame and scale: A = (F basis D) (sigma reduced) (F basis D)^-1, with D keeping the
    # Jordan blocks' unit entries
    red = c.reduced * sigma
    D = np.ones(4)
    for i in range(3):
        if c.reduced[i + 1, i] == 1.0 and c.reduced[i, i] == c.reduced[i + 1, i + 1]:
            red[i + 1, i] = 1.0
            D[i + 1] = sigma
    basis = (F @ c.basis) * D
    comps = tuple(_normalize_points((F @ comp.T).T) for comp in c.locus.components)
    locus = AmbiguityLocus(c.locus.kind, comps)
    out = Classification(c.kind, red, basis, tuple(complex(v) * sigma for v in c.eigenvalues), locus,
                         _rescale_mp(c.minimal_polynomial, sigma), c.eigenspace_dims, F, c.condition, nrel,
                         max(rtol, 100 * nrel))
    if warn and c.kind != "degenerate" and c.condition ** 2 * tol > WARN_CONDITION:
        if c.condition ** 2 * rtol > WARN_CONDITION:
            msg = (f"`map`: nearly degenerate {c.kind} map: condition number {c.condition:.3g} (a relative change "
                   f"of about {1 / c.condition ** 2:.1e} in the map, in its own frame, could change its kind; "
                   f"tolerance {rtol:.1e}: pass a smaller rtol to decide it more finely)")
        else:
            msg = (f"`map`: imprecise {c.kind} map: its float64 entries fix it only to {nrel:.1e} relative in its "
                   f"own frame (condition number {c.condition:.3g}): the camera is roughly {np.sqrt(nrel / _EPS):.0e} "
                   "times farther from the origin than its size; its kind is decided, its geometry is that uncertain")
        warnings.warn(IllConditionedWarning(msg), stacklevel=2)
    return out


def _classify_core(A: np.ndarray, rtol: float, noise: float, original: np.ndarray,
                   exact_sign: bool = False) -> Classification:
    """Classification of a conditioned map (largest entry about 1); ``noise`` as for the min. polynomial."""
    mp = _minimal_polynomial(A, rtol, noise, exact_sign)
    _check_degree(mp, original)
    n = 4
    I4 = np.eye(n)
    bnorm = np.linalg.norm(A - np.trace(A) / 4 * I4)
    nrel = noise / bnorm if bnorm > 0 else 0.0
    if mp.discriminant > 0:
        a, b = mp.roots[0].real, mp.roots[1].real
        cond = 2 * np.linalg.norm(A - (a + b) / 2 * I4, 2) / abs(b - a)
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
        return Classification(kind, reduced, basis, (complex(a), complex(b)), locus, mp, (dim_a, dim_b),
                              condition=float(cond))
    if mp.discriminant == 0:
        a = mp.roots[0].real
        N = A - a * I4
        r = _rank(N, rtol, nrel)
        _, sv, vt = np.linalg.svd(N)
        if r == 2:
            v0, v2 = vt[0], vt[1]
            v0n, v2n = N @ v0, N @ v2
            basis = np.stack([v0, v0n, v2, v2n], axis=1)
            U = np.array([[a, 0.0], [1.0, a]])
            reduced = np.block([[U, np.zeros((2, 2))], [np.zeros((2, 2)), U]])
            axis = _orth(np.stack([v0n, v2n], axis=1), 2)
            locus = AmbiguityLocus("line", (_line_points(axis),))
            return Classification("pencil", reduced, basis, (complex(a), complex(a)), locus, mp, (2,),
                                  condition=float(sv[0] / sv[1]))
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
            return Classification("degenerate", reduced, basis, (complex(a), complex(a)), locus, mp, (3,),
                                  condition=float(sv[0] / sv[1]) if sv[1] > 0 else float("inf"))
        if mp.raw_discriminant != 0.0:
            # a nearly double root whose nilpotent part has full rank: decide on the discriminant's sign
            return _classify_core(A, rtol, noise, original, exact_sign=True)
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
    return Classification("oblique", reduced, basis, mp.roots, AmbiguityLocus("empty"), mp, (),
                          condition=float(np.linalg.norm(J, 2)))


def _check_degree(mp: MinimalPolynomial, A: np.ndarray) -> None:
    if mp.degree == 1:
        raise NotAdmissibleError(
            f"`map`: not admissible: it is a multiple of the identity ({np.trace(A) / len(A):.6g} I; minimal "
            "polynomial of degree 1), so x v Ax is never a line")
    if mp.degree > 2:
        raise NotAdmissibleError(
            "`map`: not admissible: its minimal polynomial has degree 3 or 4 (a camera's has degree 2; "
            f"the fit of A^2 on span(A, I) leaves a relative residual {mp.residual:.3g}); "
            f"eigenvalues {np.round(np.linalg.eigvals(A), 6).tolist()}")


def classify_nd(A: ArrayLike, rtol: float = DEFAULT_RTOL) -> ClassificationND:
    """Classify an admissible map of R^{d+1}, d >= 2 (appendix B, Table 4 of the seed).

    ======  ======================================  ==========================================
    type    minimal polynomial                      dimensions of the ambiguity locus
    ======  ======================================  ==========================================
    A_1     (X-a)(X-b), eigenspace dims 1, d        0 (a point: the centre)
    A_k     (X-a)(X-b), eigenspace dims k, d+1-k    k-1 and d-k
    B_k     (X-a)^2, k Jordan blocks of size 2      d-k
    C       no real root (d + 1 even)               -1 (empty)
    ======  ======================================  ==========================================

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
