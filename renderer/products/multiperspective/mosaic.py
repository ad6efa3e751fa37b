"""Cubist mosaic presets and their per-tile cameras (the :class:`Mosaic` model and its sensor are plugins)."""

from __future__ import annotations

import math

import numpy as np

import cameras
from cameras import CameraError, LinearCamera

from ...plugins.sensors.mosaic import Mosaic, check_grid

__all__ = ["PRESETS", "preset", "tile_cameras"]

PRESETS = ("pinhole", "cubist", "multi-center", "faux-animation")


def tile_cameras(m: Mosaic) -> list[tuple[LinearCamera | None, str]]:
    """The linear camera of each triangle (in world coordinates; its retina is the GLC's plane z = 0,
    mapped affinely to the triangle's pixels) and its kind; (None, reason) where the tile is not a camera."""
    out = []
    T = m.world_from_glc
    for tri in m.triangles():
        P = np.array([m.vertex_pixel(*v) for v in tri])
        G = np.array([m.rays[v] for v in tri])  # (3, 4)
        # affine map pixel -> (s, t) on the plane z = 0
        Ah = np.c_[P, np.ones(3)]
        coef = np.linalg.solve(Ah, G[:, :2])  # rows: d/dpx, d/dpy, constant
        o = T @ np.array([coef[2, 0], coef[2, 1], 0.0, 1.0])
        ex = T[:3, :3] @ np.array([coef[0, 0], coef[0, 1], 0.0])
        ey = T[:3, :3] @ np.array([coef[1, 0], coef[1, 1], 0.0])
        try:
            cam = cameras.from_glc(G, retina=(o[:3] / o[3], ex, ey), width=m.width, height=m.height,
                                   world_from_glc=T)
            out.append((cam, cam.type))
        except CameraError as e:
            out.append((None, f"not a camera: {e}"))
    return out


def preset(name: str, width: int, height: int, *, grid: tuple[int, int] = (8, 6), strength: float = 0.15,
           seed: int = 0, eye: tuple = (0, 0, 3.9), target: tuple = (0, 0, 0), fov: float = 40.0,
           t: float = 0.0, unit: float = 1.0) -> Mosaic:
    """Mosaic presets around a pinhole view (GLC frame: the pinhole's retina plane at z = 0, z = 1 one unit
    further, so a vertex ray is its pinhole ray's crossings of the two planes):

    * ``pinhole``: every vertex ray from the one pinhole (the mosaic then equals the pinhole image);
    * ``cubist``: the pinhole's rays with their ``(u, v)`` ends moved by a seeded random field of
      ``strength`` (units of the plane z = 1): each tile a different GLC, the picture continuous but folded;
    * ``multi-center``: the centre of projection slides sideways across the image by ``strength`` x 8 units,
      so each column of tiles sees from its own viewpoint;
    * ``faux-animation``: ``cubist`` whose random field rotates with the phase ``t`` in [0, 1).

    ``unit`` is the scene's length scale (the standard scenes: 1; an XML scene: a quarter of its median
    depth): the multi-center slide is ``strength x 8 x unit``.
    """
    if name not in PRESETS:
        raise CameraError(f"`preset`: expected one of {', '.join(PRESETS)}, got {name!r}")
    nx, ny = check_grid(*grid, width, height)
    pin = cameras.look_at("pinhole", eye, target, fov=fov, width=width, height=height)
    # GLC frame: origin at the retina's top-left, x along ex, y along ey, z along the normal (unit steps)
    o, ex, ey, n = pin.retina_origin, pin.ex, pin.ey, pin.normal
    T = np.eye(4)
    T[:3, 0] = ex / np.linalg.norm(ex)
    T[:3, 1] = ey / np.linalg.norm(ey)
    T[:3, 2] = n
    T[:3, 3] = o
    Tinv = np.linalg.inv(T)
    C = pin.centre[:3]
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=(ny + 1, nx + 1, 2))
    noise2 = rng.normal(size=(ny + 1, nx + 1, 2))
    rays = np.zeros((ny + 1, nx + 1, 4))
    for j in range(ny + 1):
        for i in range(nx + 1):
            px = np.array([i * width / nx, j * height / ny])
            y = o + px[0] * ex + px[1] * ey
            centre = C.copy()
            if name == "multi-center":
                centre = C + (i / nx - 0.5) * strength * 8 * unit * (ex / np.linalg.norm(ex))
            d = y - centre
            a = Tinv @ np.append(y, 1.0)
            dl = Tinv[:3, :3] @ d
            b = a[:3] + dl / dl[2]  # crossing of z = 1
            uv = b[:2]
            if name == "cubist":
                uv = uv + strength * noise[j, i]
            elif name == "faux-animation":
                ph = 2 * math.pi * t
                uv = uv + strength * (math.cos(ph) * noise[j, i] + math.sin(ph) * noise2[j, i])
            rays[j, i] = [a[0], a[1], uv[0], uv[1]]
    return Mosaic(width, height, rays, T)
