"""Proof that images are right: each pixel-centre ray's hit point, projected back, lands on that pixel centre."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cameras import LinearCamera

__all__ = ["CheckResult", "check_scene", "cast_pixel_centres", "cast_film_positions", "DEFAULT_TOLERANCE"]

#: Default pass threshold on the largest reprojection error, in pixels (float32 rendering).
DEFAULT_TOLERANCE = 1e-3


@dataclass(frozen=True)
class CheckResult:
    """Reprojection errors (pixels) over the pixels whose centre ray hit the scene."""

    max: float
    median: float
    p99: float
    hits: int
    pixels: int
    tolerance: float

    @property
    def ok(self) -> bool:
        return self.hits > 0 and self.max <= self.tolerance

    def row(self) -> str:
        return (f"max {self.max:.2e} px  median {self.median:.2e}  p99 {self.p99:.2e}  "
                f"({self.hits}/{self.pixels} pixels hit)  {'ok' if self.ok else 'FAIL'}")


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
    import drjit as dr
    import mitsuba as mi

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


def check_scene(scene: object, camera: LinearCamera, tolerance: float = DEFAULT_TOLERANCE) -> CheckResult:
    """Max / median / 99th percentile of ``|project(hit) - pixel centre|`` over all pixels that hit."""
    centres, p, valid = cast_pixel_centres(scene, camera)
    if not np.any(valid):
        return CheckResult(float("nan"), float("nan"), float("nan"), 0, len(centres), tolerance)
    err = np.linalg.norm(camera.project(p[valid]) - centres[valid], axis=1)
    err = np.where(np.isfinite(err), err, np.inf)
    return CheckResult(float(err.max()), float(np.median(err)), float(np.percentile(err, 99)), int(valid.sum()),
                       len(centres), tolerance)
