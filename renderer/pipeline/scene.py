"""One scene, resolved once at the edge: a standard scene, a Mitsuba XML file or a ``mi.load_dict`` dict.

:func:`resolve_scene` turns what a user gave (a command's ``SCENE`` argument, a batch job's ``scene``, a fixture's
or a library call's argument) into a :class:`SceneSource`, and everything downstream asks that object, never what
kind of scene it is: its default viewpoint and eye region (:meth:`~SceneSource.viewpoint`), its length unit
(:attr:`~SceneSource.unit`, :meth:`~SceneSource.look_at`), its default camera of any kind
(:meth:`~SceneSource.default_camera`, :meth:`~SceneSource.camera`), what it brings of its own (film filter,
sampler, sample count: :meth:`~SceneSource.settings`) and loading it with a camera
(:meth:`~SceneSource.load`) or with any sensor dict (:meth:`~SceneSource.load_sensor`).

Implementations:

* :class:`StandardScene`: a :class:`scenes.Scene` (the named scenes, ``random:SEED``: :class:`RandomScene`),
  built as a dict with lincam's film (box filter), independent sampler and the scene's integrator;
* :class:`DictScene`: a ``mi.load_dict`` scene dict given from Python, with a viewpoint;
* :class:`XmlScene`: a Mitsuba XML file as Mitsuba reads it (:mod:`renderer.pipeline.xmlscene`): its own
  film, filter, sampler and integrator around lincam's sensor, cameras matched to its sensor ``sensor_index``.

This module is the only place that asks what kind a scene is (``tests/test_architecture.py`` keeps it so).
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property, partial
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
import scenes
from cameras import LinearCamera

from ..errors import RendererError, UnknownSceneError
from ..plugins import sensor_dict
from ..plugins.defaults import DEFAULT_FILTER, DEFAULT_SAMPLER
from .xmlscene import (
    SensorView,
    _path,
    camera_from_sensor,
    camera_note,
    is_xml_scene,
    load_xml,
    look_at_units,
    scene_settings,
    scene_view,
)

__all__ = ["SceneSource", "SceneSettings", "StandardScene", "RandomScene", "DictScene", "XmlScene",
           "resolve_scene", "standard_scene", "camera_file", "is_camera_kind", "fit_size", "check_aovs", "AOV_TYPES",
           "DEFAULT_SPP", "CAMERA_SIZE", "LINCAM_SETTINGS"]

#: Samples per pixel of a render of a scene without a sample count of its own, when none are asked for.
DEFAULT_SPP = 16

#: AOV names accepted by ``--aov`` and the Mitsuba ``aov`` integrator type they map to.
AOV_TYPES = {"depth": "depth", "position": "position", "normal": "sh_normal", "geo_normal": "geo_normal",
             "uv": "uv", "albedo": "albedo", "prim_index": "prim_index", "shape_index": "shape_index"}

#: Image size of a camera kind placed at a scene's viewpoint when none is given (``lincam render``, ``camera``).
CAMERA_SIZE = (320, 240)


def fit_size(width: int | None, height: int | None, base_width: int, base_height: int) -> tuple[int, int]:
    """``(width, height)`` with a missing one derived from the other at the aspect ratio of
    ``base_width x base_height`` (rounded, at least 1); neither given: the base size."""
    if width and height:
        return int(width), int(height)
    if width:
        return int(width), max(1, round(int(width) * base_height / base_width))
    if height:
        return max(1, round(int(height) * base_width / base_height)), int(height)
    return int(base_width), int(base_height)


def check_aovs(aovs: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """``aovs`` as a tuple, refused in one line when one is not in :data:`AOV_TYPES`."""
    bad = [a for a in aovs if a not in AOV_TYPES]
    if bad:
        raise RendererError(f"`aov`: unknown AOV {bad[0]!r}; valid: {', '.join(AOV_TYPES)}")
    twice = sorted({a for a in aovs if list(aovs).count(a) > 1})
    if twice:
        raise RendererError(f"`aov`: {', '.join(map(repr, twice))} given twice (each AOV is one set of channels); "
                            f"got {', '.join(aovs)}")
    return tuple(aovs)


def _aov_integrator(base: dict[str, Any] | None, aovs: tuple[str, ...]) -> dict[str, Any] | None:
    if not aovs:
        return base
    check_aovs(aovs)
    d: dict[str, Any] = {"type": "aov", "aovs": ",".join(f"{a}:{AOV_TYPES[a]}" for a in aovs)}
    if base is not None:
        d["integrator"] = base
    return d


def _check_wrap(aovs: tuple[str, ...], wrap_integrator: dict[str, Any] | None) -> tuple[str, ...]:
    if aovs and wrap_integrator is not None:
        raise RendererError(f"`wrap_integrator`: {wrap_integrator.get('type')!r} and AOVs both wrap the integrator; "
                            "give one of them")
    return aovs


def _plain(d: Any) -> Any:
    """A ``mi.load_dict`` dict as JSON-able values (transforms and other objects as text)."""
    if isinstance(d, dict):
        return {k: _plain(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_plain(v) for v in d]
    if isinstance(d, (bool, int, float, str)) or d is None:
        return d
    return str(d)


def camera_file(spec: str | os.PathLike, width: int | None = None, height: int | None = None) -> LinearCamera:
    """The camera of the camera file ``spec``; given another size it is :meth:`~cameras.LinearCamera.reframed`
    (its width's extent and centre kept, never squashed; one of ``width``/``height`` alone keeps its aspect)."""
    spec = str(spec)
    if not os.path.lexists(spec):
        if Path(spec).suffix or os.sep in spec:
            raise cameras.CameraFileError(f"camera file {spec!r}: no such file")
        raise cameras.CameraFileError(f"camera {spec!r}: not a camera kind ({', '.join(cameras.VIEW_KINDS)}) "
                                      "and no such camera file")
    cam = cameras.load_camera(spec)
    if width or height:
        cam = cam.reframed(*fit_size(width, height, cam.width, cam.height))
    return cam


def is_camera_kind(spec: str | os.PathLike) -> bool:
    """True when ``spec`` names a camera kind (and no file of that name exists): a camera placed by the scene."""
    return str(spec) in cameras.VIEW_KINDS and not Path(spec).exists()


@dataclass(frozen=True)
class SceneSettings:
    """What a scene brings of its own to a render, before any override (parsed, not loaded).

    ``rfilter``: its film's reconstruction filter type; ``sampler``: its sampler type and ``sampler_seed`` the
    base seed that ``mi.render``'s seed adds to (None: the render seed is the sampler's ``seed`` property, as
    lincam's own sensor sets it); ``spp``: its sample count (None: it has none, the caller's default applies);
    ``described``: the scene file's sensor, film, sampler and integrator as ``{"type": ..., properties}``
    (empty for a scene without a file).
    """

    rfilter: str
    sampler: str
    sampler_seed: int | None
    spp: int | None
    described: dict[str, Any]


#: What a scene without settings of its own renders with: lincam's film and sampler.
LINCAM_SETTINGS = SceneSettings(rfilter=DEFAULT_FILTER, sampler=DEFAULT_SAMPLER, sampler_seed=None, spp=None,
                                described={})


class SceneSource(ABC):
    """A scene resolved once (:func:`resolve_scene`): one interface for every source of scenes.

    Attributes
    ----------
    name : str
        The scene as given (a standard name, the XML file's path as written); recorded as ``settings["scene"]``.
    sensor_index : int
        Which of a scene file's sensors gives the view, film, filter and sampler (0 for scenes without sensors).
    params : dict or None
        ``$name`` substitutions of a scene file (None otherwise).
    """

    name: str
    sensor_index: int = 0
    params: dict[str, Any] | None = None

    @property
    def label(self) -> str:
        """A short name for progress lines (the file name of a path)."""
        return Path(self.name).name

    @property
    def file(self) -> Path | None:
        """The scene's file as given (relative paths unresolved), or None for a scene built in code."""
        return None

    def absolute(self) -> SceneSource:
        """The scene with its file's path made absolute (for records read from another folder); a scene built in
        code: itself."""
        return self

    @property
    def slug(self) -> str:
        """A file-name stem for the scene's outputs (a standard scene's name; a file's stem)."""
        return self.name

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"

    def check(self) -> None:
        """Refuse, in one line (:class:`~renderer.errors.UnknownSceneError`), a scene that does not exist (a scene
        file that is missing or not a regular file); nothing is parsed. A scene built in code always exists."""
        return None

    # --- where to look from ----------------------------------------------------------------------------
    @abstractmethod
    def viewpoint(self) -> scenes.Scene:
        """The scene's default viewpoint as a :class:`scenes.Scene` (eye, target, up, horizontal fov, the
        ``view`` keywords of :func:`cameras.look_at`, ``eye_region``: the box of eyes that see it well, or None),
        for the products that place cameras around it."""

    @property
    def sensor_view(self) -> SensorView | None:
        """The geometry of the scene's own sensor (eye, axes, fov, depth of what it sees), or None for a scene
        without a sensor of its own: the products then use their own defaults."""
        return None

    @property
    def unit(self) -> float:
        """The scene's length unit: 1 for the standard scenes (built in units of about a quarter of their viewing
        distance); another scene: a quarter of the median depth its sensor sees."""
        return 1.0

    def look_at(self, kind: str, eye: Any, target: Any, up: Any, *, fov: float, width: int, height: int,
                **kw: Any) -> LinearCamera:
        """:func:`cameras.look_at` in the scene's units: the distances look_at puts behind the retina (the
        pinhole's centre, the two-slit's slits) scale with the scene (:func:`renderer.pipeline.xmlscene.
        look_at_units` with a quarter of ``|target - eye|`` for a scene file; as they are for a standard scene)."""
        return cameras.look_at(kind, eye, target, up, fov=fov, width=width, height=height, **kw)

    @abstractmethod
    def default_camera(self, kind: str, width: int | None = None, height: int | None = None, *,
                       base: tuple[int, int] = CAMERA_SIZE, **kw: Any) -> LinearCamera:
        """A camera of ``kind`` at the scene's default view.

        A scene without a sensor: :func:`cameras.look_at` from its viewpoint, ``width x height`` (a missing one
        at the aspect of ``base``, :func:`fit_size`; ``kw`` override the viewpoint's ``view`` keywords). A scene
        file: matched to its sensor (:func:`renderer.pipeline.xmlscene.camera_from_sensor`), at the film's size
        unless given (another size or aspect is :meth:`~cameras.LinearCamera.reframed`, never squashed).
        """

    def camera(self, spec: str | os.PathLike, width: int | None = None, height: int | None = None) -> LinearCamera:
        """A camera from a camera kind (:meth:`default_camera`, 320x240 unless given) or a camera file
        (:func:`camera_file`)."""
        if is_camera_kind(spec):
            return self.default_camera(str(spec), width, height, base=CAMERA_SIZE)
        return camera_file(spec, width, height)

    def camera_note(self, kind: str) -> str | None:
        """One paragraph saying how :meth:`default_camera` of ``kind`` sits in the scene (its units), or None
        where the scene's viewpoint says it all."""
        return None

    # --- what it brings of its own --------------------------------------------------------------------
    def settings(self) -> SceneSettings:
        """The film filter, sampler and sample count the scene brings (:class:`SceneSettings`)."""
        return LINCAM_SETTINGS

    def default_spp(self, lincam_default: int) -> int | None:
        """Samples per pixel to ask for when the user asked none: ``lincam_default``, or None for a scene with a
        sample count of its own (a scene file's sampler: resolved when the scene is loaded)."""
        return lincam_default

    def sample_count(self, spp: int | None = None) -> int:
        """The samples per pixel a render uses: ``spp``, else the scene's own count, else :data:`DEFAULT_SPP`."""
        if spp is not None:
            return int(spp)
        own = self.settings().spp
        return DEFAULT_SPP if own is None else int(own)

    def sampler(self, override: str | None = None) -> tuple[str, int | None]:
        """The sampler type a render uses (``override``, else the scene's) and the base seed ``mi.render``'s
        seed adds to (:attr:`SceneSettings.sampler_seed`)."""
        st = self.settings()
        return override or st.sampler, st.sampler_seed

    # --- loading ---------------------------------------------------------------------------------------
    @abstractmethod
    def load(self, camera: LinearCamera, *, spp: int | None = None, seed: int = 0, aovs: tuple[str, ...] = (),
             integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
             rfilter: dict[str, Any] | None = None, sampler: str | None = None,
             sampler_dict: dict[str, Any] | None = None,
             wrap_integrator: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Load the scene with ``camera``'s ``linear`` sensor: ``(mi.Scene, settings)``, ``settings`` recording
        the integrator, film, filter and sampler used (and ``spp``).

        ``spp`` (default: :meth:`sample_count`), ``integrator`` (replacing the scene's), ``rfilter`` (a filter
        dict), ``sampler`` (a sampler type) and ``sampler_dict`` (a whole sampler) override what the scene has;
        ``aovs`` (:data:`AOV_TYPES`) and ``wrap_integrator`` (an integrator dict that nests another, e.g.
        ``{"type": "moment"}``) wrap the integrator used; ``crop`` is the film's crop window ``(x, y, w, h)``.
        """

    @abstractmethod
    def load_sensor(self, sensor: dict[str, Any], *, spp: int, seed: int = 0) -> Any:
        """Load the scene with ``sensor`` (any ``mi.load_dict`` sensor dict: a mosaic, ODS) as its only sensor; a
        scene file keeps its integrator and its sensor's film type, filter and sampler type."""


class StandardScene(SceneSource):
    """A scene built as a ``mi.load_dict`` dict (:class:`scenes.Scene`): lincam's film (box filter), its
    independent sampler of :data:`DEFAULT_SPP` samples and the scene's own integrator, unless overridden."""

    def __init__(self, scene: scenes.Scene) -> None:
        self.scene = scene
        self.name = scene.name

    def viewpoint(self) -> scenes.Scene:
        return self.scene

    def build(self) -> dict[str, Any]:
        """A fresh copy of the scene's dict (no sensor)."""
        return self.scene.build()

    def default_camera(self, kind: str, width: int | None = None, height: int | None = None, *,
                       base: tuple[int, int] = CAMERA_SIZE, **kw: Any) -> LinearCamera:
        sc = self.scene
        args = dict(sc.view)
        args.update(kw)
        width, height = fit_size(width, height, *base)
        return cameras.look_at(kind, sc.eye, sc.target, sc.up, fov=sc.fov, width=width, height=height, **args)

    def scene_dict(self, camera: LinearCamera, *, spp: int = DEFAULT_SPP, seed: int = 0, aovs: tuple[str, ...] = (),
                   integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
                   rfilter: dict | None = None, sampler: str = DEFAULT_SAMPLER,
                   sampler_dict: dict | None = None) -> dict[str, Any]:
        """The ``mi.load_dict`` dict of the scene with the ``linear`` sensor of ``camera`` (``rfilter`` default:
        :data:`DEFAULT_FILTER`)."""
        d = self.build()
        base = integrator if integrator is not None else d.pop("integrator", None)
        d.pop("integrator", None)
        integ = _aov_integrator(base, aovs)
        if integ is not None:
            d["integrator"] = integ
        rfilter = {"type": DEFAULT_FILTER} if rfilter is None else rfilter
        d["sensor"] = sensor_dict(camera, spp=spp, seed=seed, crop=crop, rfilter=rfilter, sampler=sampler,
                                  pixel_format="rgb" if not aovs else "rgba")
        if sampler_dict is not None:
            d["sensor"]["sampler"] = sampler_dict
        return d

    def load(self, camera: LinearCamera, *, spp: int | None = None, seed: int = 0, aovs: tuple[str, ...] = (),
             integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
             rfilter: dict[str, Any] | None = None, sampler: str | None = None,
             sampler_dict: dict[str, Any] | None = None,
             wrap_integrator: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        aovs = _check_wrap(check_aovs(aovs), wrap_integrator)
        n = self.sample_count(spp)
        d = self.scene_dict(camera, spp=n, seed=seed, aovs=aovs, integrator=integrator, crop=crop, rfilter=rfilter,
                            sampler=sampler or DEFAULT_SAMPLER, sampler_dict=sampler_dict)
        if wrap_integrator is not None:
            d["integrator"] = dict(wrap_integrator, integrator=d.pop("integrator", {"type": "path"}))
        sens = d["sensor"]
        settings = {"integrator": _plain(d.get("integrator", {"type": "path"})),
                    "film": _plain(sens["film"]), "sampler": _plain(sens["sampler"]), "spp": n}
        return mi.load_dict(d), settings

    def load_sensor(self, sensor: dict[str, Any], *, spp: int, seed: int = 0) -> Any:
        d = self.build()
        d["sensor"] = sensor
        return mi.load_dict(d)


class RandomScene(StandardScene):
    """The procedural ``random`` scene of one seed (``random:SEED``): many textured primitives and meshes."""

    def __init__(self, seed: int | str) -> None:
        """``seed``: the seed, or the name ``random:SEED`` (kept as written: it is what settings record)."""
        name = seed if isinstance(seed, str) else f"random:{int(seed)}"
        try:
            sc = scenes.get(name)
        except KeyError as e:
            raise UnknownSceneError(str(e.args[0])) from None
        super().__init__(sc)
        self.seed = int(name.split(":", 1)[1])


class DictScene(StandardScene):
    """A ``mi.load_dict`` scene dict given from Python, with the viewpoint its cameras are placed at.

    Parameters
    ----------
    scene : dict
        A ``{"type": "scene", ...}`` dict; a ``sensor`` in it is dropped (the camera's sensor replaces it), its
        ``integrator`` is used unless a render overrides it. Each load uses a shallow copy.
    eye, target, up : 3-vectors
        The default viewpoint (as a standard scene's).
    fov : float
        Horizontal field of view in degrees at that viewpoint.
    name : str
        Recorded as ``settings["scene"]``.
    view : dict, optional
        Extra :func:`cameras.look_at` keywords of the default cameras (e.g. ``{"extent": 2.0}``).
    eye_region : ((x, y, z), (x, y, z)), optional
        The box of eye positions that see the scene well (random viewpoints).
    """

    def __init__(self, scene: dict[str, Any], *, eye: Any, target: Any, up: Any = (0.0, 1.0, 0.0),
                 fov: float = 40.0, name: str = "dict", view: dict[str, Any] | None = None,
                 eye_region: Any = None) -> None:
        if not isinstance(scene, dict) or scene.get("type") != "scene":
            got = scene.get("type") if isinstance(scene, dict) else type(scene).__name__
            raise RendererError(f"`scene`: expected a mi.load_dict dict of type 'scene', got {got!r}")
        vec = []
        for what, v in (("eye", eye), ("target", target), ("up", up)):
            a = np.asarray(v, dtype=float)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise RendererError(f"`{what}`: expected 3 finite numbers, got {v!r}")
            vec.append(tuple(float(x) for x in a))
        d = {k: v for k, v in scene.items() if k != "sensor"}
        sc = scenes.Scene(str(name), "a mi.load_dict scene dict", partial(dict, d), vec[0], vec[1], vec[2],
                          fov=float(fov), view=dict(view or {}), eye_region=eye_region)
        super().__init__(sc)


class XmlScene(SceneSource):
    """A Mitsuba XML file as Mitsuba reads it (:mod:`renderer.pipeline.xmlscene`): the scene's own integrator,
    film type and pixel format, reconstruction filter and sampler of its sensor ``sensor_index`` around lincam's
    sensor; cameras of any kind matched to that sensor. Nothing is read until asked (then parsed once)."""

    def __init__(self, path: str | os.PathLike, sensor_index: int = 0, params: dict[str, Any] | None = None) -> None:
        self.name = str(path)
        self.path = path
        self.sensor_index = sensor_index
        self.params = params

    @property
    def file(self) -> Path:
        return Path(self.path)

    def absolute(self) -> XmlScene:
        return XmlScene(str(Path(self.path).resolve()), self.sensor_index, self.params)

    @property
    def slug(self) -> str:
        return Path(self.name).stem

    def check(self) -> None:
        if not Path(self.path).is_file():
            _path(self.path)  # its one-line refusal (no such file, not a regular file)

    @property
    def sensor_view(self) -> SensorView:
        return scene_view(self.path, self.sensor_index, self.params)

    def viewpoint(self) -> scenes.Scene:
        return self.sensor_view.as_scene()

    @property
    def unit(self) -> float:
        return self.sensor_view.depth[1] / 4.0

    def look_at(self, kind: str, eye: Any, target: Any, up: Any, *, fov: float, width: int, height: int,
                **kw: Any) -> LinearCamera:
        dist = np.linalg.norm(np.asarray(target, dtype=float) - np.asarray(eye, dtype=float))
        return look_at_units(kind, eye, target, up, fov=fov, width=width, height=height, unit=dist / 4.0, **kw)

    def default_camera(self, kind: str, width: int | None = None, height: int | None = None, *,
                       base: tuple[int, int] = CAMERA_SIZE, **kw: Any) -> LinearCamera:
        view = self.sensor_view
        cam = camera_from_sensor(kind, view, view.width, view.height)
        if width or height:
            width, height = fit_size(width, height, view.width, view.height)
            if (width, height) != (view.width, view.height):
                # another size or aspect: reframed like Mitsuba's own sensor on such a film (the horizontal
                # extent and the centre kept, square pixels kept), never squashed
                cam = cam.reframed(width, height)
        return cam

    def camera_note(self, kind: str) -> str:
        return camera_note(kind, self.sensor_view)

    @cached_property
    def _settings(self) -> SceneSettings:
        st = scene_settings(self.path, self.sensor_index, self.params)
        smp = st.get("sampler") or {}
        film_f = ((st.get("film") or {}).get("rfilter") or {}).get("type", "gaussian")
        return SceneSettings(rfilter=film_f, sampler=smp.get("type", DEFAULT_SAMPLER),
                             sampler_seed=int(smp.get("seed", 0)), spp=int(st["spp"]), described=st)

    def settings(self) -> SceneSettings:
        """What the file brings (:func:`renderer.pipeline.xmlscene.scene_settings`, parsed once): its film's
        filter (Mitsuba's Gaussian when it names none), its sampler (its own ``seed`` property the base seed, 0
        when it has none) and its sample count (Mitsuba's 4 when it has none)."""
        return self._settings

    def default_spp(self, lincam_default: int) -> int | None:
        return None

    def load(self, camera: LinearCamera, *, spp: int | None = None, seed: int = 0, aovs: tuple[str, ...] = (),
             integrator: dict[str, Any] | None = None, crop: tuple[int, int, int, int] | None = None,
             rfilter: dict[str, Any] | None = None, sampler: str | None = None,
             sampler_dict: dict[str, Any] | None = None,
             wrap_integrator: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        aovs = _check_wrap(check_aovs(aovs), wrap_integrator)
        sd = sensor_dict(camera, spp=spp or 4, seed=seed, crop=crop)
        wrap = {"type": "aov", "aovs": ",".join(f"{a}:{AOV_TYPES[a]}" for a in aovs)} if aovs else wrap_integrator
        sc, st = load_xml(self.path, sd, sensor_index=self.sensor_index, spp=spp, seed=seed, integrator=integrator,
                          wrap_integrator=wrap, rfilter=rfilter, sampler=sampler, sampler_dict=sampler_dict,
                          params=self.params)
        used = dict(st.to_dict(), spp=st.spp)
        film = used.get("film")
        if isinstance(film, dict) and "rfilter" not in film:  # the film names none: Mitsuba's default, said
            used["film"] = dict(film, rfilter={"type": "gaussian"})
        return sc, used

    def load_sensor(self, sensor: dict[str, Any], *, spp: int, seed: int = 0) -> Any:
        return load_xml(self.path, sensor, spp=spp, seed=seed, sensor_index=self.sensor_index,
                        params=self.params)[0]


def standard_scene(scene: str | os.PathLike | SceneSource) -> StandardScene:
    """``scene`` as a scene built from a dict (for :func:`renderer.pipeline.render.scene_dict`); a scene file is
    refused as an unknown standard scene."""
    sc = resolve_scene(scene)
    if not isinstance(sc, StandardScene):
        raise UnknownSceneError(f"unknown scene {str(scene)!r}; standard scenes: {', '.join(scenes.SCENES)} "
                                "(and random:SEED)")
    return sc


def resolve_scene(scene: str | os.PathLike | SceneSource, *, sensor_index: int = 0,
                  params: dict[str, Any] | None = None) -> SceneSource:
    """The :class:`SceneSource` of ``scene``: the one place that decides what kind of scene it is.

    Parameters
    ----------
    scene : str, path or SceneSource
        A standard scene name (``scenes.names()``), ``random:SEED``, or a Mitsuba XML file (any other string or
        path; a missing file is refused, in one line, when the scene is first used); a :class:`SceneSource`
        (e.g. a :class:`DictScene`) is returned as it is.
    sensor_index, params
        Scene files: which of its sensors gives the view, film, filter and sampler, and its ``$name``
        substitutions (ignored by a scene without sensors).
    """
    if isinstance(scene, SceneSource):
        return scene
    if isinstance(scene, dict):
        raise RendererError("`scene`: a mi.load_dict dict needs a viewpoint: give "
                            "renderer.pipeline.scene.DictScene(d, eye=..., target=...)")
    if not isinstance(scene, (str, os.PathLike)):
        raise RendererError(f"`scene`: expected a scene name, a Mitsuba XML file or a SceneSource, got "
                            f"{type(scene).__name__}")
    if isinstance(scene, str) and scene.startswith("random:") and not os.path.lexists(scene):
        try:  # a malformed seed: the random scene's own message, not "no such XML file"
            scenes.get(scene)
        except KeyError as e:
            raise UnknownSceneError(str(e.args[0])) from None
    if is_xml_scene(scene):
        return XmlScene(scene, sensor_index, params)
    name = str(scene)
    out = RandomScene(name) if name.startswith("random:") else StandardScene(scenes.get(name))
    # recorded with a render's settings as given (a standard scene has no sensors, no $names to substitute)
    out.sensor_index, out.params = sensor_index, params
    return out
