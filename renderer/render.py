"""Rendering a scene (standard name or Mitsuba XML file) through a linear camera, with AOVs and output files."""

from __future__ import annotations

import json
import os
import sys
import threading
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import cameras
import scenes
from cameras import LinearCamera

from .errors import RendererError, UnknownSceneError
from .imageio import write_exr, write_png
from .sensors import format_map, sensor_dict

__all__ = ["AOV_TYPES", "RenderResult", "scene_dict", "load_scene", "render", "save_result", "default_camera",
           "resolve_camera", "Ticker"]

#: AOV names accepted by ``--aov`` and the Mitsuba ``aov`` integrator type they map to.
AOV_TYPES = {"depth": "depth", "position": "position", "normal": "sh_normal", "geo_normal": "geo_normal",
             "uv": "uv", "albedo": "albedo", "prim_index": "prim_index", "shape_index": "shape_index"}


@dataclass
class RenderResult:
    """Named image planes of a render (``rgb`` (H, W, 3) and any AOVs) and the settings that made them."""

    channels: dict[str, np.ndarray]
    camera: LinearCamera
    settings: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def rgb(self) -> np.ndarray:
        return self.channels["rgb"]


def default_camera(scene: str, kind: str, width: int = 256, height: int = 192, **kw: Any) -> LinearCamera:
    """A camera of ``kind`` at the standard scene's default viewpoint (see :func:`cameras.look_at`)."""
    sc = scenes.get(scene)
    args = dict(sc.view)
    args.update(kw)
    return cameras.look_at(kind, sc.eye, sc.target, sc.up, fov=sc.fov, width=width, height=height, **args)


def resolve_camera(spec: str, scene: str, width: int | None = None, height: int | None = None) -> LinearCamera:
    """A camera from a camera file, or from a kind name placed at the standard scene's default viewpoint
    (320x240 unless ``width``/``height`` are given); a file camera is resampled when a size is given."""
    if spec in cameras.VIEW_KINDS and not Path(spec).exists():
        if not scenes.is_standard(scene):
            raise RendererError(f"camera {spec!r}: a kind name needs a standard scene ({', '.join(scenes.SCENES)}); "
                                "give a camera file for other scenes (see `lincam camera`)")
        return default_camera(scene, spec, width or 320, height or 240)
    cam = cameras.load_camera(spec)
    if width or height:
        cam = cam.with_size(width or cam.width, height or cam.height)
    return cam


def _integrator(base: dict[str, Any] | None, aovs: tuple[str, ...]) -> dict[str, Any] | None:
    if not aovs:
        return base
    bad = [a for a in aovs if a not in AOV_TYPES]
    if bad:
        raise RendererError(f"`aov`: unknown AOV {bad[0]!r}; valid: {', '.join(AOV_TYPES)}")
    d: dict[str, Any] = {"type": "aov", "aovs": ",".join(f"{a}:{AOV_TYPES[a]}" for a in aovs)}
    if base is not None:
        d["integrator"] = base
    return d


def scene_dict(scene: str, camera: LinearCamera, *, spp: int = 16, seed: int = 0, aovs: tuple[str, ...] = (),
               integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
               rfilter: dict | None = None, sampler: str = "independent",
               sampler_dict: dict | None = None) -> dict[str, Any]:
    """The ``mi.load_dict`` dict of a standard scene with the ``linear`` sensor of ``camera``."""
    try:
        sc = scenes.get(scene)
    except KeyError as e:
        raise UnknownSceneError(str(e.args[0])) from None
    d = sc.build()
    base = integrator if integrator is not None else d.pop("integrator", None)
    d.pop("integrator", None)
    integ = _integrator(base, aovs)
    if integ is not None:
        d["integrator"] = integ
    d["sensor"] = sensor_dict(camera, spp=spp, seed=seed, crop=crop, rfilter=rfilter, sampler=sampler,
                              pixel_format="rgb" if not aovs else "rgba")
    if sampler_dict is not None:
        d["sensor"]["sampler"] = sampler_dict
    return d


