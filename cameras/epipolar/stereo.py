"""Stereo-compatible pairs of linear cameras (Seitz and Kim's epipolar families) and their rectification."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import is_number
from ..camera import LinearCamera
from ..errors import CameraError
from ..lines import join
from .geometry import OMEGA, epipolar_conic, fundamental_matrix

__all__ = ["StereoCompatibility", "RectifiedPair", "stereo_compatible", "rectify", "stereo_partner"]

#: Default relative tolerance of :func:`stereo_compatible`: lines and points are compared in a frame whose unit
#: length is the size of the set-up, so ``1e-9`` is float64 geometry with room for a few thousand roundings.
DEFAULT_STEREO_RTOL = 1e-9


# ---------------------------------------------------------------------------------------------- the result
@dataclass(frozen=True)
class StereoCompatibility:
    """What :func:`stereo_compatible` found: truthy for a compatible pair, falsy with a ``reason`` otherwise.

    Attributes
    ----------
    compatible : bool
        A one-parameter family of surfaces holds every ray of both cameras (``bool(result)``).
    family : str or None
        ``"planes"`` (a pencil of planes through ``line``: rectifiable with linear cameras, see :func:`rectify`),
        ``"quadrics"`` (doubly ruled quadrics: compatible, but not rectifiable with plane retinas) or None.
    case : str
        The configuration, e.g. ``"two-slit/two-slit sharing a slit"``, ``"pinhole/pinhole (the baseline)"``.
    line : (6,) ndarray or None
        Plücker ``(d; m)`` (unit norm, world coordinates) of the line ``l`` that every ray of both cameras meets
        (family ``"planes"``); ``d = 0`` for a line at infinity (a pencil of parallel planes).
    reason : str
        Why the pair is compatible (the evidence) or why not.
    decided : bool
        False when the pair is too close to a quadric family to say (singular value ratio between ``100 rtol``
        and ``1e-3``, see :func:`stereo_compatible`).
    residual : float
        Largest incidence ``|<xi, l*>|`` of the sampled rays of both cameras with ``line``, in units of
        ``scale`` (NaN without a line).
    tolerance : float
        The relative tolerance used (``rtol``): lines, points and incidences are compared to ``rtol * scale``.
    scale : float
        The size ``L`` of the set-up (world units): the largest of the retinas' sizes and of the distance
        between the retina centres.
    conic_degeneracy : float
        Cross-check from the 6x6 fundamental matrix: the largest ``|det C| / |C|^3`` of the epipolar conics ``C``
        (in image coordinates scaled to the unit square) of a few pixels of view 0. A pencil-of-planes pair has
        line-pair conics (about 1e-16); a generic pair has values of order 1e-3 to 1.
    """

    compatible: bool
    family: str | None
    case: str
    line: np.ndarray | None
    reason: str
    decided: bool
    residual: float
    tolerance: float
    scale: float
    conic_degeneracy: float

    def __bool__(self) -> bool:
        return self.compatible

    @property
    def rectifiable(self) -> bool:
        """True for a pencil-of-planes pair: :func:`rectify` makes two linear cameras with common rows."""
        return self.compatible and self.family == "planes"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (for a dataset manifest)."""
        return {"compatible": self.compatible, "family": self.family, "case": self.case,
                "line": None if self.line is None else self.line.tolist(), "reason": self.reason,
                "decided": self.decided, "residual": self.residual, "tolerance": self.tolerance,
                "scale": self.scale, "conic_degeneracy": self.conic_degeneracy}


# ---------------------------------------------------------------------------------------------- helpers
def _check_camera(name: str, cam: Any) -> LinearCamera:
    if not isinstance(cam, LinearCamera):
        raise TypeError(f"`{name}`: expected a cameras.LinearCamera, got {type(cam).__name__} {cam!r}"[:200])
    return cam


def _check_rtol(rtol: Any) -> float:
    if not is_number(rtol):
        raise TypeError(f"`rtol`: expected a float in (0, 0.1), got {type(rtol).__name__} {rtol!r}")
    if not np.isfinite(rtol) or not 0 < rtol < 0.1:
        raise CameraError(f"`rtol`: expected a relative tolerance in (0, 0.1), got {rtol!r}")
    return float(rtol)


def _retina_centre(cam: LinearCamera) -> np.ndarray:
    return cam.retina_origin + 0.5 * cam.width * cam.ex + 0.5 * cam.height * cam.ey


def _retina_size(cam: LinearCamera) -> float:
    return float(max(np.linalg.norm(cam.ex) * cam.width, np.linalg.norm(cam.ey) * cam.height))


@dataclass(frozen=True)
class _Frame:
    """The set-up's frame: origin ``c`` (between the retina centres), unit length ``L``."""

    c: np.ndarray
    L: float

    def line(self, xi: np.ndarray) -> np.ndarray:
        """A world line as a unit 6-vector in the frame (moment about ``c``, in units of ``L``)."""
        d, m = xi[..., :3], xi[..., 3:]
        out = np.concatenate([d, (m - np.cross(self.c, d)) / self.L], axis=-1)
        return out / np.linalg.norm(out, axis=-1, keepdims=True)

    def point(self, X: np.ndarray) -> np.ndarray:
        """A homogeneous world point as a unit 4-vector in the frame."""
        out = np.concatenate([(X[:3] - X[3] * self.c) / self.L, X[3:]])
        return out / np.linalg.norm(out)

    def world_line(self, xi: np.ndarray) -> np.ndarray:
        """Back from the frame to a unit world 6-vector."""
        d, m = xi[:3], xi[3:] * self.L
        out = np.concatenate([d, m + np.cross(self.c, d)])
        return out / np.linalg.norm(out)


def _frame_of(cam0: LinearCamera, cam1: LinearCamera) -> _Frame:
    c0, c1 = _retina_centre(cam0), _retina_centre(cam1)
    L = max(_retina_size(cam0), _retina_size(cam1), float(np.linalg.norm(c1 - c0)))
    return _Frame(0.5 * (c0 + c1), L)


def _line_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance of two unit frame lines as projective points (sign-free)."""
    return float(min(np.linalg.norm(a - b), np.linalg.norm(a + b)))


def _incidence(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``<a, b*>`` of (frame) lines: zero where they meet."""
    return np.sum(a[..., :3] * b[..., 3:], axis=-1) + np.sum(a[..., 3:] * b[..., :3], axis=-1)


def _point_line_gap(X: np.ndarray, xi: np.ndarray) -> float:
    """Distance (frame units) of a frame point from a frame line; the sine of the angle for a point at infinity.

    Zero where the point lies on the line (``x cross d = w m``); infinite for a finite point and a line at infinity.
    """
    x, w, d, m = X[:3], X[3], xi[:3], xi[3:]
    r = float(np.linalg.norm(np.cross(x, d) - w * m))
    nd = float(np.linalg.norm(d))
    if abs(w) > 1e-12 * np.linalg.norm(x):  # finite point
        return r / (abs(w) * nd) if nd > 1e-12 else float("inf")
    return r / (float(np.linalg.norm(x)) * (nd if nd > 1e-12 else float(np.linalg.norm(m))))


