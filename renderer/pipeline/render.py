"""Rendering a scene (resolved once: :mod:`renderer.pipeline.scene`) through a linear camera, with AOVs and output
files.

The path of one render reads top-down: :func:`render` resolves its ``scene`` argument
(:func:`~renderer.pipeline.scene.resolve_scene`) and its settings (:class:`RenderSettings`, validated once), and
:func:`render_scene` asks the scene object for its sample count and sampler, plans the sample passes, loads the
scene with the camera (:meth:`~renderer.pipeline.scene.SceneSource.load`) and renders. The other functions of this
module that take a scene name are the earlier API, each a thin wrapper of the scene object.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
import scenes
from cameras import LinearCamera

from ..errors import RendererError
from ..plugins.defaults import DEFAULT_FILTER, DEFAULT_SAMPLER, SAMPLERS
from ..plugins.variants import choose_variant, set_variant
from .imageio import write_exr, write_png
from .progress import Progress, Ticker
from .scene import (
    AOV_TYPES,
    DEFAULT_SPP,
    SceneSource,
    camera_file,
    check_aovs,
    fit_size,
    is_camera_kind,
    resolve_scene,
    standard_scene,
)

__all__ = ["AOV_TYPES", "RenderResult", "RenderSettings", "fit_size", "scene_dict", "load_scene", "load_scene_settings",
           "render", "render_scene", "save_result", "default_camera", "scene_viewpoint", "resolve_camera", "Ticker",
           "resolve_scene", "SceneSource", "DEFAULT_FILTER",
           "DEFAULT_SAMPLER", "SAMPLERS", "PASS_SAMPLES", "PASSES", "DEFAULT_SPP", "sample_passes", "scene_sampler"]

#: A long render runs in sample passes of at least this many samples (pixels x spp) each, so that its progress
#: has something to count: about a second of LLVM rendering of a standard scene on 2 cores, against a few
#: tens of milliseconds of overhead per pass (``benchmarks/bench_passes.py``).
PASS_SAMPLES = 2**22
#: The most sample passes a render is split into by default.
PASSES = 16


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


@dataclass(frozen=True)
class RenderSettings:
    """What a render is asked for, validated in one place (every argument of :func:`render` but the scene, the
    camera and ``progress``); :meth:`header` writes what was rendered from it.

    ``spp`` None: the scene's own sample count, or :data:`DEFAULT_SPP`
    (:meth:`~renderer.pipeline.scene.SceneSource.sample_count`). ``integrator`` (an integrator dict), ``rfilter``
    (a filter dict) and ``sampler`` (a sampler type) replace the scene's; ``passes`` None: :func:`sample_passes`'
    choice.
    """

    spp: int | None = None
    seed: int = 0
    variant: str | None = None
    aovs: tuple[str, ...] = ()
    integrator: dict[str, Any] | None = None
    crop: tuple[int, int, int, int] | None = None
    rfilter: dict[str, Any] | None = None
    sampler: str | None = None
    passes: int | None = None

    def __post_init__(self) -> None:
        spp, passes = self.spp, self.passes
        if spp is not None and (not isinstance(spp, (int, np.integer)) or spp <= 0):
            raise RendererError(f"`spp`: expected a positive number of samples per pixel, got {spp!r}")
        object.__setattr__(self, "aovs", check_aovs(tuple(self.aovs)))
        if passes is not None and (not isinstance(passes, (int, np.integer)) or isinstance(passes, bool)
                                   or passes < 1):
            raise RendererError(f"`passes`: expected a positive number of sample passes, got {passes!r}")

    def header(self, scene: SceneSource, spp: int, variant: str, used: dict[str, Any]) -> dict[str, Any]:
        """The ``settings`` of a render of ``scene`` at ``spp`` in ``variant`` (``used``: what the scene's load
        used, :meth:`~renderer.pipeline.scene.SceneSource.load`), as the EXR header records them."""
        settings = {"scene": scene.name, "spp": spp, "seed": self.seed, "variant": variant, "aovs": list(self.aovs),
                    "crop": list(self.crop) if self.crop else None, "lincam": cameras.__version__}
        settings.update({k: val for k, val in used.items() if k != "spp"})
        return settings

    def tiled_header(self, scene: SceneSource, variant: str, *, tile: int, rfilter: str, sampler: str,
                     integrator: dict[str, Any] | None = None, size: tuple[int, int] | None = None
                     ) -> dict[str, Any]:
        """The ``settings`` of a tiled render (:func:`~renderer.pipeline.tiles.render_tiled`) of ``scene`` in
        ``variant`` with tiles of ``tile`` pixels, the filter type ``rfilter`` and the sampler type ``sampler``
        (its per-pixel seeding recorded as ``"implementation": "lincam_pixel"``), as the tiled EXR records them:
        ``integrator`` the one the tiles' load used (:meth:`~renderer.pipeline.scene.SceneSource.load`; default:
        this request's, else ``{"type": "scene's"}``), ``size`` the whole image's ``(width, height)``."""
        spp = int(self.spp if self.spp is not None else DEFAULT_SPP)
        film: dict[str, Any] = {"type": "hdrfilm"}
        if size is not None:
            film.update(width=int(size[0]), height=int(size[1]), pixel_format="rgb" if not self.aovs else "rgba",
                        component_format="float32")
        film["rfilter"] = {"type": rfilter}
        settings = {"scene": scene.name, "spp": spp, "seed": int(self.seed), "variant": variant, "tile": int(tile),
                    "integrator": integrator or self.integrator or {"type": "scene's"},
                    "film": film,
                    "sampler": {"type": sampler, "sample_count": spp, "implementation": "lincam_pixel"},
                    "sensor_index": int(scene.sensor_index), "aovs": list(self.aovs), "lincam": cameras.__version__}
        if scene.params:
            settings["params"] = {k: str(x) for k, x in scene.params.items()}
        return settings


