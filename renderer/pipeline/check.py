"""Proof that images are right: each pixel-centre ray's hit point, projected back, lands on that pixel centre."""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from cameras import LinearCamera

__all__ = ["CheckResult", "check_scene", "cast_pixel_centres", "cast_film_positions", "float32_bound",
           "DEFAULT_TOLERANCE", "U32"]

#: Default pass threshold on the largest reprojection error, in pixels (float32 rendering).
DEFAULT_TOLERANCE = 1e-3

#: Unit roundoff of float32 (2^-24, about 6e-8): the relative rounding of every float32 coordinate.
U32 = 2.0 ** -24


@dataclass(frozen=True)
class CheckResult:
    """Reprojection errors (pixels) over the pixels whose centre ray hit the scene."""

    max: float
    median: float
    p99: float
    hits: int
    pixels: int
    tolerance: float
    #: The float32 error scale of this camera and scene (pixels; an estimate), see :func:`float32_bound`.
    bound: float = 0.0

    @property
    def ok(self) -> bool:
        return self.hits > 0 and self.max <= self.tolerance

    @property
    def below_float32(self) -> bool:
        """True when the requested tolerance is below what float32 can give for this camera and scene."""
        return self.tolerance < self.bound

    def row(self) -> str:
        text = (f"max {self.max:.2e} px  median {self.median:.2e}  p99 {self.p99:.2e}  "
                f"({self.hits}/{self.pixels} pixels hit)  {'ok' if self.ok else 'FAIL'}  "
                f"(float32 error scale {self.bound:.1e} px)")
        if self.below_float32:
            text += (f"  note: the tolerance {self.tolerance:g} px is below what float32 can give for this camera "
                     f"here ({self.bound:.1e} px: 1.2e-7 x distance from the origin x px per unit; "
                     "see docs/precision.md)")
        return text


