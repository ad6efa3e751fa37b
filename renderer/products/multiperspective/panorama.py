"""Panoramas of long scenes in one render (pushbroom, crossed-slits) and the classical slit-scan mosaic."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
from cameras import CameraError, LinearCamera

from ...pipeline.render import film_channels, load_scene
from ...plugins import set_camera
from ...plugins.variants import set_variant

__all__ = ["PanoramaSpec", "panorama_camera", "slit_scan", "render_panorama", "psnr"]


@dataclass(frozen=True)
class PanoramaSpec:
    """A panorama along a straight path, in scene units.

    ``start`` / ``end``: the path's end points (the camera moves along it; the image spans it); ``look``:
    the viewing direction (normal to the path); ``up``; ``vfov``: vertical field of view in degrees;
    ``slit_distance``: for crossed-slits, the distance of the second (vertical) slit behind the path
    (``None``: a pushbroom, i.e. the second slit at infinity); ``retina_distance``: where the retina sits
    in front of the path.
    """

    start: tuple[float, float, float] = (-16.0, 1.2, 3.0)
    end: tuple[float, float, float] = (16.0, 1.2, 3.0)
    look: tuple[float, float, float] = (0.0, 0.0, -1.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    vfov: float = 60.0
    slit_distance: float | None = None
    retina_distance: float = 0.5


def panorama_camera(spec: PanoramaSpec, width: int, height: int) -> LinearCamera:
    """The pushbroom (or crossed-slits) camera of a panorama: one slit is the path itself.

    The retina is the plane ``retina_distance`` in front of the path, spanning the path's length across
    ``width`` pixels, so column ``i`` of a pushbroom sees the scene from the path point at ``i / width`` of
    the way; the vertical field of view is ``vfov``. With ``slit_distance = d`` a vertical slit ``d`` behind
    the middle of the path gives a crossed-slits panorama (Zomet et al.): horizontally perspective from the
    vertical slit, so depth no longer stretches the scene horizontally as in a pushbroom.
    """
    a, b = np.asarray(spec.start, float), np.asarray(spec.end, float)
    along = b - a
    length = np.linalg.norm(along)
    if length == 0:
        raise CameraError("`start`, `end`: the path has zero length")
    xdir = along / length
    look = np.asarray(spec.look, float)
    look = look - (look @ xdir) * xdir
    if np.linalg.norm(look) < 1e-9:
        raise CameraError("`look`: must not be along the path")
    look /= np.linalg.norm(look)
    up = np.asarray(spec.up, float)
    down = np.cross(look, xdir)
    if down @ up > 0:
        down = -down
    if not 0 < spec.vfov < 180:
        raise CameraError(f"`vfov`: expected degrees in (0, 180), got {spec.vfov}")
    f = spec.retina_distance
    s = length / width
    half_h = f * np.tan(np.radians(spec.vfov) / 2)
    sy = 2 * half_h / height
    ex = xdir * s
    ey = down * sy
    o = a + f * look - 0.5 * height * ey
    if spec.slit_distance is None:
        return cameras.pushbroom((a, xdir), plane_normal=xdir, retina=(o, ex, ey), width=width, height=height)
    d = float(spec.slit_distance)
    if d <= 0:
        raise CameraError(f"`slit_distance`: expected a positive distance behind the path, got {d}")
    mid = 0.5 * (a + b)
    # the vertical slit behind the path; the retina spans what the crossed slits see of the path
    vpoint = mid - d * look
    scale = (d + f) / d  # retina points are further from the vertical slit than the path is
    ex2 = ex * scale
    o2 = mid + f * look - 0.5 * width * ex2 - 0.5 * height * ey
    return cameras.two_slit((a, xdir), (vpoint, -down), retina=(o2, ex2, ey), width=width, height=height)


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR in dB with the peak at the 99.9th percentile of ``b``."""
    mse = float(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2))
    peak = float(np.percentile(b, 99.9)) or 1.0
    return float("inf") if mse == 0 else 10 * np.log10(peak * peak / mse)


def slit_scan(scene: str, spec: PanoramaSpec, width: int, height: int, strips: int, *, spp: int, seed: int = 0,
              depth: float = 7.0, variant: str | None = None) -> tuple[np.ndarray, float]:
    """The classical panorama: ``strips`` pinhole renders along the path, the central strip of each.

    Pinhole ``k`` sits on the path above the middle of strip ``k``, looks along ``look`` and has the
    pushbroom's vertical field; its horizontal pixel pitch matches the pushbroom's column spacing at
    ``depth`` (scene units in front of the path), where the strips join seamlessly. Off that depth the
    strips are stretched or squeezed, which is the slit-scan's artefact; with one column per strip the
    mosaic is the pushbroom image. All strips reuse one loaded scene (the sensor is updated in place) and a
    box pixel filter (a narrow film would otherwise lose the filter's outer samples); compare with a
    box-filtered single render.
    Returns the mosaic and the wall time.
    """
    if width % strips:
        raise CameraError(f"`strips`: expected a divisor of the width {width}, got {strips}")
    set_variant(variant)
    push = panorama_camera(PanoramaSpec(**{**spec.__dict__, "slit_distance": None}), width, height)
    a, b = np.asarray(spec.start, float), np.asarray(spec.end, float)
    xdir = (b - a) / np.linalg.norm(b - a)
    look = np.cross(push.ey / np.linalg.norm(push.ey), xdir)
    look = -look if look @ np.asarray(spec.look, float) < 0 else look
    w = width // strips
    f = spec.retina_distance
    s = np.linalg.norm(push.ex)
    ex = xdir * s * f / depth
    ey = push.ey
    out = np.zeros((height, width, 3), dtype=np.float32)
    t0 = time.perf_counter()
    sc = None
    for k in range(strips):
        c0 = k * w
        centre = a + (c0 + 0.5 * w) * s * xdir
        o = centre + f * look - 0.5 * w * ex - 0.5 * height * ey
        pin = cameras.pinhole(centre, retina=(o, ex, ey), width=w, height=height)
        if sc is None:  # one scene for every strip: the sensor moves, the kernel is reused
            sc = load_scene(scene, pin, spp=spp, seed=seed, rfilter={"type": "box"})  # strips: no filter bleed
        else:
            set_camera(sc.sensors()[0], pin)
        mi.render(sc, spp=spp, seed=seed + k)
        out[:, c0:c0 + w] = film_channels(sc.sensors()[0].film())["rgb"]
    return out, time.perf_counter() - t0


def render_panorama(scene: str, spec: PanoramaSpec, width: int, height: int, *, spp: int = 64, seed: int = 0,
                    method: str = "linear", strips: int = 64, depth: float = 7.0,
                    variant: str | None = None, rfilter: dict | None = None) -> dict[str, Any]:
    """Render a panorama: ``method="linear"`` (one render of the linear camera) or ``"slit-scan"``."""
    cam = panorama_camera(spec, width, height)
    if method == "slit-scan":
        img, secs = slit_scan(scene, spec, width, height, strips, spp=spp, seed=seed, depth=depth, variant=variant)
        return {"rgb": img, "camera": cam, "seconds": secs}
    if method != "linear":
        raise CameraError(f"`method`: expected 'linear' or 'slit-scan', got {method!r}")
    set_variant(variant)
    t0 = time.perf_counter()
    sc = load_scene(scene, cam, spp=spp, seed=seed, rfilter=rfilter)
    mi.render(sc, spp=spp, seed=seed)
    img = film_channels(sc.sensors()[0].film())["rgb"]
    return {"rgb": img, "camera": cam, "seconds": time.perf_counter() - t0}