def default_camera(scene: str, kind: str, width: int | None = 256, height: int | None = 192, *,
                   sensor_index: int = 0, params: dict[str, Any] | None = None, **kw: Any) -> LinearCamera:
    """A camera of ``kind`` at the scene's default viewpoint
    (:meth:`~renderer.pipeline.scene.SceneSource.default_camera`).

    A standard scene: :func:`cameras.look_at` from its viewpoint (``width`` x ``height``). A Mitsuba XML
    file: matched to the scene's sensor ``sensor_index`` (:func:`renderer.pipeline.xmlscene.camera_from_sensor`;
    ``width``/``height`` of None keep the sensor's film size, another size or aspect is
    :meth:`~cameras.LinearCamera.reframed`); one of them alone keeps the aspect ratio (of the film, or of
    256x192: :func:`fit_size`).
    """
    return resolve_scene(scene, sensor_index=sensor_index, params=params).default_camera(
        kind, width, height, base=(256, 192), **kw)


def scene_viewpoint(scene: str, sensor_index: int = 0) -> scenes.Scene:
    """The standard scene ``scene``, or a Mitsuba XML file's sensor view as a :class:`scenes.Scene` (eye,
    target at the median depth, up, horizontal fov, view extent) for placing cameras around it
    (:meth:`~renderer.pipeline.scene.SceneSource.viewpoint`)."""
    return resolve_scene(scene, sensor_index=sensor_index).viewpoint()


def resolve_camera(spec: str, scene: str, width: int | None = None, height: int | None = None,
                   sensor_index: int = 0, params: dict[str, Any] | None = None) -> LinearCamera:
    """A camera from a camera file, or from a kind name: placed at a standard scene's default viewpoint
    (320x240 unless ``width``/``height`` are given) or matched to an XML scene's sensor ``sensor_index``
    (its film size unless given). One of ``width``/``height`` alone keeps the aspect ratio (of 320x240, the
    sensor's film or the file's camera, :func:`fit_size`); a file camera given another size is
    :meth:`~cameras.LinearCamera.reframed`: its width's extent and centre kept, never squashed
    (:meth:`~renderer.pipeline.scene.SceneSource.camera`)."""
    if is_camera_kind(spec):
        return resolve_scene(scene, sensor_index=sensor_index, params=params).camera(spec, width, height)
    return camera_file(spec, width, height)  # no scene needed