def _sample_pixels(cam: LinearCamera, n: int = 5) -> np.ndarray:
    fx = (np.arange(n) + 0.5) / n
    gx, gy = np.meshgrid(fx * cam.width, fx * cam.height)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def _frame_rays(cam: LinearCamera, frame: _Frame, n: int = 5) -> np.ndarray:
    """Unit frame Plücker vectors of an ``n x n`` grid of the camera's rays."""
    o, d = cam.rays(_sample_pixels(cam, n))
    return frame.line(np.concatenate([d, np.cross(o, d)], axis=1))


def _directrices(cam: LinearCamera, frame: _Frame) -> tuple[str, list[np.ndarray], np.ndarray | None]:
    """The camera's real lines that meet all its rays (slits or axis, as unit frame lines), or its centre."""
    if cam.kind == "pinhole":
        return "centre", [], frame.point(cam.centre)
    if cam.kind == "two-slit":
        return "slits", [frame.line(s) for s in cam.slits], None
    if cam.kind == "pencil":
        return "axis", [frame.line(cam.axis)], None
    return "none", [], None


def _conic_degeneracy(cam0: LinearCamera, cam1: LinearCamera) -> float:
    """Largest ``|det C| / |C|^3`` of the epipolar conics (image 1 scaled to the unit square) of 9 pixels of 0."""
    F = fundamental_matrix(cam0, cam1)
    S = np.diag([cam1.width, cam1.height, 1.0])
    worst = 0.0
    for px in _sample_pixels(cam0, 3):
        C = S @ epipolar_conic(F, px) @ S
        nrm = np.linalg.norm(C)
        if nrm > 0:
            worst = max(worst, abs(np.linalg.det(C)) / nrm ** 3)
    return float(worst)


def _fmt_line(xi: np.ndarray) -> str:
    d, m = xi[:3], xi[3:]
    if np.linalg.norm(d) <= 1e-12 * np.linalg.norm(m):
        return f"the line at infinity of the planes normal to ({', '.join(f'{v:.4g}' for v in m / np.linalg.norm(m))})"
    p = np.cross(d, m) / (d @ d)
    u = d / np.linalg.norm(d)
    return (f"the line through ({', '.join(f'{v:.4g}' for v in p)}) direction "
            f"({', '.join(f'{v:.4g}' for v in u)})")


