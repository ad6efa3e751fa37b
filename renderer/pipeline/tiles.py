"""Tiled renders: film crop windows one at a time, stitched into a tiled EXR; identical to an untiled render.

Mitsuba's samplers number their random streams by position in the (crop) wavefront, so a crop window would
draw other random numbers than the same pixels of a full render. The ``lincam_pixel`` sampler seeds every
sample by its *global* pixel and sample index instead (``sample_tea_32(seed, (y W + x) spp + s)``), so a pixel
gets the same samples whatever window it is rendered in; with the box pixel filter (no splatting across
tile borders) tiles stitch into exactly the untiled image (to float rounding of differently fused kernels,
measured <= 2e-6). For the full film its seeding is that of Mitsuba's ``independent`` sampler, so a tiled render
equals the untiled render with lincam's defaults (box filter, independent sampler) and the same seed.
Scenes whose renders are not reproducible at all in Mitsuba 3.9 (the checker room, see
the notes) cannot be reproduced tile by tile either.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np
import OpenImageIO as oiio

from cameras import LinearCamera

from ..errors import RendererError, WriteError
from .imageio import _reason, atomic_path, exr_planes
from .progress import Progress
from .render import RenderSettings, film_channels
from .scene import SceneSource, resolve_scene

__all__ = ["render_tiled", "render_full_pixel_seeded", "tiles", "tile_settings"]


def tiles(width: int, height: int, tile: int) -> list[tuple[int, int, int, int]]:
    """Crop windows ``(x, y, w, h)`` covering the image in row-major order."""
    if tile <= 0:
        raise RendererError(f"`tile`: expected a positive tile size, got {tile}")
    return [(x, y, min(tile, width - x), min(tile, height - y)) for y in range(0, height, tile)
            for x in range(0, width, tile)]


def tile_settings(scene: str | SceneSource, *, rfilter: str | None = None, sampler: str | None = None,
                  sensor_index: int = 0, params: dict[str, Any] | None = None) -> tuple[int | None, str, str]:
    """``(base_seed, filter, sampler)`` a tiled render of ``scene`` would use, or the reason it cannot tile.

    The effective filter and sampler are the given ones, else the XML scene's (its film's filter, Mitsuba's
    Gaussian when it names none; its sampler), else lincam's defaults (box, independent). ``base_seed`` is the
    XML sampler's own ``seed`` property, which ``mi.render``'s seed adds to (None for standard scenes: their
    sampler's ``seed`` property is the render seed, see :func:`renderer.plugins.sensor_dict`).

    Raises
    ------
    RendererError
        A filter other than box (it spreads each sample over neighbouring pixels, across tile borders) or a
        sampler other than independent (its sample pattern depends on the crop window).
    """
    sc = resolve_scene(scene, sensor_index=sensor_index, params=params)
    smp, base = sc.sampler(sampler)
    f = rfilter or sc.settings().rfilter
    if f != "box":
        raise RendererError(f"--tile: cannot tile with the {f} filter: it spreads each sample over neighbouring "
                            f"pixels, across tile borders, so tiles would not add up to the untiled image; use "
                            f"--filter box (lincam's default) or render untiled")
    if smp != "independent":
        raise RendererError(f"--tile: cannot tile with the {smp} sampler: its sample pattern depends on the "
                            f"window rendered, so a tile would not get the untiled image's samples; use --sampler "
                            f"independent (lincam's default) or render untiled")
    return base, f, smp


def _scene(scene: SceneSource, camera: LinearCamera, crop: tuple[int, int, int, int], spp: int, base_seed: int,
           integrator: dict[str, Any] | None = None, aovs: tuple[str, ...] = ()) -> Any:
    if not str(mi.variant()).startswith(("llvm", "cuda")):
        raise RendererError(f"tiled renders need a JIT variant (llvm_ad_rgb, cuda_ad_rgb): the pixel-seeded "
                            f"sampler `lincam_pixel` is vectorized Dr.Jit code; got {mi.variant()} (render untiled)")
    sc_dict_sampler = {"type": "lincam_pixel", "sample_count": int(spp), "seed": int(base_seed),
                       "film_width": camera.width, "crop_x": crop[0], "crop_y": crop[1], "crop_w": crop[2]}
    return scene.load(camera, spp=spp, seed=0, crop=crop, rfilter={"type": "box"}, sampler_dict=sc_dict_sampler,
                      integrator=integrator, aovs=aovs)


def render_full_pixel_seeded(scene: str | SceneSource, camera: LinearCamera, *, spp: int, seed: int = 0) -> np.ndarray:
    """The untiled render with the same sampler and filter as :func:`render_tiled` (for comparisons); for a
    standard scene it equals the untiled ``render`` with lincam's defaults (box, independent) and ``seed``."""
    sc = _scene(resolve_scene(scene), camera, (0, 0, camera.width, camera.height), spp, seed)[0]
    mi.render(sc, spp=spp, seed=seed)
    return film_channels(sc.sensors()[0].film())["rgb"]


def render_tiled(scene: str | SceneSource, camera: LinearCamera, out: str | Path | None, *, tile: int = 1024,
                 spp: int = 16, seed: int = 0, stream: Any = None, keep: bool = False,
                 integrator: dict[str, Any] | None = None,
                 rfilter: str | None = None, sampler: str | None = None, sensor_index: int = 0,
                 params: dict[str, Any] | None = None, progress: bool | None = None,
                 aovs: tuple[str, ...] = ()) -> np.ndarray | None:
    """Render ``camera``'s image tile by tile and write a tiled float EXR (atomically).

    The image is the untiled render of the same scene, camera, ``spp``, ``seed``, ``integrator``,
    ``sensor_index``, ``params`` and ``aovs`` (each a named set of EXR channels, as ``render`` writes them)
    with a box filter and the independent sampler (lincam's defaults; to float
    rounding): each sample is seeded by its global pixel and sample index as Mitsuba's independent sampler
    seeds it by its place in the full film's wavefront. Other filters or samplers are refused
    (:func:`tile_settings`). The header's ``lincam:settings`` records what was rendered.

    Peak memory is bounded by one tile's render plus one tile of output: the EXR is written tile by tile.
    With ``keep`` the stitched RGB image is also returned (then the whole image is in memory). Progress
    (:class:`renderer.pipeline.progress.Progress` on ``stream``, default stderr): a bar on a terminal, a line every
    tenth of the tiles in a log; none with ``progress=False``.
    """
    stream = stream or sys.stderr
    scene = resolve_scene(scene, sensor_index=sensor_index, params=params)
    base, f, smp = tile_settings(scene, rfilter=rfilter, sampler=sampler)
    base = int(seed) if base is None else base
    W, H = camera.width, camera.height
    tile = min(int(tile), max(W, H))  # a tile larger than the image is the image (its buffer is tile x tile)
    crops = tiles(W, H, tile)

    rs = RenderSettings(spp=int(spp), seed=int(seed), aovs=tuple(aovs), integrator=integrator)
    full = np.zeros((H, W, 3), dtype=np.float32) if keep else None

    bar = Progress(len(crops), "tiles", enabled=progress is not False, stream=stream)
    ctx = atomic_path(out) if out is not None else None
    tmp = ctx.__enter__() if ctx is not None else None
    try:
        o = None
        for x, y, w, h in crops:
            sc, used = _scene(scene, camera, (x, y, w, h), spp, base, integrator, tuple(aovs))
            mi.render(sc, spp=spp, seed=seed)
            chans = film_channels(sc.sensors()[0].film())
            del sc
            names, data = exr_planes(chans)
            img = chans["rgb"].astype(np.float32)
            if o is None and tmp is not None:  # opened after the first tile: its planes name the channels
                settings = rs.tiled_header(scene, mi.variant(), tile=tile, rfilter=f, sampler=smp,
                                           integrator=used["integrator"], size=(W, H))
                spec = oiio.ImageSpec(W, H, len(names), "float")
                spec.channelnames = tuple(names)
                spec.tile_width = spec.tile_height = int(tile)
                spec.attribute("compression", "zip")
                spec.attribute("lincam:camera", json.dumps(camera.to_dict()))
                spec.attribute("lincam:settings", json.dumps(settings))
                o = oiio.ImageOutput.create(str(tmp))
                if o is None or not o.open(str(tmp), spec):
                    why = oiio.geterror() or "the image library refused a tiled EXR"
                    raise WriteError(f"cannot write {out}: {why}")
            if o is not None:
                buf = np.zeros((tile, tile, data.shape[2]), dtype=np.float32)
                buf[:h, :w] = data
                if not o.write_tile(x, y, 0, buf):
                    msg = o.geterror().replace(str(tmp), str(out))
                    raise WriteError(f"cannot write tile ({x}, {y}) of {out}: {_reason(Path(out), msg)}")
            if full is not None:
                full[y:y + h, x:x + w] = img
            bar.update()
        bar.close()
        if o is not None:
            if not o.close() or o.has_error:
                raise WriteError(f"cannot write {out}: {o.geterror() or oiio.geterror() or 'closing it failed'}")
    except BaseException:
        bar.close()
        if ctx is not None:
            ctx.__exit__(RuntimeError, None, None)
        raise
    if ctx is not None:
        ctx.__exit__(None, None, None)
    return full
