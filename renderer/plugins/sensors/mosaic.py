"""The ``glc_mosaic`` sensor plugin: a triangulated grid of General Linear Cameras (a :class:`Mosaic`) as one sensor."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from cameras import CameraError
from cameras.camfile import read_data_file, write_text_atomic

from ..defaults import DEFAULT_FILTER, DEFAULT_SAMPLER
from .rayfield import RayFieldSensor

__all__ = ["MAX_CELLS", "Mosaic", "MosaicSensor", "check_grid", "mosaic_sensor_dict"]

#: Most grid cells a mosaic may have (classifying its 2 x cells tiles takes about 1 ms each), and the least
#: cell size in pixels.
MAX_CELLS = 4096
MIN_CELL_PX = 2


def check_grid(nx: Any, ny: Any, width: int, height: int) -> tuple[int, int]:
    """A mosaic grid of ``nx x ny`` cells: positive integers, at most :data:`MAX_CELLS` cells, each cell at least
    :data:`MIN_CELL_PX` pixels wide and high (:class:`CameraError` otherwise)."""
    for v in (nx, ny):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise CameraError(f"`grid`: expected two positive integers, got {nx!r} x {ny!r}")
    nx, ny = int(nx), int(ny)
    if nx * ny > MAX_CELLS:
        raise CameraError(f"`grid`: {nx}x{ny} = {nx * ny} cells, more than {MAX_CELLS} (each of its 2 triangles "
                          "is a camera of its own; 64x64 takes about 10 s to set up)")
    if nx > width // MIN_CELL_PX or ny > height // MIN_CELL_PX:
        raise CameraError(f"`grid`: {nx}x{ny} cells on a {width}x{height} image leave less than {MIN_CELL_PX} "
                          f"pixels per cell; at most {max(width // MIN_CELL_PX, 1)}x{max(height // MIN_CELL_PX, 1)}")
    return nx, ny


@dataclass
class Mosaic:
    """A ray grid: ``rays[j, i] = (s, t, u, v)``, the vertex ray through ``(s, t, 0)`` and ``(u, v, 1)`` of the
    GLC frame, at the image point ``(i W / nx, j H / ny)``; ``world_from_glc`` places the frame.

    Each grid cell is split along its diagonal into two triangles; the triangle's three vertex rays are the
    generators of its General Linear Camera (Yu and McMillan), and a pixel's ray is the barycentric
    combination of them, so neighbouring tiles share their edge rays and the picture is continuous.
    """

    width: int
    height: int
    rays: np.ndarray  # (ny + 1, nx + 1, 4)
    world_from_glc: np.ndarray

    @property
    def grid(self) -> tuple[int, int]:
        return self.rays.shape[1] - 1, self.rays.shape[0] - 1

    def to_dict(self) -> dict[str, Any]:
        nx, ny = self.grid
        return {"format": "lincam-mosaic", "version": 1, "width": self.width, "height": self.height,
                "grid": [nx, ny], "world_from_glc": self.world_from_glc.tolist(), "rays": self.rays.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Mosaic:
        if not isinstance(d, dict) or d.get("format", "lincam-mosaic") != "lincam-mosaic":
            raise CameraError("mosaic file: expected a JSON object with format 'lincam-mosaic'")
        try:
            nx, ny = d["grid"]
            W, H = d["width"], d["height"]
            for k, v in (("width", W), ("height", H)):
                if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 2**16:
                    raise CameraError(f"mosaic file: `{k}`: expected an integer in [1, 65536], got {v!r}")
            nx, ny = check_grid(nx, ny, W, H)
            rays = np.asarray(d["rays"], dtype=np.float64)
            T = np.asarray(d.get("world_from_glc", np.eye(4)), dtype=np.float64)
        except (KeyError, TypeError, ValueError) as e:
            raise CameraError(f"mosaic file: missing or malformed key ({type(e).__name__}: {e})") from None
        if rays.shape != (ny + 1, nx + 1, 4):
            raise CameraError(f"mosaic file: `rays` must have shape ({ny + 1}, {nx + 1}, 4) for grid {nx}x{ny}, got "
                              f"{rays.shape}")
        if T.shape != (4, 4) or not np.all(np.isfinite(rays)) or not np.all(np.isfinite(T)):
            raise CameraError("mosaic file: `world_from_glc` must be 4x4 and `rays` finite")
        return cls(W, H, rays, T)

    def save(self, path: str | os.PathLike) -> None:
        write_text_atomic(path, json.dumps(self.to_dict()) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike) -> Mosaic:
        d = read_data_file(path, "mosaic file", CameraError)
        try:
            return cls.from_dict(d)
        except CameraError as e:
            raise CameraError(f"{path}: {e}") from None

    def triangles(self) -> list[tuple[tuple[int, int], tuple[int, int], tuple[int, int]]]:
        """Vertex indices ((j, i) triples) of every triangle, in the sensor's order."""
        nx, ny = self.grid
        tris = []
        for j in range(ny):
            for i in range(nx):
                tris.append(((j, i), (j, i + 1), (j + 1, i)))          # upper-left
                tris.append(((j, i + 1), (j + 1, i + 1), (j + 1, i)))  # lower-right
        return tris

    def vertex_pixel(self, j: int, i: int) -> np.ndarray:
        nx, ny = self.grid
        return np.array([i * self.width / nx, j * self.height / ny])