# ---------------------------------------------------------------------------------------------- the test
def stereo_compatible(cam0: LinearCamera, cam1: LinearCamera, *, rtol: float = DEFAULT_STEREO_RTOL
                      ) -> StereoCompatibility:
    """Whether two linear cameras form a stereo-compatible pair, and their family of epipolar surfaces.

    A pair is stereo-compatible (Seitz and Kim, "The space of all stereo images", IJCV 2002) when a
    one-parameter family of surfaces holds every ray of both cameras, so that the two rays of a scene point lie
    on the same surface: mapping surfaces to image rows then rectifies the pair.

    **Detected: pencils of planes.** Every ray of both cameras meets one line ``l``; then every plane through
    ``l`` holds a planar pencil of rays of each camera (centres ``Q0(P)``, ``Q1(P)``, possibly at infinity) and
    the planes through ``l`` are the epipolar surfaces. ``l`` is found from the classification's loci and then
    checked on a 5 x 5 grid of each camera's rays:

    * two pinholes: ``l`` is the baseline (also with an orthographic camera: a centre at infinity);
    * a pinhole and a two-slit (pushbroom) or pencil camera whose slit (axis) passes through the centre;
    * two two-slit cameras sharing a slit: crossed-slits pairs, two pushbrooms on one path (the finite slit,
      with different ray planes) or with the same ray planes (the slit at infinity: a pencil of parallel planes);
    * a two-slit camera and a pencil camera whose axis is one of the slits, two pencils sharing their axis.

    **Detected: doubly ruled quadrics** (hyperboloids of one sheet, hyperbolic paraboloids), for any pair without a
    pinhole. Each quadric of the family holds a regulus of rays of camera 0 and the opposite regulus of camera 1.
    Test: for a few rays ``xi`` of camera 0, the rays of camera 1 meeting ``xi`` span a 3-dimensional space ``W``
    of Plücker vectors; the rays of camera 0 meeting all of ``W`` form a 3-dimensional space (a regulus) for a
    quadric family and only ``xi`` itself otherwise (the second singular value of ``W^T Omega B0``, ``B0`` camera
    0's congruence, is zero or not). Examples: two two-slit cameras whose four slits form a skew quadrilateral
    (each slit of one meets both slits of the other); two oblique cameras with maps ``diag(S, S)`` and
    ``diag(S, -S)``, ``S = [[0, -1], [1, 0]]`` (left and right Clifford parallels; the epipolar surfaces are
    ``x^2 + y^2 = t (z^2 + w^2)``), oblique pairs of the kind Pajdla studied. Such pairs are compatible
    (``family="quadrics"``) but no plane retina turns their surfaces into rows: :func:`rectify` refuses them,
    :func:`~cameras.epipolar.quadric.rectify_quadrics` resamples them.

    Seitz and Kim show that the epipolar surfaces of a compatible pair are doubly ruled; planes holding a pencil of
    rays of a two-slit (pencil, pinhole) camera contain a slit (the axis, the centre), so the planes families are
    exactly the pencils above, and a pinhole's rays on a quadric are at most two lines. The test is therefore
    complete; ``decided=False`` is left for a pair within a factor ``1e-3 / (100 rtol)`` of a quadric family.

    A pair whose two cameras have the same rays (two pinholes with one centre, two two-slit cameras with the same
    slits) has no parallax and is reported as not compatible.

    Parameters
    ----------
    cam0, cam1 : LinearCamera
    rtol : float, optional
        Relative tolerance: lines and points are compared in a frame centred between the retina centres whose
        unit is the set-up size ``L`` (the largest retina size or the distance between the retina centres), and
        ``|<xi, l*>| <= rtol`` is asked of every sampled ray. The default ``1e-9`` suits cameras built in float64;
        cameras read back from float32 files need about ``1e-6``.

    Returns
    -------
    StereoCompatibility
        Truthy when compatible; ``reason`` says why not otherwise.

    Raises
    ------
    TypeError
        ``cam0`` or ``cam1`` is not a :class:`cameras.LinearCamera`, or ``rtol`` is not a number.
    CameraError
        ``rtol`` outside ``(0, 0.1)``.

    Examples
    --------
    >>> import numpy as np
    >>> from cameras import look_at
    >>> c0 = look_at("two-slit", [0, 0, 4], [0, 0, 0], width=32, height=24)
    >>> T = np.eye(4); T[0, 3] = 0.3          # move along the horizontal slit
    >>> bool(stereo_compatible(c0, c0.transformed(T)))
    True
    """
    cam0 = _check_camera("cam0", cam0)
    cam1 = _check_camera("cam1", cam1)
    rtol = _check_rtol(rtol)
    frame = _frame_of(cam0, cam1)
    k0, k1 = cam0.type, cam1.type
    pair = f"{k0}/{k1}"
    conic = _conic_degeneracy(cam0, cam1)

    def result(ok: bool, family: str | None, case: str, line: np.ndarray | None, reason: str,
               decided: bool = True, residual: float = float("nan")) -> StereoCompatibility:
        return StereoCompatibility(ok, family, case, None if line is None else frame.world_line(line), reason,
                                   decided, residual, rtol, frame.L, conic)

    # no parallax: the same rays
    r0, r1 = _frame_rays(cam0, frame), _frame_rays(cam1, frame)
    _, sv, vt = np.linalg.svd(r0)
    rank0 = int(np.sum(sv > 1e-8 * sv[0]))
    off = r1 - (r1 @ vt[:rank0].T) @ vt[:rank0]
    if float(np.max(np.linalg.norm(off, axis=1))) <= rtol * 100:
        return result(False, None, f"{pair} with the same rays", None,
                      "the two cameras have the same rays (one congruence): no parallax, nothing to match")

    t0, lines0, C0 = _directrices(cam0, frame)
    t1, lines1, C1 = _directrices(cam1, frame)
    tol = rtol
    candidates: list[tuple[np.ndarray, str]] = []
    why_not: list[str] = []
    if t0 == "centre" and t1 == "centre":
        xi = join(C0, C1)
        if np.linalg.norm(xi) <= tol:
            return result(False, None, f"{pair} with one centre", None,
                          "the two pinholes have the same centre: no baseline, no parallax")
        candidates.append((xi / np.linalg.norm(xi), f"{pair} (the baseline)"))
    elif "centre" in (t0, t1):
        C, lines, other, which = (C0, lines1, t1, 1) if t0 == "centre" else (C1, lines0, t0, 0)
        if other == "none":
            return result(False, None, f"{pair}", None,
                          f"camera {which} is oblique: no real line meets all its rays, so no plane through a line "
                          "holds rays of both cameras, and a pinhole's rays cannot fill a quadric's regulus")
        gaps = [_point_line_gap(C, xi) for xi in lines]
        for xi, g in zip(lines, gaps):
            if g <= tol:
                candidates.append((xi, f"{pair} with the {'slit' if other == 'slits' else 'axis'} through the "
                                        f"centre"))
        if not candidates:
            why_not.append(f"no {'slit' if other == 'slits' else 'axis'} of camera {which} passes through the "
                           f"pinhole's centre (closest: {min(gaps):.3g} L, L = {frame.L:.4g}; tolerance {tol:.1g} L)")
    else:
        best = np.inf
        for a in lines0:
            for b in lines1:
                g = _line_gap(a, b)
                best = min(best, g)
                if g <= tol:
                    xi = a + b if np.linalg.norm(a + b) >= np.linalg.norm(a - b) else a - b
                    name0 = "slit" if t0 == "slits" else "axis"
                    name1 = "slit" if t1 == "slits" else "axis"
                    shared = name0 if name0 == name1 else f"{name0} (the other's {name1})"
                    article = "an" if shared[0] == "a" else "a"
                    candidates.append((xi / np.linalg.norm(xi), f"{pair} sharing {article} {shared}"))
        if "none" in (t0, t1):
            why_not.append(f"camera {0 if t0 == 'none' else 1} is oblique: no real line meets all its rays, so there "
                           "is no pencil of planes")
        elif not candidates:
            why_not.append(f"the cameras share no {'slit' if 'slits' in (t0, t1) else 'axis'}: closest pair of "
                           f"lines {best:.3g} apart (about the angle in radians plus the distance in units of "
                           f"L = {frame.L:.4g}; tolerance {tol:.1g})")

    rays = np.concatenate([r0, r1])
    for xi, case in candidates:
        res = float(np.max(np.abs(_incidence(rays, xi))))
        if res <= 10 * tol:
            return result(True, "planes", case, xi,
                          f"every sampled ray of both cameras meets {_fmt_line(frame.world_line(xi))} "
                          f"(largest |<xi, l*>| = {res:.2g} L): the planes through it are the epipolar surfaces",
                          residual=res)
        why_not.append(f"candidate line {_fmt_line(frame.world_line(xi))} misses sampled rays by {res:.3g} L")

    if "centre" in (t0, t1):
        # a pinhole's rays on a doubly ruled quadric are at most two lines: no quadric family
        return result(False, None, pair, None, "; ".join(why_not) + " (a pinhole's rays cannot fill a quadric's "
                      "regulus, so there is no other family)")
    # doubly ruled quadrics: the rays of camera 1 meeting a generic ray of camera 0 must span a space met by a
    # 3-dimensional space of camera-0 rays (a regulus); generically only the ray itself meets them all
    ratio = _regulus_ratio(r0, r1, cam0, frame)
    quad_tol = 100 * rtol
    if ratio <= quad_tol:
        case = f"{pair} (doubly ruled quadrics)"
        how = ""
        if t0 == "slits" and t1 == "slits":
            inc = max(abs(float(_incidence(a, b))) for a in lines0 for b in lines1)
            if inc <= 10 * tol:
                case = f"{pair} whose slits form a skew quadrilateral"
                how = "each slit of one camera meets both slits of the other; "
        return result(True, "quadrics", case, None,
                      how + "the rays of camera 1 meeting a ray of camera 0 are all met by a regulus of camera-0 rays "
                      f"(second singular value {ratio:.2g} of the first): the epipolar surfaces are doubly ruled "
                      "quadrics, not planes (no linear rectification; cameras.epipolar.rectify_quadrics resamples "
                      "both views through a plane)")
    if ratio < 1e-3:
        return result(False, None, pair, None, "; ".join(why_not) + f"; close to a doubly ruled quadric family "
                      f"(singular value ratio {ratio:.2g}, between the tolerance {quad_tol:.1g} and 1e-3): "
                      "undecided", decided=False)
    why_not.append(f"no doubly ruled quadric family either (the rays of camera 1 meeting a ray of camera 0 are met by "
                   f"no regulus of camera 0: singular value ratio {ratio:.2g})")
    return result(False, None, pair, None,
                  "; ".join(why_not) + f"; the epipolar conics are not line pairs (|det C| / |C|^3 up to {conic:.2g})")


def _regulus_ratio(r0: np.ndarray, r1: np.ndarray, cam0: LinearCamera, frame: _Frame) -> float:
    """Largest over a few rays ``xi`` of camera 0 of ``s2 / s1``, the singular values of ``W^T Omega B0``.

    ``B0`` spans camera 0's congruence (4 columns, frame Plücker vectors from the sampled rays ``r0``), ``W`` the
    rays of camera 1 meeting ``xi`` (3 columns: camera 1's congruence cut by ``<., xi*> = 0``). Its null space is
    the camera-0 rays meeting every one of them; it is 3-dimensional (``s2 = 0``: a regulus, the epipolar surface
    is a doubly ruled quadric) exactly for the quadric families, 1-dimensional (``xi`` alone) otherwise.
    """
    B0 = np.linalg.svd(r0)[2][:4].T
    B1 = np.linalg.svd(r1)[2][:4].T
    worst = 0.0
    for fx, fy in ((0.31, 0.67), (0.77, 0.23), (0.52, 0.41), (0.13, 0.88)):
        o, d = cam0.rays(np.array([[fx * cam0.width, fy * cam0.height]]))
        xi = frame.line(np.concatenate([d, np.cross(o, d)], axis=1))[0]
        Wm = B1 @ np.linalg.svd((xi @ OMEGA @ B1)[None])[2][1:].T
        s = np.linalg.svd(Wm.T @ OMEGA @ B0, compute_uv=False)
        worst = max(worst, float(s[1] / s[0]))
    return worst