def scene_dict(scene: str, camera: LinearCamera, *, spp: int = 16, seed: int = 0, aovs: tuple[str, ...] = (),
               integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
               rfilter: dict | None = None, sampler: str = DEFAULT_SAMPLER,
               sampler_dict: dict | None = None) -> dict[str, Any]:
    """The ``mi.load_dict`` dict of a standard scene with the ``linear`` sensor of ``camera``
    (``rfilter`` default: :data:`DEFAULT_FILTER`; :meth:`~renderer.pipeline.scene.StandardScene.scene_dict`)."""
    return standard_scene(scene).scene_dict(camera, spp=spp, seed=seed, aovs=aovs, integrator=integrator, crop=crop,
                                            rfilter=rfilter, sampler=sampler, sampler_dict=sampler_dict)


def load_scene(scene: str | SceneSource, camera: LinearCamera, *, spp: int | None = None, seed: int = 0,
               aovs: tuple[str, ...] = (), integrator: dict[str, Any] | None = None,
               crop: tuple[int, int, int, int] | None = None, rfilter: dict | None = None,
               sampler: str | None = None, sampler_dict: dict | None = None, sensor_index: int = 0,
               params: dict[str, Any] | None = None) -> Any:
    """Load a standard scene by name, or a Mitsuba XML file whose sensors are replaced by ``camera``'s.

    See :func:`load_scene_settings` (which also returns what was used).
    """
    return load_scene_settings(scene, camera, spp=spp, seed=seed, aovs=aovs, integrator=integrator, crop=crop,
                               rfilter=rfilter, sampler=sampler, sampler_dict=sampler_dict,
                               sensor_index=sensor_index, params=params)[0]