def cast_film_positions(scene: object, s2: np.ndarray, pad_to: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cast the scene's sensor ray through each crop-relative film position and intersect the scene.

    Parameters
    ----------
    scene : mitsuba.Scene
    s2 : (N, 2) array_like
        Film positions relative to the crop window, in [0, 1] (Mitsuba's ``sample2``).
    pad_to : int, optional
        Cast at least this many rays (extra ones at the film centre, discarded). Dr.Jit writes the array
        size into the kernel, so queries of varying ``N`` padded to one size (e.g. the film's pixel count)
        reuse one compiled kernel.

    Returns
    -------
    points : (N, 3) ndarray
        The float32 hit points, as float64 (undefined where not ``valid``).
    valid : (N,) ndarray of bool
    """
    sensor = scene.sensors()[0]
    s2 = np.asarray(s2, dtype=np.float64).reshape(-1, 2)
    if not mi.variant().startswith(("llvm", "cuda")):  # scalar variants: one ray at a time (slow)
        pts, ok = [], []
        for u, v in s2:
            ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(float(u), float(v)), mi.Point2f(0.5, 0.5))
            si = scene.ray_intersect(ray)
            ok.append(bool(si.is_valid()))
            pts.append([float(si.p[0]), float(si.p[1]), float(si.p[2])])
        return np.array(pts, dtype=np.float64).reshape(-1, 3), np.array(ok, dtype=bool)
    n = len(s2)
    if pad_to is not None and pad_to > n:
        s2 = np.concatenate([s2, np.full((pad_to - n, 2), 0.5)])
    # copied into Dr.Jit's own (aligned) memory: a mapped NumPy buffer's alignment would enter the kernel
    u = np.ascontiguousarray(s2.T, dtype=np.float32)
    sample2 = mi.Point2f(dr.copy(mi.Float(u[0])), dr.copy(mi.Float(u[1])))
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), sample2, mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    valid = np.array(si.is_valid(), dtype=bool)[:n]
    p = np.array(dr.detach(si.p), dtype=np.float64).reshape(3, -1).T[:n]
    return p, valid


def cast_pixel_centres(scene: object, camera: LinearCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cast the sensor's ray through every pixel centre with Mitsuba; returns (centres, hit points, valid).

    The rays come from the scene's own sensor (the plugin under test), not from ``camera.rays``.
    """
    film = scene.sensors()[0].film()
    off = np.array([int(v) for v in film.crop_offset()], dtype=float)
    size = np.array([int(v) for v in film.crop_size()], dtype=float)
    jj, ii = np.meshgrid(np.arange(int(size[1])) + off[1], np.arange(int(size[0])) + off[0], indexing="ij")
    centres = np.stack([ii.ravel() + 0.5, jj.ravel() + 0.5], axis=1)
    p, valid = cast_film_positions(scene, (centres - off) / size)
    return centres, p, valid


def float32_bound(camera: LinearCamera, points: np.ndarray, pixels: np.ndarray | None = None) -> float:
    """The float32 error scale of ``camera`` seeing ``points`` (pixels): what rounding world positions to
    float32 costs in reprojection, ``u (2 (|p| + |y|) |J(p)| + W + H)``.

    It is an estimate, not a guarantee: it holds for the scenes of the test suite, but a shape's own
    transform can multiply the rounding of its intersections (the street's 40-unit facade and ground are
    rectangles scaled 20 x 3 and 20 x 6: a grazing view of the ground reprojects to 1.7e-4 px where this
    says 5.7e-5). Errors of a few times this scale are float32's, not the camera's.

    A float32 sensor that computes its rays at its retina and places them last (lincam's sensors) and
    Mitsuba's float32 intersection round each world position ``x`` to about ``u |x|`` (``u = 2^-24``, about
    6e-8): the ray's origin ``y`` by ``u |y|``, the hit point ``p`` by ``u |p|``, and the rounded direction
    (relative error ``u``) moves the hit across the ray by ``u |p - y| <= u (|p| + |y|)``. So ``p`` is off by
    at most ``2 u (|p| + |y|)`` world units across the ray, which the camera turns into
    ``2 u (|p| + |y|) |J(p)|`` pixels (``|J(p)|``: the local magnification, pixels per world unit, the
    spectral norm of the 2x3 Jacobian of the direct projection at ``p``). On top, the rounding of the
    retina-frame coordinates themselves costs about ``u (W + H)`` pixels. The scale is the largest of
    ``u (2 (|p| + |y|) |J(p)| + W + H)`` over the points. (Without the direction term, ``u (|p| + |y|) |J|``,
    a two-slit camera on a scene 800 units out was measured at 1.2x that.)

    Parameters
    ----------
    camera : LinearCamera
    points : (N, 3) ndarray
        World points seen by the camera (e.g. pixel-centre hit points).
    pixels : (N, 2) ndarray, optional
        Their pixel coordinates (default: their projections).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0:
        return 0.0
    px = camera.project(p) if pixels is None else np.asarray(pixels, dtype=np.float64)
    y = camera.retina_points(px)
    size = np.linalg.norm(camera.ex) * camera.width
    h = 1e-6 * np.maximum(np.linalg.norm(p - y, axis=1), size)[:, None]
    J = np.empty((p.shape[0], 2, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        J[:, :, k] = (camera.project(p + h * e) - camera.project(p - h * e)) / (2 * h)
    mag = np.linalg.norm(J, ord=2, axis=(1, 2))
    b = U32 * (2 * (np.linalg.norm(p, axis=1) + np.linalg.norm(y, axis=1)) * mag + camera.width + camera.height)
    b = b[np.isfinite(b)]
    return float(b.max()) if b.size else 0.0


def check_scene(scene: object, camera: LinearCamera, tolerance: float = DEFAULT_TOLERANCE) -> CheckResult:
    """Max / median / 99th percentile of ``|project(hit) - pixel centre|`` over all pixels that hit.

    The result also carries :func:`float32_bound` for these hit points (``bound``), and says when the
    tolerance asked for is below it (``below_float32``, and in :meth:`CheckResult.row`).
    """
    centres, p, valid = cast_pixel_centres(scene, camera)
    if not np.any(valid):
        return CheckResult(float("nan"), float("nan"), float("nan"), 0, len(centres), tolerance)
    err = np.linalg.norm(camera.project(p[valid]) - centres[valid], axis=1)
    err = np.where(np.isfinite(err), err, np.inf)
    bound = float32_bound(camera, p[valid], centres[valid])
    return CheckResult(float(err.max()), float(np.median(err)), float(np.percentile(err, 99)), int(valid.sum()),
                       len(centres), tolerance, bound)