class MosaicSensor(RayFieldSensor):
    """GLC mosaic sensor (``glc_mosaic``): one render of a whole triangulated grid of General Linear Cameras.

    ============== ========= ==================================================================
    Parameter      Type      Description
    ============== ========= ==================================================================
    grid_x, grid_y integer   Tiles across and down (the film's width and height are split evenly)
    rays           string    ``(grid_y+1) (grid_x+1) 4`` numbers: each vertex ray's ``s t u v``, row-major
    to_world       transform GLC frame -> world (planes z = 0 and z = 1 of the frame)
    near_clip      float     Ray start, distance along the ray from the z = 0 plane (default 0)
    ============== ========= ==================================================================

    Per sample the pixel's tile is looked up in Dr.Jit (cell from the film position, then the triangle
    from the diagonal test), its three vertex rays gathered and combined with the pixel's barycentric
    weights: the ray through ``sum w (s, t, 0)`` and ``sum w (u, v, 1)``. ``rays`` is exposed to
    :func:`mitsuba.traverse` (a flat ``Float`` array) and can be updated without recompiling.
    """

    def __init__(self, props: mi.Properties) -> None:
        mi.Sensor.__init__(self, props)
        self.m_needs_sample_3 = False
        self._nx = int(props.get("grid_x", 1))
        self._ny = int(props.get("grid_y", 1))
        if self._nx < 1 or self._ny < 1:
            raise ValueError(f"glc_mosaic: `grid_x`, `grid_y` must be >= 1, got {self._nx}, {self._ny}")
        text = props.get("rays", "")
        vals = np.array([float(x) for x in str(text).split()], dtype=np.float64)
        need = (self._nx + 1) * (self._ny + 1) * 4
        if vals.size != need:
            raise ValueError(f"glc_mosaic: property `rays`: expected {need} numbers for a {self._nx}x{self._ny} grid, "
                             f"got {vals.size}")
        self.m_near = mi.Float(float(props.get("near_clip", 0.0)))
        self.m_rays = mi.Float(vals.astype(np.float32))
        self._init_film()
        dr.make_opaque(self.m_rays)

    def _ray(self, px: mi.Float, py: mi.Float) -> tuple[mi.Point3f, mi.Vector3f]:
        nx, ny = self._nx, self._ny
        gx = px * (nx / self._W)
        gy = py * (ny / self._H)
        ci = dr.clip(mi.Int32(dr.floor(gx)), 0, nx - 1)
        cj = dr.clip(mi.Int32(dr.floor(gy)), 0, ny - 1)
        fx = gx - mi.Float(ci)
        fy = gy - mi.Float(cj)
        upper = fx + fy <= 1.0
        # vertices: upper-left (v00, v10, v01) weights (1-fx-fy, fx, fy); lower-right (v10, v11, v01)
        # weights (1-fy, fx+fy-1, 1-fx)
        w_a = dr.select(upper, 1.0 - fx - fy, 1.0 - fy)
        w_b = dr.select(upper, fx, fx + fy - 1.0)
        w_c = dr.select(upper, fy, 1.0 - fx)
        stride = nx + 1
        i_a = dr.select(upper, cj * stride + ci, cj * stride + ci + 1)
        i_b = dr.select(upper, cj * stride + ci + 1, (cj + 1) * stride + ci + 1)
        i_c = (cj + 1) * stride + ci
        comps = []
        for k in range(4):
            ga = dr.gather(mi.Float, self.m_rays, mi.UInt32(i_a * 4 + k))
            gb = dr.gather(mi.Float, self.m_rays, mi.UInt32(i_b * 4 + k))
            gc = dr.gather(mi.Float, self.m_rays, mi.UInt32(i_c * 4 + k))
            comps.append(w_a * ga + w_b * gb + w_c * gc)
        s, t, u, v = comps
        a = mi.Point3f(s, t, 0.0)
        d = dr.normalize(mi.Vector3f(u - s, v - t, 1.0))
        return a, d

    def traverse(self, callback: mi.TraversalCallback) -> None:
        mi.Sensor.traverse(self, callback)
        callback.put("rays", self.m_rays, mi.ParamFlags.NonDifferentiable)
        callback.put("near_clip", self.m_near, mi.ParamFlags.NonDifferentiable)
        callback.put("to_world", self.m_to_world, mi.ParamFlags.NonDifferentiable)

    def parameters_changed(self, keys: list[str]) -> None:
        mi.Sensor.parameters_changed(self, keys)
        if dr.width(self.m_rays) != (self._nx + 1) * (self._ny + 1) * 4:
            raise ValueError("glc_mosaic: `rays` changed size; the grid is fixed at load time")
        dr.make_opaque(self.m_rays, self.m_near)

    def to_string(self) -> str:
        return f"MosaicSensor[grid = {self._nx}x{self._ny}, film = {self.film()}]"



def mosaic_sensor_dict(m: Mosaic, *, spp: int = 16, seed: int = 0, rfilter: dict | None = None) -> dict[str, Any]:
    """A ``mi.load_dict`` dict of the ``glc_mosaic`` sensor for a mosaic (``rfilter`` default: lincam's
    :data:`renderer.plugins.defaults.DEFAULT_FILTER`, its sampler
    :data:`renderer.plugins.defaults.DEFAULT_SAMPLER`)."""
    nx, ny = m.grid
    film = {"type": "hdrfilm", "width": m.width, "height": m.height, "component_format": "float32",
            "rfilter": rfilter if rfilter is not None else {"type": DEFAULT_FILTER}}
    return {"type": "glc_mosaic", "grid_x": nx, "grid_y": ny,
            "rays": " ".join(repr(float(x)) for x in m.rays.ravel()),
            "to_world": mi.ScalarTransform4f(m.world_from_glc.tolist()), "film": film,
            "sampler": {"type": DEFAULT_SAMPLER, "sample_count": int(spp), "seed": int(seed)}}