def _sensor_xml(camera: LinearCamera, spp: int, seed: int, crop: tuple | None) -> ET.Element:
    s = ET.Element("sensor", type="linear")
    ET.SubElement(s, "string", name="map", value=format_map(camera.map))
    for name, v in (("retina_origin", camera.retina_origin), ("retina_ex", camera.ex), ("retina_ey", camera.ey)):
        ET.SubElement(s, "point" if name == "retina_origin" else "vector", name=name,
                      x=repr(float(v[0])), y=repr(float(v[1])), z=repr(float(v[2])))
    f = ET.SubElement(s, "film", type="hdrfilm")
    ET.SubElement(f, "integer", name="width", value=str(camera.width))
    ET.SubElement(f, "integer", name="height", value=str(camera.height))
    ET.SubElement(f, "string", name="component_format", value="float32")
    if crop is not None:
        for n, v in zip(("crop_offset_x", "crop_offset_y", "crop_width", "crop_height"), crop):
            ET.SubElement(f, "integer", name=n, value=str(int(v)))
    smp = ET.SubElement(s, "sampler", type="independent")
    ET.SubElement(smp, "integer", name="sample_count", value=str(int(spp)))
    ET.SubElement(smp, "integer", name="seed", value=str(int(seed)))
    return s


def load_scene(scene: str, camera: LinearCamera, *, spp: int = 16, seed: int = 0, aovs: tuple[str, ...] = (),
               integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
               rfilter: dict | None = None, sampler: str = "independent", sampler_dict: dict | None = None) -> Any:
    """Load a standard scene by name, or a Mitsuba XML file whose sensors are replaced by ``camera``'s."""
    import mitsuba as mi

    if scenes.is_standard(scene):
        return mi.load_dict(scene_dict(scene, camera, spp=spp, seed=seed, aovs=aovs, integrator=integrator,
                                       crop=crop, rfilter=rfilter, sampler=sampler, sampler_dict=sampler_dict))
    p = Path(scene)
    if not p.is_file():
        raise UnknownSceneError(f"unknown scene {scene!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                                "and not a Mitsuba XML file")
    try:
        tree = ET.parse(p)
    except ET.ParseError as e:
        raise UnknownSceneError(f"scene file {scene!r} is not valid XML: {e}") from None
    root = tree.getroot()
    for s in root.findall("sensor"):
        root.remove(s)
    if root.find("integrator") is None:
        ET.SubElement(root, "integrator", type="path")
    if aovs:
        old = root.find("integrator")
        if old is not None:
            root.remove(old)
        integ = ET.SubElement(root, "integrator", type="aov")
        ET.SubElement(integ, "string", name="aovs", value=",".join(f"{a}:{AOV_TYPES[a]}" for a in aovs))
        if old is not None:
            integ.append(old)
    root.append(_sensor_xml(camera, spp, seed, crop))
    mi.Thread.thread().file_resolver().prepend(str(p.parent.resolve()))
    try:
        return mi.load_string(ET.tostring(root, encoding="unicode"))
    except RuntimeError as e:
        raise RendererError(f"Mitsuba could not load {scene!r}: {str(e).splitlines()[-1][:400]}") from None


def film_channels(film: Any) -> dict[str, np.ndarray]:
    """Split a developed film into named planes: ``rgb`` (H, W, 3) and each AOV (by name, not order)."""
    import mitsuba as mi

    bmp = film.bitmap()
    out: dict[str, np.ndarray] = {}
    for name, layer in bmp.split():
        arr = np.array(mi.Bitmap(layer), copy=True)
        if arr.ndim == 2:
            arr = arr[:, :, None]
        key = {"<root>": "rgb"}.get(name, name)
        out[key] = arr
    if "integrator" in out and out["integrator"].shape[2] == 4:
        out.pop("integrator")  # the aov integrator's copy of the nested integrator's RGBA
    if "rgb" in out and out["rgb"].shape[2] == 4:
        out["alpha"] = out["rgb"][:, :, 3:]
        out["rgb"] = out["rgb"][:, :, :3]
    for k in list(out):
        if out[k].shape[2] == 1:
            out[k] = out[k][:, :, 0]
    return out


class Ticker:
    """A one-line progress display on stderr (elapsed seconds while a render runs) when stderr is a TTY."""

    def __init__(self, label: str, enabled: bool | None = None) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._stop = threading.Event()

    def __enter__(self) -> Ticker:
        self.t0 = time.perf_counter()
        if self.enabled:
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            sys.stderr.write(f"\r{self.label} ... {time.perf_counter() - self.t0:5.1f} s")
            sys.stderr.flush()

    def __exit__(self, *exc: Any) -> None:
        self.seconds = time.perf_counter() - self.t0
        self._stop.set()
        if self.enabled:
            self._thread.join()
            sys.stderr.write(f"\r{self.label} ... {self.seconds:5.1f} s\n")
            sys.stderr.flush()


def render(scene: str, camera: LinearCamera, *, spp: int = 16, seed: int = 0, variant: str | None = None,
           aovs: tuple[str, ...] = (), integrator: dict[str, Any] | None = None,
           crop: tuple[int, int, int, int] | None = None, progress: bool | None = None) -> RenderResult:
    """Render ``scene`` through ``camera`` (world coordinates) and return the named planes.

    Parameters
    ----------
    scene : str
        A standard scene name (``scenes.names()``) or a Mitsuba XML file.
    camera : LinearCamera
    spp, seed : int
    variant : str, optional
        Mitsuba variant (default: :func:`renderer.choose_variant`).
    aovs : tuple of str
        Any of :data:`AOV_TYPES` (depth is the distance along the ray from the retina).
    crop : (x, y, w, h), optional
        Film crop window in pixels.
    """
    import mitsuba as mi

    from .variants import set_variant

    if spp <= 0:
        raise RendererError(f"`spp`: expected a positive number of samples per pixel, got {spp}")
    v = set_variant(variant) if variant is not None or mi.variant() is None else mi.variant()
    sc = load_scene(scene, camera, spp=spp, seed=seed, aovs=tuple(aovs), integrator=integrator, crop=crop)
    label = f"render {Path(scene).name} {camera.type} {camera.width}x{camera.height} {spp} spp"
    with Ticker(label, progress) as tk:
        try:
            mi.render(sc, spp=spp, seed=seed)
        except RuntimeError as e:
            raise RendererError(f"rendering {scene!r} failed: {str(e).strip().splitlines()[-1][:400]}") from None
        chans = film_channels(sc.sensors()[0].film())
    settings = {"scene": scene, "spp": spp, "seed": seed, "variant": v, "aovs": list(aovs),
                "crop": list(crop) if crop else None, "lincam": cameras.__version__}
    return RenderResult(chans, camera, settings, tk.seconds)


def save_result(result: RenderResult, out: str | os.PathLike) -> list[Path]:
    """Write ``out`` (.exr: all planes, camera and settings in the header; .png: sRGB) and, for an .exr,
    a .png preview beside it. Returns the paths written (each atomically)."""
    out = Path(out)
    written = []
    if out.suffix.lower() == ".exr":
        meta = {"camera": json.dumps(result.camera.to_dict()), "settings": json.dumps(result.settings)}
        write_exr(out, result.channels, meta)
        written.append(out)
        png = out.with_suffix(".png")
        write_png(png, result.rgb)
        written.append(png)
    elif out.suffix.lower() == ".png":
        write_png(out, result.rgb)
        written.append(out)
    else:
        raise RendererError(f"`out`: expected a file name ending in .exr or .png, got {str(out)!r}")
    return written
