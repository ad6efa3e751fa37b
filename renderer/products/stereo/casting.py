"""Rays cast into a loaded scene: first hits of any rays, and of a grid of a camera's rays on front faces."""

from __future__ import annotations

from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from cameras import LinearCamera

__all__ = ["FREE_SPACE_GRID", "grid_hits"]

#: Rays cast per view: a (columns, rows) grid of pixel positions from the first pixel centre to the last, the same
#: for every view (one compiled kernel).
FREE_SPACE_GRID = (48, 36)


def _grid_pixels(cam: LinearCamera, grid: tuple[int, int]) -> np.ndarray:
    gx, gy = grid  # evenly spaced from the first pixel centre to the last (the image's outermost rays included)
    xs = np.linspace(0.5, cam.width - 0.5, gx) if gx > 1 else np.array([0.5 * cam.width])
    ys = np.linspace(0.5, cam.height - 0.5, gy) if gy > 1 else np.array([0.5 * cam.height])
    jj, ii = np.meshgrid(ys, xs, indexing="ij")
    return np.stack([ii.ravel(), jj.ravel()], axis=1)


def _cast(scene_obj: Any, o: np.ndarray, d: np.ndarray, pad_to: int = 0) -> tuple[np.ndarray, ...]:
    """First hits of rays ``(o, d)`` (N, 3): ``valid``, distance ``t``, geometric normal ``n``, ``two_sided``.

    At least ``pad_to`` rays are cast (copies of the first, discarded): Dr.Jit writes the array size into the
    kernel, so casts of varying sizes padded to one size reuse one compiled kernel."""
    k = len(o)
    if mi.variant().startswith(("llvm", "cuda")):
        if 0 < k < pad_to:
            o = np.concatenate([o, np.broadcast_to(o[:1], (pad_to - k, 3))])
            d = np.concatenate([d, np.broadcast_to(d[:1], (pad_to - k, 3))])
        oc = np.ascontiguousarray(o.T, dtype=np.float32)
        dc = np.ascontiguousarray(d.T, dtype=np.float32)
        ray = mi.Ray3f(mi.Point3f(*(dr.copy(mi.Float(c)) for c in oc)),
                       mi.Vector3f(*(dr.copy(mi.Float(c)) for c in dc)))
        si = scene_obj.ray_intersect(ray)
        valid = np.array(si.is_valid(), dtype=bool).ravel()
        t = np.array(dr.detach(si.t), dtype=np.float64).ravel()
        n = np.array(dr.detach(si.n), dtype=np.float64).reshape(3, -1).T
        flags = np.array(si.bsdf().flags(), dtype=np.uint64).ravel()
        m = len(o)
        valid, t, flags = (np.broadcast_to(a, (m,))[:k].copy() for a in (valid, t, flags))
        n = np.broadcast_to(n, (m, 3))[:k].copy()
    else:  # scalar variants: one ray at a time
        rows = []
        for oo, dd in zip(o, d):
            si = scene_obj.ray_intersect(mi.Ray3f(mi.Point3f(*oo), mi.Vector3f(*dd)))
            ok = bool(si.is_valid())
            rows.append((ok, float(si.t), [float(si.n[j]) for j in range(3)], int(si.bsdf().flags()) if ok else 0))
        valid = np.array([r[0] for r in rows], dtype=bool)
        t = np.array([r[1] for r in rows], dtype=np.float64)
        n = np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 3)
        flags = np.array([r[3] for r in rows], dtype=np.uint64)
    two_sided = (flags & np.uint64(int(mi.BSDFFlags.BackSide))) != 0
    return valid, t, n, two_sided


def grid_hits(scene_obj: Any, cam: LinearCamera, grid: tuple[int, int] = FREE_SPACE_GRID) -> np.ndarray:
    """World points (rows, columns, 3) where a ``grid`` (columns, rows) of ``cam``'s rays (first to last pixel
    centre, as :func:`free_space` casts them) first meets ``scene_obj`` on a front face; NaN where a ray misses or
    first meets a back face."""
    gx, gy = (int(g) for g in grid)
    if gx < 1 or gy < 1:
        raise ValueError(f"`grid`: expected two positive integers (columns, rows), got {grid!r}")
    out = np.full((gy * gx, 3), np.nan)
    o, d = cam.rays(_grid_pixels(cam, (gx, gy)))
    _front_hits(scene_obj, o, d, out)
    return out.reshape(gy, gx, 3)


def _front_hits(scene_obj: Any, o: np.ndarray, d: np.ndarray, out: np.ndarray, pad_to: int = 0) -> np.ndarray:
    """First front-face hits of rays ``(o, d)`` written into ``out`` (N, 3) where there is one; returns where."""
    ok = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(d), axis=1)
    o, d = np.where(ok[:, None], o, 0.0), np.where(ok[:, None], d, [0.0, 0.0, 1.0])
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    valid, t, n, _ = _cast(scene_obj, o, d, pad_to=pad_to)
    keep = ok & valid & np.isfinite(t) & (np.sum(n * d, axis=1) < 0)
    out[keep] = o[keep] + t[keep, None] * d[keep]
    return keep