def load_scene_settings(scene: str | SceneSource, camera: LinearCamera, *, spp: int | None = None, seed: int = 0,
                        aovs: tuple[str, ...] = (), integrator: dict[str, Any] | None = None,
                        crop: tuple[int, int, int, int] | None = None, rfilter: dict | None = None,
                        sampler: str | None = None, sampler_dict: dict | None = None, sensor_index: int = 0,
                        params: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
    """Load a scene with ``camera``'s ``linear`` sensor; returns ``(mi.Scene, settings)``
    (:meth:`~renderer.pipeline.scene.SceneSource.load`).

    A standard scene: its dict with lincam's film (:data:`DEFAULT_FILTER`, box, unless ``rfilter``), an
    :data:`DEFAULT_SAMPLER` (independent) sampler (unless ``sampler``) of ``spp`` (default 16) samples and
    the scene's integrator (unless ``integrator``).

    A Mitsuba XML file (:func:`renderer.pipeline.xmlscene.load_xml`): the scene's own integrator, film type and pixel
    format, reconstruction filter and sampler of its sensor ``sensor_index``; the camera gives the film size;
    ``spp`` (default: the scene's sample count), ``integrator``, ``rfilter``, ``sampler`` override.
    ``params`` are ``$name`` substitutions. ``settings`` records the integrator, film, filter and sampler used.
    """
    check_aovs(aovs)
    return resolve_scene(scene, sensor_index=sensor_index, params=params).load(
        camera, spp=spp, seed=seed, aovs=tuple(aovs), integrator=integrator, crop=crop, rfilter=rfilter,
        sampler=sampler, sampler_dict=sampler_dict)


def film_channels(film: Any) -> dict[str, np.ndarray]:
    """Split a developed film into named planes: ``rgb`` (H, W, 3) and each AOV (by name, not order)."""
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


def sample_passes(spp: int, pixels: int, passes: int | None = None) -> list[int]:
    """Samples per pixel of each pass of a render: ``passes`` of them (default: one pass per
    :data:`PASS_SAMPLES` samples, at most :data:`PASSES`), all the same size but a smaller last one.

    >>> sample_passes(256, 192 * 144), sample_passes(256, 1024 * 768)[:3], sample_passes(10, 1, passes=4)
    ([256], [16, 16, 16], [3, 3, 3, 1])
    """
    if passes is None:
        passes = max(1, min(PASSES, int(spp) * int(pixels) // PASS_SAMPLES))
    if not isinstance(passes, (int, np.integer)) or isinstance(passes, bool) or passes < 1:
        raise RendererError(f"`passes`: expected a positive number of sample passes, got {passes!r}")
    m = -(-int(spp) // min(int(passes), int(spp)))  # ceil: at most `passes` passes
    return [m] * (spp // m) + ([spp % m] if spp % m else [])


def scene_sampler(settings: dict[str, Any] | None, sampler: str | None = None) -> tuple[str, int | None]:
    """The sampler a render uses and the base seed it adds ``mi.render``'s seed to.

    The type is ``sampler``, else the XML scene's (``settings`` from :func:`scene_settings`; None for a standard
    scene), else :data:`DEFAULT_SAMPLER`. The seed is the XML sampler's own ``seed`` property (0 when it has
    none); None for a standard scene, whose sampler's ``seed`` property is the render seed.
    """
    if settings is None:
        return sampler or DEFAULT_SAMPLER, None
    st = settings.get("sampler") or {}
    return sampler or st.get("type", DEFAULT_SAMPLER), int(st.get("seed", 0))


def _render_passes(sc: Any, plan: list[int], seed: int, bar: Progress) -> None:
    """Render ``sc`` pass by pass (its sampler a ``lincam_pixel`` of ``spp_total = sum(plan)``) and leave the
    film holding the sum of the passes' raw (unnormalized) blocks, as one render of every sample would."""
    sensor = sc.sensors()[0]
    film, sampler, integrator = sensor.film(), sensor.sampler(), sc.integrator()
    total, offset = None, 0
    for m in plan:
        sampler.set_sample_offset(offset)
        integrator.render(sc, sensor, seed=seed, spp=m, develop=False)  # the film's sums, not an image
        raw = np.array(film.bitmap(raw=True), dtype=np.float64)  # weighted sums and the weight channel
        total = raw if total is None else total + raw
        offset += m
        bar.update(m)
    block = mi.ImageBlock(mi.TensorXf(total.astype(np.float32)), offset=film.crop_offset(), rfilter=film.rfilter(),
                          border=False)
    film.clear()
    film.put_block(block)  # the film develops the sums as it would one pass's: weighted mean per pixel


def render(scene: str | SceneSource, camera: LinearCamera, *, spp: int | None = None, seed: int = 0,
           variant: str | None = None, aovs: tuple[str, ...] = (), integrator: dict[str, Any] | None = None,
           crop: tuple[int, int, int, int] | None = None, progress: bool | None = None,
           rfilter: dict[str, Any] | None = None, sampler: str | None = None, sensor_index: int = 0,
           params: dict[str, Any] | None = None, passes: int | None = None) -> RenderResult:
    """Render ``scene`` through ``camera`` (world coordinates) and return the named planes.

    Every argument applies to standard scenes and XML files alike (see :func:`load_scene_settings` for
    what an XML scene keeps of its own); ``result.settings`` records what was rendered.

    A long render runs in sample passes (:func:`sample_passes`), so that its progress shows percent and ETA:
    with the independent sampler in a JIT RGB variant, pass ``k`` draws with the pixel-seeded ``lincam_pixel``
    sampler exactly the samples ``o_k .. o_k + n_k - 1`` of every pixel that the one-pass render draws, and the
    passes' raw film blocks (weighted sums and weights) are added before the film develops them. The image is
    therefore the one-pass image of the same seed, whatever the number of passes, to float rounding (any
    filter). Other samplers and variants render in one pass.

    Parameters
    ----------
    scene : str or SceneSource
        A standard scene name (``scenes.names()``), a Mitsuba XML file, or a scene resolved already
        (:func:`renderer.pipeline.scene.resolve_scene`, :class:`~renderer.pipeline.scene.DictScene`).
    camera : LinearCamera
    spp : int, optional
        Samples per pixel (default: 16 for a standard scene, the scene's sample count for an XML file).
    seed : int
    variant : str, optional
        Mitsuba variant (default: :func:`renderer.choose_variant`).
    aovs : tuple of str
        Any of :data:`AOV_TYPES` (depth is the distance along the ray from the retina).
    integrator : dict, optional
        A ``mi.load_dict`` integrator dict replacing the scene's.
    crop : (x, y, w, h), optional
        Film crop window in pixels.
    rfilter : dict, optional
        Reconstruction filter dict (e.g. ``{"type": "gaussian"}``) replacing the XML scene's (or
        :data:`DEFAULT_FILTER`).
    sampler : str, optional
        Sampler plugin name replacing the XML scene's (or :data:`DEFAULT_SAMPLER`).
    sensor_index : int
        XML scenes: which of the scene's sensors gives the film, filter and sampler.
    params : dict, optional
        XML scenes: ``$name`` substitutions (as ``mi.load_file(path, **params)``).
    passes : int, optional
        Number of sample passes (default: :func:`sample_passes`' choice). More than one needs the independent
        sampler and a JIT RGB variant.
    progress : bool, optional
        False: nothing; None: a bar on a terminal only; True: also one-line records of the passes in logs.
    """
    settings = RenderSettings(spp=spp, seed=seed, variant=variant, aovs=tuple(aovs), integrator=integrator,
                              crop=crop, rfilter=rfilter, sampler=sampler, passes=passes)
    return render_scene(resolve_scene(scene, sensor_index=sensor_index, params=params), camera, settings,
                        progress=progress)


def render_scene(scene: SceneSource, camera: LinearCamera, rs: RenderSettings, *,
                 progress: bool | None = None) -> RenderResult:
    """Render the resolved ``scene`` through ``camera`` with the settings ``rs`` (:func:`render` does both
    steps); ``result.settings`` is :meth:`RenderSettings.header`."""
    v = choose_variant(rs.variant) if rs.variant is not None or mi.variant() is None else mi.variant()
    n = scene.sample_count(rs.spp)  # a scene file's: parsed at most once
    crop, seed = rs.crop, rs.seed
    pixels = (crop[2] * crop[3]) if crop else camera.width * camera.height
    plan = sample_passes(int(n), pixels, rs.passes)
    smp, base = "", None
    if len(plan) > 1:
        smp, base = scene.sampler(rs.sampler)
        base = seed if base is None else base
    if len(plan) > 1 and (smp != "independent" or not (v.startswith(("llvm", "cuda")) and v.endswith("_rgb"))):
        if rs.passes is not None:
            raise RendererError(f"`passes`: {rs.passes} sample passes need the independent sampler and a JIT RGB "
                                f"variant (llvm_ad_rgb, cuda_ad_rgb, ...); this render has the {smp} sampler in "
                                f"{v}: render in one pass (passes=1)")
        plan = [int(n)]
    if v != mi.variant():  # activated only once the request is known to be renderable
        set_variant(v)
    pixel_sampler = None
    if len(plan) > 1:
        x, y, w = crop[:3] if crop else (0, 0, camera.width)
        pixel_sampler = {"type": "lincam_pixel", "sample_count": plan[0], "seed": int(base), "film_width": camera.width,
                         "crop_x": int(x), "crop_y": int(y), "crop_w": int(w), "spp_total": int(n)}
    sc, used = scene.load(camera, spp=rs.spp, seed=seed, aovs=rs.aovs, integrator=rs.integrator, crop=crop,
                          rfilter=rs.rfilter, sampler=rs.sampler, sampler_dict=pixel_sampler)
    asked = int(n)
    if len(plan) == 1:  # stratified samplers round up to a square, ldsampler to a power of two: record what is drawn
        n = int(sc.sensors()[0].sampler().sample_count())
        if n != asked:
            used = dict(used, sampler=dict(used.get("sampler", {}), sample_count=n))
    label = f"render {scene.label} {camera.type} {camera.width}x{camera.height} {n} spp"
    try:
        if len(plan) == 1:
            with Ticker(label, progress) as tk:
                mi.render(sc, spp=n, seed=seed)
                chans = film_channels(sc.sensors()[0].film())
            seconds = tk.seconds
        else:
            with Progress(n, "samples", enabled=progress is not False, records=bool(progress)) as bar:
                _render_passes(sc, plan, seed, bar)
                chans = film_channels(sc.sensors()[0].film())
            seconds = bar.elapsed
    except RuntimeError as e:
        raise RendererError(f"rendering {scene.name!r} failed: {str(e).strip().splitlines()[-1][:400]}") from None
    settings = rs.header(scene, n, v, used)
    if n != asked:
        settings["spp_requested"] = asked
    if len(plan) > 1:  # recorded as what it equals: the one-pass independent sampler of this seed
        settings["sampler"] = {"type": "independent", "sample_count": int(n), "seed": int(base),
                               "implementation": "lincam_pixel"}
        settings["passes"] = len(plan)
    if scene.params:
        settings["params"] = {k: str(x) for k, x in scene.params.items()}
    return RenderResult(chans, camera, settings, seconds)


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