# ---------------------------------------------------------------------------------------------- rectification
@dataclass(frozen=True)
class RectifiedPair:
    """Two rectified linear cameras of a pencil-of-planes pair: row ``py`` of both images is one epipolar plane.

    The cameras keep their maps (their rays); only the retinas change: both lie in one plane ``Pi`` parallel to
    the shared line ``l``, with square pixels of side ``h = pixel_size``, ``ex`` along ``l`` (for a line at
    infinity, along the retina's cut with the parallel epipolar planes), the same ``ey`` and the same row origin.
    ``cam1``'s retina is ``cam0``'s moved by ``shift`` pixels along the rows, its pixels ``scale1`` times as wide:
    ``o1 = o0 + shift ex``, ``ex1 = scale1 ex`` (``scale1 = 1`` from :func:`rectify`; :meth:`with_columns` and
    :meth:`matched_columns` choose another, so that a scene's image along a row has the same size in both views).
    Everything below is closed form in float64 (no iteration, no fitting).

    **Row frame.** Row ``py`` (continuous) is the plane ``P(py)`` through ``l`` and the retina point
    ``o0 + py ey`` (:meth:`epipolar_plane`). Its frame has origin ``o0 + py ey`` (:meth:`row_origin`), unit axis
    ``e_s = ex / |ex|`` along the row and unit ``e_t(py)`` in ``P``, orthogonal to the row, on the rays' side of
    the retina (:meth:`row_normal_axis`). View ``v``'s retina point of column ``px`` is at ``a0 = px h``,
    ``a1 = (scale1 px + shift) h`` along the row (:meth:`row_position`), and its ray is
    ``X(tau) = origin + (a + g tau) e_s + tau e_t``, ``tau >= 0``. All rays of one row of view ``v`` pass through
    the in-plane centre ``Q_v(py) = (s, t, w)`` (:meth:`row_centres`, homogeneous; ``w = 0``: parallel rays, an
    in-plane orthographic camera), so the slope of the ray at ``a`` is ``g_v(a) = (a w - s) / (-t)``.

    **Disparity to depth.** With ``d = px0 - px1``, ``a0 = px0 h``, ``a1 = (scale1 (px0 - d) + shift) h``
    (``a0 - a1 = h (d - shift)`` for ``scale1 = 1``) and the scene point of row ``py`` is at
    ``tau = (a0 - a1) / (g1(a1) - g0(a0))``; its distance from view 0's retina along view 0's ray is
    ``tau sqrt(1 + g0(a0)^2)`` (:meth:`depth_from_disparity`).
    """

    cam0: LinearCamera
    cam1: LinearCamera
    compatibility: StereoCompatibility
    line: np.ndarray
    normal: np.ndarray
    pixel_size: float
    shift: float
    _lp: np.ndarray = field(repr=False)
    _ld: np.ndarray | None = field(repr=False)
    _m: np.ndarray | None = field(repr=False)
    scale1: float = 1.0

    @property
    def width(self) -> int:
        """Image width (both views)."""
        return self.cam0.width

    @property
    def height(self) -> int:
        """Image height (both views)."""
        return self.cam0.height

    @property
    def e_s(self) -> np.ndarray:
        """Unit row direction (world)."""
        return self.cam0.ex / np.linalg.norm(self.cam0.ex)

    def _rows(self, py: ArrayLike) -> np.ndarray:
        p = np.asarray(py, dtype=np.float64)
        if not np.all(np.isfinite(p)):
            raise CameraError("`py`: expected finite row coordinates, got NaN or infinite values")
        return p

    def row_origin(self, py: ArrayLike) -> np.ndarray:
        """World origin of the row frame: view 0's retina point ``o0 + py ey`` of column 0, (...,) -> (..., 3)."""
        p = self._rows(py)
        return self.cam0.retina_origin + p[..., None] * self.cam0.ey

    def row_normal_axis(self, py: ArrayLike) -> np.ndarray:
        """``e_t(py)``: unit vector in the row's epipolar plane, orthogonal to the row, on the rays' side."""
        y = self.row_origin(py)
        if self._ld is not None:
            v = y - self._lp
            v = v - (v @ self._ld)[..., None] * self._ld
        else:
            v = np.broadcast_to(np.cross(self._m, self.e_s), y.shape).copy()
        v /= np.linalg.norm(v, axis=-1, keepdims=True)
        return v * np.sign(v @ self.normal)[..., None]

    def epipolar_plane(self, py: ArrayLike) -> np.ndarray:
        """The epipolar plane of row ``py`` (both views) as a dual 4-vector ``(n, c)``, unit ``n``, (...,) -> (..., 4).

        A scene point ``X`` seen at row ``py`` by either rectified camera satisfies ``n . X + c = 0``.
        """
        y = self.row_origin(py)
        n = np.cross(self.e_s, self.row_normal_axis(py))
        return np.concatenate([n, -np.sum(n * y, axis=-1, keepdims=True)], axis=-1)

    def row_position(self, view: int, px: ArrayLike) -> np.ndarray:
        """``a``: world distance along the row from the row origin to view ``view``'s retina point of column ``px``:
        ``a0 = px h``, ``a1 = (scale1 px + shift) h``."""
        p = np.asarray(px, dtype=np.float64)
        if view == 0:
            return p * self.pixel_size
        if view == 1:
            return (self.scale1 * p + self.shift) * self.pixel_size
        raise CameraError(f"`view`: expected 0 or 1, got {view!r}")

    def row_centres(self, view: int, py: ArrayLike) -> np.ndarray:
        """Homogeneous in-plane centre ``Q = (s, t, w)`` of the rays of row ``py`` of view ``view``, (...,) -> (..., 3).

        In the row frame (``s`` along ``e_s``, ``t`` along ``e_t``) every ray of that row passes through the
        point ``(s / w, t / w)``; ``w = 0`` means parallel rays of direction ``(s, t)``. For a pinhole it is the
        centre, for a two-slit camera the meet of its other slit with the epipolar plane, for a pushbroom on the
        shared path the direction of its ray planes within the epipolar plane.
        """
        cam = self.cam0 if view == 0 else self.cam1 if view == 1 else None
        if cam is None:
            raise CameraError(f"`view`: expected 0 or 1, got {view!r}")
        p = self._rows(py)
        shape = p.shape
        p = p.ravel()
        lines = []
        for col in (0.0, float(cam.width)):
            a, g = self._ray_in_plane(cam, np.full_like(p, col), p, view)
            lines.append(np.stack([np.ones_like(a), -g, -a], axis=-1))  # s - g t - a = 0
        Q = np.cross(lines[0], lines[1])
        Q /= np.linalg.norm(Q, axis=-1, keepdims=True)
        return Q.reshape(shape + (3,))

    def _ray_in_plane(self, cam: LinearCamera, px: np.ndarray, py: np.ndarray, view: int
                      ) -> tuple[np.ndarray, np.ndarray]:
        _, d = cam.rays(np.stack([px, py], axis=-1))
        et = self.row_normal_axis(py)
        return self.row_position(view, px), (d @ self.e_s) / np.sum(d * et, axis=-1)

    def slopes(self, view: int, pixels: ArrayLike) -> np.ndarray:
        """``g``: slope ``ds/dt`` in the row frame of view ``view``'s rays at continuous ``pixels`` (N, 2) -> (N,)."""
        cam = self.cam0 if view == 0 else self.cam1 if view == 1 else None
        if cam is None:
            raise CameraError(f"`view`: expected 0 or 1, got {view!r}")
        p = np.asarray(pixels, dtype=np.float64)
        return self._ray_in_plane(cam, p[..., 0], p[..., 1], view)[1]

    def depth_from_disparity(self, pixels: ArrayLike, disparity: ArrayLike, view: int = 0) -> np.ndarray:
        """Distance from view ``view``'s retina along its ray to the scene point of disparity ``d = px0 - px1``.

        The closed form of the row model (class docstring), for ``view=0`` (``pixels = (px0, py)``, Middlebury's
        ``disp0``): ``a0 = px0 h``, ``a1 = (scale1 (px0 - d) + shift) h``; for ``view=1`` (``pixels = (px1, py)``,
        ``disp1``, the same sign: ``px0 = px1 + d``): ``a1 = (scale1 px1 + shift) h``, ``a0 = (px1 + d) h``
        (``scale1 = 1``: ``a0 - a1 = h (d - shift)``). Then
        ``g_v(a) = (a w_v - s_v) / (-t_v)`` with ``Q_v = (s_v, t_v, w_v)`` = :meth:`row_centres`,
        ``tau = (a0 - a1) / (g1(a1) - g0(a0))`` and the depth is ``tau sqrt(1 + g_view(a_view)^2)``. Infinite where
        the two in-plane rays are parallel (``g0 = g1``: a point at infinity), negative for a point behind the
        retinas.

        Parameters
        ----------
        pixels : (N, 2) array_like
            Continuous pixel coordinates ``(px, py)`` in rectified view ``view``.
        disparity : (N,) array_like
            ``px0 - px1`` (rectified pixels).
        view : {0, 1}

        Returns
        -------
        (N,) ndarray
        """
        p = np.asarray(pixels, dtype=np.float64)
        if p.ndim == 0 or p.shape[-1] != 2:
            raise CameraError(f"`pixels`: expected shape (N, 2), got shape {p.shape}")
        if view not in (0, 1):
            raise CameraError(f"`view`: expected 0 or 1, got {view!r}")
        d = np.broadcast_to(np.asarray(disparity, dtype=np.float64), p.shape[:-1])
        if view == 0:
            a0 = self.row_position(0, p[..., 0])
            a1 = self.row_position(1, p[..., 0] - d)
        else:
            a1 = self.row_position(1, p[..., 0])
            a0 = self.row_position(0, p[..., 0] + d)
        Q0, Q1 = self.row_centres(0, p[..., 1]), self.row_centres(1, p[..., 1])
        g0 = (a0 * Q0[..., 2] - Q0[..., 0]) / -Q0[..., 1]
        g1 = (a1 * Q1[..., 2] - Q1[..., 0]) / -Q1[..., 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = (a0 - a1) / (g1 - g0)
        g = g0 if view == 0 else g1
        return tau * np.sqrt(1.0 + g * g)

    def points_from_disparity(self, pixels: ArrayLike, disparity: ArrayLike, view: int = 0) -> np.ndarray:
        """World scene points of rectified pixels of view ``view`` and their disparities, (N, 2), (N,) -> (N, 3)."""
        p = np.asarray(pixels, dtype=np.float64)
        depth = self.depth_from_disparity(p, disparity, view)
        o, dirs = (self.cam0 if view == 0 else self.cam1).rays(p)
        return o + depth[..., None] * dirs

    def row_epipoles(self, py: ArrayLike) -> np.ndarray:
        """Columns ``(px0, px1)`` of the in-row epipoles of row ``py``, (...,) -> (..., 2); ``inf`` where none.

        Inside the epipolar plane of a row the two views are 1-D cameras with centres ``Q0``, ``Q1``; the line
        ``Q0 Q1`` meets the row at one point, seen by both views along the same ray. There every depth gives the
        same pair of columns, so depth is undetermined at the epipole and ill-conditioned near it (its relative
        error grows like the inverse of the angle between the two rays). Pinhole pairs (centres on ``l``, parallel
        to the retina) and pairs translated along ``l`` have their epipoles at infinity; mixed pairs (pinhole and
        two-slit, two-slit and pencil, pushbrooms on one path) have one in the image or beside it.
        """
        p = self._rows(py)
        L = np.cross(self.row_centres(0, p), self.row_centres(1, p))
        E = np.cross(L, np.array([0.0, 1.0, 0.0]))  # meet with the row line t = 0
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(np.abs(E[..., 2]) > 1e-12 * np.abs(E[..., 0]), E[..., 0] / E[..., 2], np.inf)
        px0 = a / self.pixel_size
        return np.stack([px0, (px0 - self.shift) / self.scale1], axis=-1)

    def row_model(self) -> dict[str, np.ndarray]:
        """The row model at every row centre ``py = j + 0.5`` (arrays to store next to a rectified pair).

        Returns
        -------
        dict
            ``py`` (H,), ``plane`` (H, 4) epipolar planes, ``origin`` (H, 3) row origins, ``e_s`` (3,),
            ``e_t`` (H, 3), ``Q0``, ``Q1`` (H, 3) in-plane centres, and the scalars ``pixel_size``, ``shift``,
            ``scale1``: with them ``depth_from_disparity``'s closed form needs no camera.
        """
        py = np.arange(self.height) + 0.5
        return {"py": py, "plane": self.epipolar_plane(py), "origin": self.row_origin(py), "e_s": self.e_s,
                "e_t": self.row_normal_axis(py), "Q0": self.row_centres(0, py), "Q1": self.row_centres(1, py),
                "pixel_size": np.float64(self.pixel_size), "shift": np.float64(self.shift),
                "scale1": np.float64(self.scale1)}

    def in_plane_depth(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Row ``py`` (view 0's, continuous) and coordinate ``tau`` along ``e_t`` (distance from the retina plane
        inside the row's epipolar plane) of world points ``points`` (N, 3) -> (N,), (N,)."""
        X = np.asarray(points, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != 3:
            raise CameraError(f"`points`: expected shape (N, 3), got shape {X.shape}")
        py = self.cam0.project(X)[:, 1]
        tau = np.sum((X - self.row_origin(py)) * self.row_normal_axis(py), axis=-1)
        return py, tau

    def column_scale(self, py: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """``d px1 / d px0``: view 1's image of a short scene segment along row ``py`` at ``tau`` (along ``e_t``)
        against view 0's, in pixels (1 for every translated same-kind pair).

        A row's view ``v`` is a 1-D camera with centre ``Q_v = (s, t, w)`` (:meth:`row_centres`): a scene point
        moving by ``ds`` along the row at ``tau`` moves its retina point by ``t / (t - tau w) ds`` (1 for parallel
        rays, ``f / (f + tau)`` for a centre at distance ``f = -t / w`` behind the retina). The ratio of the two
        views, over ``scale1``, is what a block matcher must tolerate: constant over depth only when both
        in-plane centres lie on the shared line (pinhole and pencil cameras) or both are at infinity (pushbrooms);
        otherwise it changes with ``tau`` (a forward step inside each epipolar plane).
        """
        p = self._rows(py)
        t = np.asarray(tau, dtype=np.float64)
        Q0, Q1 = self.row_centres(0, p), self.row_centres(1, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            g0 = Q0[..., 1] / (Q0[..., 1] - t * Q0[..., 2])
            g1 = Q1[..., 1] / (Q1[..., 1] - t * Q1[..., 2])
        return g1 / g0 / self.scale1

    def with_columns(self, scale1: float, shift: float) -> RectifiedPair:
        """The same pair with view 1's retina ``o0 + shift ex`` and pixels ``scale1`` times as wide along the rows
        (``ex1 = scale1 ex``, ``ey1 = ey``): the same rows (epipolar planes), exactly; an affine change of view 1's
        column only.

        Raises
        ------
        CameraError
            ``scale1`` not a positive finite number or ``shift`` not finite.
        """
        for nm, v in (("scale1", scale1), ("shift", shift)):
            if not is_number(v) or not np.isfinite(v):
                raise CameraError(f"`{nm}`: expected a finite number, got {v!r}")
        if scale1 <= 0:
            raise CameraError(f"`scale1`: expected a positive column scale, got {scale1!r}")
        c0 = self.cam0
        cam1 = LinearCamera(self.cam1.map, c0.retina_origin + float(shift) * c0.ex, float(scale1) * c0.ex, c0.ey,
                            self.cam1.width, self.cam1.height)
        return replace(self, cam1=cam1, shift=float(shift), scale1=float(scale1))

    def matched_columns(self, points: ArrayLike, *, margin: float = 2.0) -> RectifiedPair:
        """View 1's columns matched to view 0's on the scene points ``points`` (N, 3) that view 0 sees.

        ``scale1`` is chosen so that :meth:`column_scale` is 1 at the median (in log) over ``points`` (view 1's image
        of the scene along a row as wide as view 0's, where the scene is), and ``shift`` so that the smallest
        disparity ``px0 - px1`` over ``points`` is ``margin`` pixels: Middlebury's positive disparities, the
        smallest range a matcher searching ``[0, ndisp)`` needs. Rows stay exact (:meth:`with_columns`).

        Raises
        ------
        CameraError
            Fewer than one finite point, or a non-positive column scale (a point behind a view's centre).
        """
        X = np.asarray(points, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != 3:
            raise CameraError(f"`points`: expected shape (N, 3), got shape {X.shape}")
        X = X[np.all(np.isfinite(X), axis=1)]
        if not len(X):
            raise CameraError("`points`: expected at least one finite scene point, got none")
        py, tau = self.in_plane_depth(X)
        r = self.column_scale(py, tau) * self.scale1  # against view 1's retina of scale 1
        r = r[np.isfinite(r)]
        if not len(r) or np.any(r <= 0):
            raise CameraError("`points`: some points are behind a view's in-plane centre (non-positive column "
                              "scale); pass points in front of both views")
        k = float(np.exp(np.median(np.log(r))))
        px0 = self.cam0.project(X)[:, 0]
        a1 = self.row_position(1, self.cam1.project(X)[:, 0]) / self.pixel_size  # view-1 positions, in h
        ok = np.isfinite(px0) & np.isfinite(a1)
        shift = float(np.max(a1[ok] - k * (px0[ok] - float(margin))))
        return self.with_columns(k, shift)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description for a dataset manifest: the family, the line, ``shift``, pixel size, retinas."""
        return {"family": "planes", "case": self.compatibility.case, "line": self.line.tolist(),
                "linear": True, "resampled": False, "shift": self.shift, "scale1": self.scale1,
                "pixel_size": self.pixel_size,
                "normal": self.normal.tolist(), "width": self.width, "height": self.height,
                "cam0": self.cam0.to_dict(), "cam1": self.cam1.to_dict()}


def _extent_on_plane(cam: LinearCamera, q: np.ndarray, n: np.ndarray, ex: np.ndarray, ey: np.ndarray,
                     name: str) -> np.ndarray:
    """Bounding box ``(xmin, xmax, ymin, ymax)`` (world units along ``ex``, ``ey`` from ``q``) of the original
    view's rays crossing the plane through ``q`` with normal ``n``."""
    k = 17
    f = np.linspace(0.0, 1.0, k)
    w, h = float(cam.width), float(cam.height)
    border = np.concatenate([np.stack([f * w, np.zeros(k)], 1), np.stack([f * w, np.full(k, h)], 1),
                             np.stack([np.zeros(k), f * h], 1), np.stack([np.full(k, w), f * h], 1),
                             _sample_pixels(cam, 5)])
    o, d = cam.rays(border)
    dn = d @ n
    if np.any(np.abs(dn) < 1e-3):
        raise CameraError(f"`{name}`: some of its rays are (nearly) parallel to the rectified retina plane "
                          "(e.g. motion along the viewing direction); no linear rectified view covers this image, "
                          "it would need a resampling (polar rectification)")
    t = ((q - o) @ n) / dn
    pts = o + t[:, None] * d - q
    xs, ys = pts @ ex, pts @ ey
    return np.array([xs.min(), xs.max(), ys.min(), ys.max()])


def rectify(cam0: LinearCamera, cam1: LinearCamera, *, width: int | None = None, height: int | None = None,
            pixel_size: float | None = None, rtol: float = DEFAULT_STEREO_RTOL,
            max_growth: float = 16.0) -> RectifiedPair:
    """Rectified linear cameras of a pencil-of-planes pair: corresponding points share a row.

    Both cameras keep their maps; the new retinas lie in one plane ``Pi`` parallel to the shared line ``l``
    (through the midpoint of the original retina centres, normal the mean of the original normals made
    orthogonal to ``l``), with ``ex`` along ``l`` (pointing like view 0's ``ex`` when ``l`` is within 60 degrees
    of view 0's rows, else towards view 1's retina centre: view 1 on the right), ``ey = n x ex`` and square
    pixels. Every plane through ``l`` cuts ``Pi`` in a line parallel to ``ex``: a row, the same row in both
    images because both retinas share the row origin and ``ey``. The rectified views are therefore linear cameras
    (no resampling) for every pencil-of-planes family; the image frame is the bounding box of view 0's original
    rays' crossings with ``Pi``, view 1's of the same size centred on its own box, moved along the rows by
    ``shift`` pixels.

    Where a linear rectified view is impossible this raises: a doubly ruled quadric family (epipolar surfaces cut
    any plane in conics, so rows need a resampling of each view by the surface parameter), an original ray nearly
    parallel to ``Pi`` (motion along the viewing direction: polar rectification, a resampling), a rectified image
    more than ``max_growth`` times the original's pixel count, or ``Pi`` containing ``l`` or a camera's centre or
    slit.

    Parameters
    ----------
    cam0, cam1 : LinearCamera
        A pair that :func:`stereo_compatible` finds compatible with ``family="planes"``.
    width, height : int, optional
        Size of both rectified images; by default the bounding box at ``pixel_size``.
    pixel_size : float, optional
        Pixel side in world units on ``Pi``; default ``sqrt(|ex0| |ey0|)`` (view 0's pixel area), or the size
        that fits the bounding box into ``width x height`` when those are given.
    rtol : float, optional
        Passed to :func:`stereo_compatible`.
    max_growth : float, optional
        Largest allowed ratio of rectified to original pixel count (default 16).

    Returns
    -------
    RectifiedPair

    Raises
    ------
    TypeError
        A camera is not a :class:`cameras.LinearCamera`.
    CameraError
        The pair is not a pencil-of-planes pair (the message gives :func:`stereo_compatible`'s reason), or one of
        the cases above.
    """
    cam0 = _check_camera("cam0", cam0)
    cam1 = _check_camera("cam1", cam1)
    comp = stereo_compatible(cam0, cam1, rtol=rtol)
    if not comp:
        raise CameraError(f"`cam0`, `cam1`: not a stereo-compatible pair ({comp.case}): {comp.reason}")
    if comp.family != "planes":
        raise CameraError(f"`cam0`, `cam1`: compatible through {comp.family} ({comp.case}), whose epipolar surfaces "
                          "are not planes: no plane retina turns them into rows (cameras.epipolar.rectify_quadrics "
                          "resamples both views through a plane instead)")
    xi = comp.line
    d, m = xi[:3], xi[3:]
    n_sum = cam0.normal + cam1.normal
    if np.linalg.norm(n_sum) < 1e-6:
        raise CameraError("`cam0`, `cam1`: the retinas face opposite ways; no common rectified retina")
    at_infinity = np.linalg.norm(d) <= 1e-12 * np.linalg.norm(m)
    ex0 = cam0.ex / np.linalg.norm(cam0.ex)
    if not at_infinity:
        du = d / np.linalg.norm(d)
        lp = np.cross(d, m) / (d @ d)
        n = n_sum - (n_sum @ du) * du
        if np.linalg.norm(n) < 1e-6 * np.linalg.norm(n_sum):
            raise CameraError(f"`cam0`, `cam1`: the shared line ({_fmt_line(xi)}) is along the viewing direction; "
                              "a retina parallel to it cannot see the image (a polar resampling would be needed)")
        n /= np.linalg.norm(n)
        ex = du
        mh = None
    else:
        du, lp = None, None
        mh = m / np.linalg.norm(m)
        n = n_sum / np.linalg.norm(n_sum)
        ex = np.cross(n, mh)
        if np.linalg.norm(ex) < 1e-6:
            raise CameraError("`cam0`, `cam1`: the retinas are parallel to the epipolar planes (normal "
                              f"{mh.tolist()}): every plane would be one row")
        ex /= np.linalg.norm(ex)
    # orientation: like view 0's rows when l runs along them; otherwise (l across view 0's rows) view 1 on the
    # right of view 0, Middlebury's positive disparities
    along0 = ex @ ex0
    step = _retina_centre(cam1) - _retina_centre(cam0)
    if abs(along0) >= 0.5 or abs(step @ ex) <= 1e-9 * comp.scale:
        ex = ex if along0 >= 0 else -ex
    else:
        ex = ex if step @ ex > 0 else -ex
    ey = np.cross(n, ex)
    q = 0.5 * (_retina_centre(cam0) + _retina_centre(cam1))
    if lp is not None and abs((lp - q) @ n) <= 1e-6 * comp.scale:
        raise CameraError(f"`cam0`, `cam1`: the rectified retina plane would contain the shared line ({_fmt_line(xi)})")
    b0 = _extent_on_plane(cam0, q, n, ex, ey, "cam0")
    b1 = _extent_on_plane(cam1, q, n, ex, ey, "cam1")
    # the frame is view 0's: its rows and width (view 1's frame, of the same size, is centred on its own box).
    # The union of both, as before, framed a mixed pair by its wider view: a two-slit view 0 beside a pinhole
    # then showed the scene on 7-22 % of its pixels (a review measured it)
    ymin, ymax = b0[2], b0[3]
    wx = b0[1] - b0[0]
    if pixel_size is not None:
        if isinstance(pixel_size, bool) or not np.isfinite(pixel_size) or pixel_size <= 0:
            raise CameraError(f"`pixel_size`: expected a positive number of world units, got {pixel_size!r}")
        h = float(pixel_size)
    elif width is not None or height is not None:
        cands = []
        if width is not None:
            cands.append(wx / width)
        if height is not None:
            cands.append((ymax - ymin) / height)
        h = max(cands)
    else:
        h = float(np.sqrt(np.linalg.norm(cam0.ex) * np.linalg.norm(cam0.ey)))
    W = int(np.ceil(wx / h - 1e-6)) if width is None else width
    H = int(np.ceil((ymax - ymin) / h - 1e-6)) if height is None else height
    for nm, v in (("width", W), ("height", H)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
            raise CameraError(f"`{nm}`: expected a positive integer, got {v!r}")
    if W * H > max_growth * max(cam0.width * cam0.height, cam1.width * cam1.height):
        raise CameraError(f"`cam0`, `cam1`: the rectified images would be {W} x {H} pixels, more than "
                          f"{max_growth:g} times the originals (rays crossing the rectified retina at grazing "
                          "angles); pass width/height/pixel_size or choose a pair whose shared line is not close "
                          "to the viewing direction")
    exv, eyv = ex * h, ey * h
    ymid = 0.5 * (ymin + ymax)
    xc0, xc1 = 0.5 * (b0[0] + b0[1]), 0.5 * (b1[0] + b1[1])
    base = q + (ymid - 0.5 * H * h) * ey
    o0 = base + (xc0 - 0.5 * W * h) * ex
    o1 = base + (xc1 - 0.5 * W * h) * ex
    try:
        r0 = LinearCamera(cam0.map, o0, exv, eyv, W, H)
    except CameraError as e:
        raise CameraError(f"`cam0`: its rectified retina is not valid: {e}") from None
    try:
        r1 = LinearCamera(cam1.map, o1, exv, eyv, W, H)
    except CameraError as e:
        raise CameraError(f"`cam1`: its rectified retina is not valid: {e}") from None
    shift = float((xc1 - xc0) / h)
    return RectifiedPair(r0, r1, comp, xi, n, h, shift, lp, du, mh)


def _finite_lines(cam: LinearCamera) -> list[tuple[np.ndarray, np.ndarray]]:
    """The finite lines of a camera's locus as ``(point, unit direction)``: a two-slit camera's slits, a
    pushbroom's path, a pencil's axis (none for pinholes, orthographic and oblique cameras)."""
    if cam.type in ("two-slit", "pushbroom"):
        lines = list(cam.slits)
    elif cam.type == "pencil":
        lines = [cam.axis]
    else:
        return []
    out = []
    for xi in lines:
        d, m = xi[:3], xi[3:]
        if np.linalg.norm(d) <= 1e-12 * np.linalg.norm(xi):
            continue  # a line at infinity (a pushbroom's second slit)
        out.append((np.cross(d, m) / (d @ d), d / np.linalg.norm(d)))
    return out


#: Kinds :func:`stereo_partner` pairs with a ``partner`` of another kind (every pair of two of them).
MIXED_PARTNER_KINDS = ("pinhole", "two-slit", "pushbroom", "pencil")


def _mixed_partner(cam: LinearCamera, partner: LinearCamera, baseline: float) -> LinearCamera:
    """``partner`` translated so that it shares a line with ``cam`` (the shared line, then ``baseline`` along it)."""
    for name, c in (("cam", cam), ("partner", partner)):
        if c.type not in MIXED_PARTNER_KINDS:
            raise CameraError(f"`{name}`: a {c.type} camera has no finite line or centre to share with a camera of "
                              f"another kind; mixed pairs are made of {', '.join(MIXED_PARTNER_KINDS)} cameras")
    ex = cam.ex / np.linalg.norm(cam.ex)
    if cam.type == "pinhole" and partner.type == "pinhole":
        raise CameraError("`partner`: two pinholes are a same-kind pair; call stereo_partner(cam, baseline)")
    if cam.type == "pinhole" or partner.type == "pinhole":
        # the pinhole's centre on the other camera's line closest to view 0's rows
        pin, other = (cam, partner) if cam.type == "pinhole" else (partner, cam)
        if abs(pin.centre[3]) == 0:
            raise CameraError("`cam`/`partner`: an orthographic camera has no finite centre to put on a line")
        C = pin.centre[:3] / pin.centre[3]
        p, d = max(_finite_lines(other), key=lambda pd: abs(pd[1] @ ex))
        foot = p + ((C - p) @ d) * d  # the point of the line nearest to C
        t = (C - foot) if other is partner else (foot - C)
    else:
        # one line of each, parallel, made to coincide
        best = None
        for p0, d0 in _finite_lines(cam):
            for p1, d1 in _finite_lines(partner):
                gap = np.linalg.norm(np.cross(d0, d1))
                if best is None or (gap, -abs(d0 @ ex)) < (best[0], -abs(best[2] @ ex)):
                    best = (gap, p0, d0, p1)
        gap, p0, d, p1 = best
        if gap > 1e-9:
            raise CameraError(f"`partner`: no line of the {partner.type} camera is parallel to a line of the "
                              f"{cam.type} camera (smallest angle {np.degrees(np.arcsin(min(gap, 1.0))):.3g} degrees), "
                              "so no translation makes them share one; place them with parallel slits or axes")
        t = (p0 - p1) - ((p0 - p1) @ d) * d
    d = d if d @ ex >= 0 else -d
    T = np.eye(4)
    T[:3, 3] = t + float(baseline) * d
    moved = partner.transformed(T)
    comp = stereo_compatible(cam, moved)
    if not comp or comp.family != "planes":
        raise CameraError(f"`partner`: the moved {partner.type} camera does not form a pencil-of-planes pair with "
                          f"the {cam.type} camera: {comp.reason}")
    return moved


def stereo_partner(cam: LinearCamera, baseline: float, *, direction: ArrayLike | None = None,
                   partner: LinearCamera | None = None) -> LinearCamera:
    """``cam`` (or ``partner``) translated by ``baseline`` world units so that the two form a pencil-of-planes pair.

    **Mixed pairs** (``partner`` given, a camera of another kind, e.g. placed like ``cam`` with
    ``cameras.look_at``): ``partner`` is translated so that it shares a line with ``cam``, then by ``baseline``
    along that line. A pinhole and a two-slit, pushbroom or pencil camera: the pinhole's centre is put on the
    other camera's slit, path or axis (the one closest to ``cam``'s rows); two of two-slit, pushbroom and pencil
    cameras: a slit, path or axis of each, parallel, are made to coincide (the pair closest to ``cam``'s rows).
    The pair is checked with :func:`stereo_compatible`. Its epipolar planes are the planes through the shared line;
    its in-row epipoles are finite (:meth:`RectifiedPair.row_epipoles`). ``direction`` must then be None.

    A translation along a line of the camera's locus keeps that line (the pair shares it): a pinhole moves
    anywhere (the baseline is shared); a two-slit camera moves along one of its finite slits (default: the one
    closest to the image rows, ``ex``); a pushbroom moves across its path (default: along ``ey`` made orthogonal to
    the path), keeping its slit at infinity, so that its epipolar planes are its own ray planes, i.e. its image
    columns (the rectified pair is turned by 90 degrees); a pencil camera moves along its axis.

    Parameters
    ----------
    cam : LinearCamera
    baseline : float
        Signed length of the translation (world units, non-zero); positive moves along ``direction`` (by default
        oriented like ``ex``, or ``ey`` for a pushbroom), which puts view 1 on the right as Middlebury does.
    direction : (3,) array_like, optional
        The translation direction; it must lie along the kept line (checked, relative tolerance 1e-9).
    partner : LinearCamera, optional
        View 1 of another kind, to be moved (a mixed pair, see above); the result is ``partner`` translated.

    Returns
    -------
    LinearCamera

    Raises
    ------
    TypeError
        ``cam`` is not a :class:`cameras.LinearCamera` or ``baseline`` is not a number.
    CameraError
        An oblique camera (no real line meets all its rays), an orthographic camera (a translation keeps its rays),
        a zero or non-finite baseline, or a ``direction`` that keeps no line of the locus; with ``partner``: a kind
        outside :data:`MIXED_PARTNER_KINDS`, two pinholes, lines that are not parallel, or a ``direction``.
    """
    cam = _check_camera("cam", cam)
    if not is_number(baseline):
        raise TypeError(f"`baseline`: expected a number of world units, got {type(baseline).__name__} {baseline!r}")
    if not np.isfinite(baseline) or baseline == 0:
        raise CameraError(f"`baseline`: expected a finite non-zero length, got {baseline!r}")
    if partner is not None:
        partner = _check_camera("partner", partner)
        if direction is not None:
            raise CameraError("`direction`: not used with `partner` (the translation follows the shared line)")
        return _mixed_partner(cam, partner, baseline)
    u = None
    if direction is not None:
        u = np.asarray(direction, dtype=np.float64)
        if u.shape != (3,) or not np.all(np.isfinite(u)) or not np.any(u):
            raise CameraError(f"`direction`: expected a finite non-zero 3-vector, got {direction!r}")
        u = u / np.linalg.norm(u)
    ex = cam.ex / np.linalg.norm(cam.ex)
    kind = cam.type

    def along(line: np.ndarray) -> np.ndarray:
        return line[:3] / np.linalg.norm(line[:3])

    if kind == "oblique":
        raise CameraError("`cam`: an oblique camera has no real line meeting all its rays, so no translation makes a "
                          "pencil-of-planes pair (its compatible partners have doubly ruled quadric surfaces)")
    if kind == "orthographic":
        raise CameraError("`cam`: a translated orthographic camera has the same rays (no parallax); pair it with "
                          "an orthographic camera of another direction instead")
    if kind == "pinhole":
        v = ex if u is None else u
    elif kind == "pushbroom":
        finite = [s for s in cam.slits if np.linalg.norm(s[:3]) > 1e-12 * np.linalg.norm(s)]
        path = along(finite[0])
        if u is None:
            ey = cam.ey - (cam.ey @ path) * path
            v = ey / np.linalg.norm(ey)
        else:
            if np.linalg.norm(np.cross(u, path)) <= 1e-9:
                raise CameraError(f"`direction`: along the pushbroom's path {path.tolist()}: the moved camera would "
                                  "have the same rays; move across the path")
            v = u
    else:  # two-slit or pencil: along a finite slit / the axis
        lines = [s for s in (cam.slits if kind == "two-slit" else (cam.axis,))
                 if np.linalg.norm(s[:3]) > 1e-12 * np.linalg.norm(s)]
        dirs = [along(s) for s in lines]
        if u is None:
            v = max(dirs, key=lambda d: abs(d @ ex))
            v = v if v @ ex >= 0 else -v
        else:
            if not any(np.linalg.norm(np.cross(u, d)) <= 1e-9 for d in dirs):
                name = "slits" if kind == "two-slit" else "axis"
                raise CameraError(f"`direction`: expected the direction of the camera's {name} "
                                  f"({', '.join(str(np.round(d, 6).tolist()) for d in dirs)}), got {u.tolist()}")
            v = u
    T = np.eye(4)
    T[:3, 3] = float(baseline) * v
    return cam.transformed(T)
