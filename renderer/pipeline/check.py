"""Proof that images are right: each pixel-centre ray's hit point, projected back, lands on that pixel centre.

The point reprojected is the one on the sensor's own float32 ray at the hit distance (``o + t d``), so the
proof measures the sensor's rays: Mitsuba's interpolated ``si.p`` lies off a grazing ray by up to ~1e-4
scene units, which a correct camera would be blamed for. A check passes when the largest error is within the
tolerance and within :func:`float32_bound`, what float32 rounding of the ray can cost: a camera whose rays
are not the camera's (a retina moved by 0.01 px, a map conjugated by a 1e-6 perturbation) fails it.
"""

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
        """Some pixel hit, and the largest error is within the tolerance and within the float32 bound."""
        return self.hits > 0 and self.max <= self.tolerance and not self.above_float32

    @property
    def above_float32(self) -> bool:
        """True when the largest error exceeds what float32 rounding of the rays can explain: the sensor's rays
        are not the camera's, whatever the tolerance."""
        return self.hits > 0 and self.bound > 0 and self.max > self.bound

    @property
    def below_float32(self) -> bool:
        """True when the requested tolerance is below what float32 can give for this camera and scene."""
        return self.tolerance < self.bound

    def row(self) -> str:
        text = (f"max {self.max:.2e} px  median {self.median:.2e}  p99 {self.p99:.2e}  "
                f"({self.hits}/{self.pixels} pixels hit)  {'ok' if self.ok else 'FAIL'}  "
                f"(float32 error scale {self.bound:.1e} px)")
        if self.above_float32:
            text += ("  above the float32 error scale: the sensor's rays are not this camera's (float32 "
                     "rounding cannot explain it)")
        if self.below_float32:
            text += (f"  note: the tolerance {self.tolerance:g} px is below what float32 can give for this camera "
                     f"here ({self.bound:.1e} px: 1.2e-7 x distance from the origin x px per unit; "
                     "see docs/precision.md)")
        return text


def cast_film_positions(scene: object, s2: np.ndarray, pad_to: int | None = None,
                        on_ray: bool = False, normals: bool = False) -> tuple[np.ndarray, ...]:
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
    on_ray : bool
        Return the ray's own point at the hit distance, ``o + t d`` (the float32 ray's origin, direction and
        hit distance, combined in float64), instead of Mitsuba's ``si.p``: a point exactly on the ray the
        sensor made, so that its reprojection measures the sensor's ray and not the intersection's rounding
        (``si.p`` is interpolated on the shape and lies up to ~1e-4 scene units off a grazing ray).
    normals : bool
        Also return the geometric normals ``si.n`` of the hit surfaces and the rays' directions (a third and a
        fourth array); the sign of ``normal . direction`` says from which side of the surface the ray comes.
        Off by default: the two-array result is unchanged.

    Returns
    -------
    points : (N, 3) ndarray
        The hit points, as float64 (undefined where not ``valid``).
    valid : (N,) ndarray of bool
    normals : (N, 3) ndarray
        Only with ``normals``: unit geometric normals at the hits (float64 of float32; undefined where not
        ``valid``).
    directions : (N, 3) ndarray
        Only with ``normals``: the sensor rays' unit directions.
    """
    sensor = scene.sensors()[0]
    s2 = np.asarray(s2, dtype=np.float64).reshape(-1, 2)
    if not mi.variant().startswith(("llvm", "cuda")):  # scalar variants: one ray at a time (slow)
        pts, ok, nrm, dirs = [], [], [], []
        for u, v in s2:
            ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(float(u), float(v)), mi.Point2f(0.5, 0.5))
            si = scene.ray_intersect(ray)
            ok.append(bool(si.is_valid()))
            if on_ray:
                t = float(si.t)
                pts.append([float(ray.o[k]) + t * float(ray.d[k]) for k in range(3)])
            else:
                pts.append([float(si.p[0]), float(si.p[1]), float(si.p[2])])
            if normals:
                nrm.append([float(si.n[k]) for k in range(3)])
                dirs.append([float(ray.d[k]) for k in range(3)])
        out = (np.array(pts, dtype=np.float64).reshape(-1, 3), np.array(ok, dtype=bool))
        if normals:
            out += (np.array(nrm, dtype=np.float64).reshape(-1, 3), np.array(dirs, dtype=np.float64).reshape(-1, 3))
        return out
    n = len(s2)
    if pad_to is not None and pad_to > n:
        s2 = np.concatenate([s2, np.full((pad_to - n, 2), 0.5)])
    # copied into Dr.Jit's own (aligned) memory: a mapped NumPy buffer's alignment would enter the kernel
    u = np.ascontiguousarray(s2.T, dtype=np.float32)
    sample2 = mi.Point2f(dr.copy(mi.Float(u[0])), dr.copy(mi.Float(u[1])))
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), sample2, mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    valid = np.array(si.is_valid(), dtype=bool)[:n]
    extra: tuple[np.ndarray, ...] = ()
    if normals:
        nrm = np.array(dr.detach(si.n), dtype=np.float64).reshape(3, -1).T
        dirs = np.array(dr.detach(ray.d), dtype=np.float64).reshape(3, -1).T
        extra = (np.broadcast_to(nrm, (max(len(nrm), n), 3))[:n].copy(),
                 np.broadcast_to(dirs, (max(len(dirs), n), 3))[:n].copy())
    if on_ray:
        o = np.array(dr.detach(ray.o), dtype=np.float64).reshape(3, -1).T
        d = np.array(dr.detach(ray.d), dtype=np.float64).reshape(3, -1).T
        t = np.array(dr.detach(si.t), dtype=np.float64).ravel()
        o = np.broadcast_to(o, (len(t), 3))
        d = np.broadcast_to(d, (len(t), 3))
        with np.errstate(invalid="ignore", over="ignore"):
            p = (o + t[:, None] * d)[:n]
        return (p, valid) + extra
    p = np.array(dr.detach(si.p), dtype=np.float64).reshape(3, -1).T[:n]
    return (p, valid) + extra


def cast_pixel_centres(scene: object, camera: LinearCamera, on_ray: bool = False,
                       normals: bool = False) -> tuple[np.ndarray, ...]:
    """Cast the sensor's ray through every pixel centre with Mitsuba; returns (centres, hit points, valid).

    The rays come from the scene's own sensor (the plugin under test), not from ``camera.rays``;
    ``on_ray``: the points on the rays; ``normals``: also the hits' geometric normals and the rays' directions
    (a fourth and fifth array; see :func:`cast_film_positions`).
    """
    film = scene.sensors()[0].film()
    off = np.array([int(v) for v in film.crop_offset()], dtype=float)
    size = np.array([int(v) for v in film.crop_size()], dtype=float)
    jj, ii = np.meshgrid(np.arange(int(size[1])) + off[1], np.arange(int(size[0])) + off[0], indexing="ij")
    centres = np.stack([ii.ravel() + 0.5, jj.ravel() + 0.5], axis=1)
    return (centres,) + cast_film_positions(scene, (centres - off) / size, on_ray=on_ray, normals=normals)


def float32_bound(camera: LinearCamera, points: np.ndarray, pixels: np.ndarray | None = None) -> float:
    """The float32 error scale of ``camera`` seeing ``points`` (pixels): what rounding world positions to
    float32 costs in reprojection, ``u (2 (|p| + |y|) |J(p)| + W + H)``.

    It bounds the reprojection of points on the sensor's float32 rays (:func:`check_scene` measures those):
    measured at 0.04 to 0.49 of it for every kind on the standard scenes, the user scenes of the tests and
    grazing views (a 40-unit floor seen edge-on). It does not bound the reprojection of Mitsuba's
    intersection points ``si.p``, which a shape's own transform and grazing incidence move off the ray (the
    street's ground seen grazing: 1.7e-4 px against 5.7e-5; a grazing floor 1.3e-3 px against 2.3e-4).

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

    ``hit`` is the point of the sensor's ray at the hit distance (``o + t d``, :func:`cast_film_positions`
    with ``on_ray``). The result also carries :func:`float32_bound` for these points (``bound``); it passes
    when the largest error is within ``tolerance`` and within the bound (``above_float32`` otherwise), and
    says when the tolerance asked for is below the bound (``below_float32``, and in :meth:`CheckResult.row`).
    """
    centres, p, valid = cast_pixel_centres(scene, camera, on_ray=True)
    if not np.any(valid):
        return CheckResult(float("nan"), float("nan"), float("nan"), 0, len(centres), tolerance)
    err = np.linalg.norm(camera.project(p[valid]) - centres[valid], axis=1)
    err = np.where(np.isfinite(err), err, np.inf)
    bound = float32_bound(camera, p[valid], centres[valid])
    return CheckResult(float(err.max()), float(np.median(err)), float(np.percentile(err, 99)), int(valid.sum()),
                       len(centres), tolerance, bound)
