"""Mitsuba XML scenes as Mitsuba reads them: the scene's own film, filter, sampler, integrator around a lincam sensor.

The scene is parsed by Mitsuba's own parser (:mod:`mitsuba.parser`), so ``<include>``, ``<default>`` /
``$param`` substitution, ``<ref>`` and nesting mean exactly what they mean to ``mi.load_file``. lincam then
edits the parsed scene graph, never the XML text:

* every ``<sensor>`` of the scene is removed and the lincam sensor added (``sensors()[0]`` is the lincam one);
* the film, reconstruction filter and sampler of the scene's sensor number ``sensor_index`` (Mitsuba's
  order, default 0 as ``mi.render``) are kept, with the film's size set to the camera's, its crop window
  dropped (lincam's own ``crop`` applies instead) and its component format set to float32; ``rfilter``,
  ``spp``, ``sampler`` override the filter, the sample count and the sampler type;
* the scene's integrator is kept unless ``integrator`` is given (AOVs wrap whichever is used).

:func:`scene_view` reads the geometry of the scene's sensor (eye, view direction, up, field of view, film
size) and the depth of the scene along its rays, from which :func:`camera_from_sensor` builds a linear
camera of any kind matched to it.
"""

from __future__ import annotations

import functools
import math
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

import cameras
import scenes
from cameras import LinearCamera
from cameras.safeio import MAX_XML_FILE, check_input

from ..errors import RendererError, UnknownSceneError
from ..plugins import PLUGINS, format_map, parse_map
from ..plugins.defaults import FILTERS
from ..plugins.variants import set_variant

__all__ = ["XMLSettings", "SensorView", "is_xml_scene", "load_xml", "scene_view", "camera_from_sensor",
           "camera_note", "sensor_count", "scene_settings", "look_at_units", "LINEAR_SOURCES", "FILTERS",
           "TWO_SLIT_SEPARATION",
           "RETINA_DISTANCE"]

#: Scene sensor types a linear camera of any kind can be matched to (``--camera KIND``).
LINEAR_SOURCES = ("perspective", "orthographic")

#: Central cameras matched to a perspective sensor put their retina this fraction of the scene's median depth
#: in front of the eye (or at the sensor's near clip distance, if that is farther): rays start there.
RETINA_DISTANCE = 1e-3

#: Two-slit cameras matched to a sensor: the horizontal slit sits this fraction of the scene's median
#: depth behind the vertical slit through the eye (the standard scenes' two-slit views: 1.5 units at 3.9).
TWO_SLIT_SEPARATION = 0.4


#: Mitsuba's own clip distances of a projective sensor that gives none (``near_clip``, ``far_clip``).
MITSUBA_CLIP = (1e-2, 1e4)

#: Scene sensor types whose ``near_clip``/``far_clip`` are depth planes (distances along the view direction).
_DEPTH_CLIPPED = ("perspective", "orthographic", "thinlens")

#: Properties of the scene's sensor that lincam's sensor takes over as they are (Mitsuba's ``Sensor`` reads them:
#: the spectral response and the shutter interval).
_CARRIED = ("srf", "shutter_open", "shutter_close")


class LightTracerWarning(UserWarning):
    """The light tracer's result is biased for this camera (shown as one ``lincam: warning:`` line)."""


#: Integrators that connect an infinite emitter (environment map, constant) to the sensor from one reference
#: point, the sensor's ``to_world`` translation (Mitsuba's ``ptracer``): exact for a camera centred there only.
LIGHT_TRACERS = ("ptracer",)


def is_xml_scene(scene: str | os.PathLike) -> bool:
    """True when ``scene`` is not a standard scene name (``random:SEED`` included); it is then read as a
    Mitsuba XML file."""
    return not scenes.is_standard(str(scene))


def _mi() -> Any:
    if mi.variant() is None:
        set_variant()
    return mi


def _clean(e: BaseException) -> str:
    """Mitsuba's error text on one line, without the ``[file.cpp:123]`` source tags; a Python plugin's
    traceback inside it (lincam's sensors) is reduced to its last line, the error itself."""
    text = re.sub(r"\[[A-Za-z_]+\.(cpp|h):\d+\]\s*", "", str(e))
    if "Traceback (most recent call last):" in text:
        head, _, tb = text.partition("Traceback (most recent call last):")
        last = [t.strip() for t in tb.splitlines() if t.strip() and not t.startswith((" ", "\t"))]
        text = head + (last[-1] if last else "")
    return " ".join(t.strip() for t in text.splitlines() if t.strip())[:500]


def _sample_count(value: Any, where: str) -> int:
    """A scene sampler's ``sample_count``, refused in one line unless it is a positive integer."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise RendererError(f"{where}: `sample_count`: expected a positive integer, got {value!r} (or give "
                            "--spp)")
    return int(value)


class _Resolver:
    """Mitsuba's file resolver for one scene, restored on exit.

    Given a folder: a copy of the current resolver with the scene's folder in front (as ``mi.load_file``
    does); the parser adds the scene's ``<path value="..."/>`` folders to it, and :attr:`resolver` keeps
    them for the instantiation. Given a resolver (that one, after parsing): it is used as it is.
    """

    def __init__(self, folder: Path | None = None, resolver: Any = None) -> None:
        self.folder = folder
        self.resolver = resolver

    def __enter__(self) -> _Resolver:
        mi = _mi()
        self.old = mi.file_resolver()
        if self.resolver is None:
            self.resolver = mi.FileResolver(self.old)
            self.resolver.prepend(str(self.folder))
        mi.set_file_resolver(self.resolver)
        return self

    def __exit__(self, *exc: Any) -> None:
        # the parser edits the resolver in place (<path>): the scene's own resolver, what it holds now
        self.resolver = _mi().file_resolver()
        _mi().set_file_resolver(self.old)


def _path(scene: str | os.PathLike) -> Path:
    p = Path(scene)
    if not p.is_file():
        why = "not a regular file" if os.path.lexists(p) else "no such file"
        raise UnknownSceneError(f"unknown scene {str(scene)!r}: not a standard scene ({', '.join(scenes.SCENES)}), "
                                f"and as a Mitsuba XML file: {why}")
    check_input(p, "XML scene", MAX_XML_FILE, UnknownSceneError)  # bounded: no device, FIFO or sparse giant
    return p.resolve()


def _config() -> Any:
    mi = _mi()
    return mi.parser.ParserConfig(mi.variant())


def _parse(path: Path, params: dict[str, Any] | None) -> tuple[Any, Any, Any]:
    """Parse the file as ``mi.load_file`` does: ``(config, parser state, file resolver)``; the resolver holds
    the scene's folder and its ``<path>`` folders, for :func:`_instantiate`."""
    mi = _mi()
    cfg = _config()
    res = _Resolver(path.parent)
    try:
        with res:
            st = mi.parser.parse_file(cfg, str(path), **{k: str(v) for k, v in (params or {}).items()})
    except (RuntimeError, ValueError, TypeError) as e:
        raise RendererError(f"scene {str(path)!r}: Mitsuba cannot parse it: {_clean(e)}") from None
    return cfg, st, res.resolver


def _ref_index(st: Any, value: Any) -> int | None:
    mi = _mi()
    if isinstance(value, mi.Properties.ResolvedReference):
        return int(value.index())
    if isinstance(value, mi.Properties.Reference):
        idx = st.id_to_index.get(value.id())
        return None if idx is None else int(idx)
    return None


def _children(st: Any, index: int) -> list[tuple[str, int]]:
    """(property name, node index) of the object children of node ``index``, in order."""
    props = st.nodes[index].props
    out = []
    for k in props.keys():
        i = _ref_index(st, props[k])
        if i is not None:
            out.append((k, i))
    return out


def _sensor_nodes(st: Any) -> list[tuple[str, int]]:
    mi = _mi()
    return [(k, i) for k, i in _children(st, 0) if st.nodes[i].type == mi.ObjectType.Sensor]


def _child_of_type(st: Any, index: int, typ: Any) -> tuple[str, int] | None:
    for k, i in _children(st, index):
        if st.nodes[i].type == typ:
            return k, i
    return None


def _value(props: Any, key: str) -> Any:
    """Property ``key`` as a plain value: bool/int/float/str, a transform as a 4x4 list, a point, vector or
    colour as a list of floats, anything else (a spectrum, an object) as text; a reference: None."""
    mi = _mi()
    v = props[key]
    if isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, (mi.Properties.ResolvedReference, mi.Properties.Reference)):
        return None
    T = mi.Properties.Type
    typ = props.type(key)
    try:
        if typ == T.Transform:
            return np.array(v.matrix, dtype=np.float64).reshape(4, 4).tolist()
        if typ in (T.Vector, T.Color):
            return [float(x) for x in v]
    except (TypeError, ValueError, AttributeError):
        pass
    return str(v)


_NAMES = {"reconstructionfilter": "rfilter"}


def _describe(st: Any, index: int, depth: int = 0) -> dict[str, Any]:
    """The plugin name and simple properties of node ``index`` and its children (for headers/messages)."""
    node = st.nodes[index]
    d: dict[str, Any] = {"type": node.props.plugin_name()}
    for k in node.props.keys():
        i = _ref_index(st, node.props[k])
        if i is not None:
            if depth < 3:
                name = str(st.nodes[i].type).split(".")[-1].lower()
                d[k if not k.startswith("_arg_") else _NAMES.get(name, name)] = _describe(st, i, depth + 1)
        else:
            v = _value(node.props, k)
            if isinstance(v, (bool, int, float, str, list)):
                d[k] = v
    return d


def _graft(st: Any, cfg: Any, obj: dict[str, Any]) -> int:
    """Parse the ``mi.load_dict`` dict ``obj`` and append its nodes to ``st``; returns the top node's index."""
    mi = _mi()
    try:
        sub = mi.parser.parse_dict(cfg, {"type": "scene", "lincam_object": obj})
    except RuntimeError as e:
        raise RendererError(f"invalid {obj.get('type')!r} object: {_clean(e)}") from None
    base = len(st.nodes) - 1  # sub node i (i >= 1) goes to base + i
    for i in range(1, len(sub.nodes)):
        node = mi.parser.SceneNode(sub.nodes[i])
        for k in node.props.keys():
            v = node.props[k]
            if isinstance(v, mi.Properties.ResolvedReference):
                node.props[k] = mi.Properties.ResolvedReference(base + int(v.index()))
        st.nodes.append(node)
    top = _ref_index(sub, sub.nodes[0].props["lincam_object"])
    return base + int(top)


@dataclass(frozen=True)
class _Clip:
    """The depth slab a scene sensor sees: its near clip plane through ``point`` with unit normal ``normal`` (the
    view direction), ``thickness`` = far - near; ``explicit``: the file gives near_clip or far_clip."""

    point: np.ndarray
    normal: np.ndarray
    thickness: float
    near: float
    far: float
    explicit: bool


def _sensor_clip(props: Any) -> _Clip | None:
    """The clip slab of a perspective / orthographic / thinlens scene sensor (Mitsuba's defaults when it gives
    none), None for other sensor types."""
    if props.plugin_name() not in _DEPTH_CLIPPED:
        return None
    keys = set(props.keys())
    try:
        near = float(props["near_clip"]) if "near_clip" in keys else MITSUBA_CLIP[0]
        far = float(props["far_clip"]) if "far_clip" in keys else MITSUBA_CLIP[1]
        T = np.array(props["to_world"].matrix, dtype=np.float64).reshape(4, 4) if "to_world" in keys else np.eye(4)
    except (TypeError, ValueError, AttributeError):
        return None  # Mitsuba refuses such a sensor itself
    f = T[:3, 2] / np.linalg.norm(T[:3, 2])
    p0 = (T @ np.array([0.0, 0.0, near, 1.0]))[:3]
    return _Clip(p0, f, far - near, near, far, bool(keys & {"near_clip", "far_clip"}))


def _retina_normal(sensor: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """(retina origin, unit normal on the rays' side) of a lincam sensor dict in world coordinates, or None."""
    if sensor.get("type") not in PLUGINS or "to_world" in sensor or \
            not all(k in sensor for k in ("retina_origin", "retina_ex", "retina_ey")):
        return None
    o, ex, ey = (np.asarray(sensor[k], dtype=np.float64) for k in ("retina_origin", "retina_ex", "retina_ey"))
    n = np.cross(ex, ey)
    return o, n / np.linalg.norm(n)


def _clip_props(sensor: dict[str, Any], clip: _Clip, where: str) -> dict[str, Any] | None:
    """``near_clip``/``far_clip``/``clip_depth`` of lincam's sensor that clip as the scene's sensor ``clip`` does,
    when its retina is parallel to that sensor's image plane; None when it is not (or the dict sets its own)."""
    rn = _retina_normal(sensor)
    if rn is None or float(sensor.get("near_clip") or 0.0) != 0.0 or sensor.get("far_clip") is not None:
        return None
    o, n = rn
    if float(n @ clip.normal) < 1 - 1e-9:
        return None
    near = float((clip.point - o) @ n)
    far = near + clip.thickness
    if far <= max(near, 0.0):
        raise RendererError(f"{where}: its far_clip {clip.far:g} ends in front of this camera's retina (the "
                            f"camera starts its rays {-near:g} units beyond the sensor's near clip plane): nothing "
                            "would be seen; raise far_clip or move the camera")
    return {"clip_depth": True, "near_clip": max(near, 0.0), "far_clip": far}


def _centred(sensor: dict[str, Any]) -> dict[str, Any]:
    """A world-space ``linear`` pinhole sensor dict given locally about its centre, with ``to_world`` the
    translation to it (rounded to float32 first, so float32 holds it exactly: the same rays).

    Mitsuba's ``ptracer`` connects an environment map to the sensor from the sensor's ``to_world``
    translation; for a central camera that is exact only when the translation is the centre, as for
    Mitsuba's own ``perspective``. Other dicts are returned as they are.
    """
    if sensor.get("type") != "linear" or "to_world" in sensor:
        return sensor
    film = sensor.get("film") or {}
    try:
        cam = LinearCamera(parse_map(sensor["map"]), sensor["retina_origin"], sensor["retina_ex"],
                           sensor["retina_ey"], int(film.get("width", 1)), int(film.get("height", 1)))
    except (KeyError, TypeError, ValueError):
        return sensor  # the plugin refuses it, in its own words
    c = cam.centre
    if c is None or c[3] == 0:
        return sensor
    c32 = np.asarray(c[:3] / c[3], dtype=np.float32).astype(np.float64)
    if not np.all(np.isfinite(c32)):
        return sensor
    T = np.eye(4)
    T[:3, 3] = -c32
    local = cam.transformed(T)
    return dict(sensor, map=format_map(local.map), retina_origin=local.retina_origin.tolist(),
                retina_ex=local.ex.tolist(), retina_ey=local.ey.tolist(),
                to_world=_mi().ScalarTransform4f().translate(c32.tolist()))


def _check_unclipped(sc: Any, clip: _Clip, where: str, kind: str) -> None:
    """Refuse in one line when the scene sensor's explicit clip planes cut the scene for a camera whose retina
    is not parallel to them (lincam's sensors clip at planes parallel to their retina)."""
    if not clip.explicit:
        return
    bb = sc.bbox()
    if not bb.valid():
        return
    lo, hi = np.array(bb.min, dtype=np.float64), np.array(bb.max, dtype=np.float64)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    dep = (corners - clip.point) @ clip.normal
    if dep.min() >= 0 and dep.max() <= clip.thickness:
        return
    raise RendererError(f"{where}: its near_clip {clip.near:g} / far_clip {clip.far:g} (depth planes along its "
                        f"view) cut the scene, and this {kind} camera's retina is not parallel to them (lincam's "
                        "sensors clip at planes parallel to their retina): use a camera facing the sensor's view "
                        "direction, or clip distances that do not cut the scene")


@dataclass
class XMLSettings:
    """What a render of an XML scene used: the scene's sensor and the film, filter, sampler, integrator."""

    sensor_index: int
    sensors: int
    scene_sensor: dict[str, Any] | None
    film: dict[str, Any]
    sampler: dict[str, Any]
    integrator: dict[str, Any] | None
    spp: int

    def to_dict(self) -> dict[str, Any]:
        return {"sensor_index": self.sensor_index, "scene_sensors": self.sensors, "scene_sensor": self.scene_sensor,
                "film": self.film, "sampler": self.sampler, "integrator": self.integrator}


def sensor_count(scene: str | os.PathLike, params: dict[str, Any] | None = None) -> int:
    """The number of ``<sensor>`` objects of the scene (includes followed)."""
    _, st, _ = _parse(_path(scene), params)
    return len(_sensor_nodes(st))


def _check_index(path: Path, n: int, sensor_index: int) -> None:
    if not isinstance(sensor_index, (int, np.integer)) or isinstance(sensor_index, bool) or \
            not (0 <= sensor_index < max(n, 1)):
        valid = f"0..{n - 1}" if n > 1 else "0"
        raise RendererError(f"`sensor_index`: expected {valid} (scene {path.name!r} has {n} sensor"
                            f"{'' if n == 1 else 's'}), got {sensor_index!r}")


def load_xml(scene: str | os.PathLike, sensor: dict[str, Any], *, sensor_index: int = 0, spp: int | None = None,
             seed: int = 0, integrator: dict[str, Any] | None = None, wrap_integrator: dict[str, Any] | None = None,
             rfilter: dict[str, Any] | None = None, sampler: str | None = None,
             sampler_dict: dict[str, Any] | None = None, params: dict[str, Any] | None = None,
             keep_sensors: bool = False) -> tuple[Any, XMLSettings]:
    """Load a Mitsuba XML scene with ``sensor`` (a ``mi.load_dict`` sensor dict) in place of its sensors.

    Parameters
    ----------
    scene : path
        The XML file (relative paths inside resolve as for ``mi.load_file``).
    sensor : dict
        The lincam sensor; its ``film`` entries (``width``, ``height``, crop window) and its ``sampler``
        entries other than the type are applied to the scene's own film and sampler.
    sensor_index : int
        Which of the scene's sensors gives the film, filter and sampler (Mitsuba's order).
    spp : int, optional
        Samples per pixel (default: the scene's sampler's ``sample_count``, Mitsuba's 4 when it has none).
    integrator : dict, optional
        Replaces the scene's integrator. ``wrap_integrator``: an integrator dict that nests another (``aov``,
        ``moment``) given without it; it wraps the integrator used (as its ``integrator`` child).
    rfilter : dict, optional
        Replaces the scene film's reconstruction filter.
    sampler, sampler_dict : optional
        Replace the sampler type (keeping ``sample_count`` and ``seed``) or the whole sampler.
    params : dict, optional
        ``$name`` substitutions, as the keyword arguments of ``mi.load_file``.
    keep_sensors : bool
        Keep the scene's sensors after the lincam one (for comparisons with the scene's own view).

    Returns
    -------
    scene : mi.Scene
        ``scene.sensors()[0]`` is the lincam sensor.
    settings : XMLSettings
    """
    mi = _mi()
    path = _path(scene)
    cfg, st, fr = _parse(path, params)
    sens = _sensor_nodes(st)
    _check_index(path, len(sens), sensor_index)
    _validate_sensors(path, params)
    sensor = dict(sensor)
    film_over = dict(sensor.pop("film", None) or {})
    sensor.pop("sampler", None)
    scene_sensor = None
    film_i = smp_i = None
    carried: dict[str, Any] = {}
    clip = None
    where = ""
    if sens:
        s_i = sens[sensor_index][1]
        sp = st.nodes[s_i].props
        where = f"sensor {sensor_index} ({sp.plugin_name()}) of {path.name!r}"
        carried = {k: sp[k] for k in _CARRIED if k in sp.keys()}
        if sp.plugin_name() in PLUGINS:  # lincam's own: its clip distances as it has them
            carried.update({k: sp[k] for k in ("near_clip", "far_clip", "clip_depth") if k in sp.keys()})
        else:
            clip = _sensor_clip(sp)
        scene_sensor = _describe(st, s_i)
        for k in [k for k in scene_sensor if isinstance(scene_sensor[k], dict)]:
            scene_sensor.pop(k)
        f = _child_of_type(st, s_i, mi.ObjectType.Film)
        s = _child_of_type(st, s_i, mi.ObjectType.Sampler)
        film_i = f[1] if f else None
        smp_i = s[1] if s else None
    # the film: the scene's (a copy, so a film shared by several sensors is not changed for the others)
    if film_i is None:
        film_i = _graft(st, cfg, {"type": "hdrfilm"})
    else:
        st.nodes.append(mi.parser.SceneNode(st.nodes[film_i]))
        film_i = len(st.nodes) - 1
    # (props are fetched afresh after each append: st.nodes may move in memory when it grows)
    def P(i: int) -> Any:
        return st.nodes[i].props

    for k in ("crop_offset_x", "crop_offset_y", "crop_width", "crop_height"):
        if k in P(film_i).keys():
            del P(film_i)[k]
    P(film_i)["component_format"] = "float32"
    for k, v in film_over.items():
        if k in ("type", "rfilter", "pixel_format", "component_format"):
            continue  # the scene's film type and pixel format are kept; float32 always
        P(film_i)[k] = int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else v
    rf = rfilter or film_over.get("rfilter")
    if rf is not None:
        old = _child_of_type(st, film_i, mi.ObjectType.ReconstructionFilter)
        if old is not None:
            del P(film_i)[old[0]]
        rf_i = _graft(st, cfg, rf)
        P(film_i)["rfilter"] = mi.Properties.ResolvedReference(rf_i)
    # the sampler
    if sampler_dict is not None:
        smp_i = _graft(st, cfg, sampler_dict)
    elif smp_i is None:
        smp_i = _graft(st, cfg, {"type": sampler or "independent"})
    else:
        st.nodes.append(mi.parser.SceneNode(st.nodes[smp_i]))
        smp_i = len(st.nodes) - 1
        if sampler is not None and sampler != P(smp_i).plugin_name():
            P(smp_i).set_plugin_name(sampler)
            for k in list(P(smp_i).keys()):
                if k not in ("sample_count", "seed"):
                    del P(smp_i)[k]
    if sampler_dict is None:
        if spp is not None:
            P(smp_i)["sample_count"] = int(spp)
        elif "sample_count" not in P(smp_i).keys():
            P(smp_i)["sample_count"] = 4  # Mitsuba's default
        # the sampler's own `seed` property stays as the scene has it: mi.render(seed=...) adds to it, so the
        # render seed means what it means to Mitsuba (and `seed` here is only recorded)
    used_spp = _sample_count(P(smp_i)["sample_count"], f"the sampler of {where or path.name!r}") \
        if "sample_count" in P(smp_i).keys() else int(spp or 4)
    # the sensors
    if not keep_sensors:
        for k, _ in sens:
            del P(0)[k]
    clip_set = _clip_props(sensor, clip, where) if clip is not None else None
    s_new = _graft(st, cfg, _centred(dict(sensor, **(clip_set or {}))))
    for k, v in carried.items():
        if k in _CARRIED or sensor.get("type") in PLUGINS:
            P(s_new)[k] = v
    P(s_new)["film"] = mi.Properties.ResolvedReference(film_i)
    P(s_new)["sampler"] = mi.Properties.ResolvedReference(smp_i)
    # put the lincam sensor first: rebuild the root's children with it in front
    items = [(k, P(0)[k]) for k in P(0).keys()]
    for k, _ in items:
        del P(0)[k]
    P(0)["lincam_sensor"] = mi.Properties.ResolvedReference(s_new)
    for k, v in items:
        P(0)[k] = v
    # the integrator
    integ = [(k, i) for k, i in _children(st, 0) if st.nodes[i].type == mi.ObjectType.Integrator]
    integ_i = integ[0][1] if integ else None
    if integrator is not None:
        for k, _ in integ:
            del P(0)[k]
        integ_i = _graft(st, cfg, integrator)
        P(0)["lincam_integrator"] = mi.Properties.ResolvedReference(integ_i)
    if integ_i is None:  # none in the scene: a path tracer, as lincam renders the standard scenes
        integ_i = _graft(st, cfg, {"type": "path"})
        P(0)["lincam_integrator"] = mi.Properties.ResolvedReference(integ_i)
    if wrap_integrator is not None:
        for k, _ in [(k, i) for k, i in _children(st, 0) if st.nodes[i].type == mi.ObjectType.Integrator]:
            del P(0)[k]
        wrap_i = _graft(st, cfg, wrap_integrator)
        P(wrap_i)["integrator"] = mi.Properties.ResolvedReference(integ_i)
        P(0)["lincam_integrator"] = mi.Properties.ResolvedReference(wrap_i)
        integ_i = wrap_i
    settings = XMLSettings(sensor_index=int(sensor_index), sensors=len(sens), scene_sensor=scene_sensor,
                           film=_describe(st, film_i), sampler=_describe(st, smp_i),
                           integrator=_describe(st, integ_i),
                           spp=used_spp)
    obj = _instantiate(path, cfg, st, fr)
    if not isinstance(obj, mi.Scene):
        raise RendererError(f"scene {str(path)!r}: the root element is not a <scene>")
    if clip is not None and clip_set is None and _retina_normal(sensor) is not None:
        _check_unclipped(obj, clip, where, str(sensor.get("type")))
    _warn_light_tracer(obj, settings.integrator, st.nodes[s_new].props)
    return obj, settings


def _a(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


def _warn_light_tracer(sc: Any, integrator: dict[str, Any] | None, sensor_props: Any) -> None:
    """Warn once per load when a light tracer renders an environment map seen through a camera that has no
    centre at its ``to_world`` translation (every non-central kind): those pixels are biased."""
    mi = _mi()
    d, types = integrator or {}, set()
    while isinstance(d, dict):
        types.add(d.get("type"))
        d = d.get("integrator")
    if not types & set(LIGHT_TRACERS):
        return
    if not any(mi.has_flag(e.flags(), mi.EmitterFlags.Infinite) for e in sc.emitters()):
        return
    sensor = sc.sensors()[0]
    cam = sensor.world_camera() if hasattr(sensor, "world_camera") else None
    T = np.array(sensor.world_transform().matrix, dtype=np.float64).reshape(4, 4)
    c = None if cam is None else cam.centre
    if c is not None and c[3] != 0 and np.linalg.norm(c[:3] / c[3] - T[:3, 3]) <= 1e-6 * max(
            1.0, float(np.linalg.norm(T[:3, 3]))):
        return
    kind = cam.type if cam is not None else sensor_props.plugin_name()
    warnings.warn(f"the {'/'.join(sorted(types & set(LIGHT_TRACERS)))} integrator connects the environment "
                  f"map to the sensor from one point (the sensor's to_world translation), and {_a(kind)} camera does "
                  "not see it from there: the pixels that see the environment map directly are biased (use "
                  "--integrator path for them)", LightTracerWarning, stacklevel=2)


# ---------------------------------------------------------------------------------------------- views
@dataclass(frozen=True)
class SensorView:
    """The geometry of a scene's sensor, in world coordinates (float64).

    ``eye``: the centre of projection (perspective) or the middle of the near-plane rectangle
    (orthographic); ``right``, ``down``, ``forward``: orthonormal image axes; ``retina``: the rectangle
    ``(origin, ex, ey)`` of the sensor's rays at distance ``retina_distance`` in front of the eye
    (:data:`RETINA_DISTANCE` x the median depth, or the sensor's near clip if farther; one pixel
    steps ``ex``, ``ey``; it is the sensor's near-plane rectangle for an orthographic sensor); ``fov``: the
    horizontal field of view in degrees (an orthographic sensor: the angle its width subtends at
    ``depth``); ``depth``: (5th percentile, median, 95th percentile) of the distances along ``forward`` of
    the points the sensor's rays hit; ``extent``: the width the view covers at the median depth;
    ``mirrored``: the sensor's ``to_world`` mirrors its image (``right``, ``down``, ``retina`` then describe
    the unmirrored view: a linear camera's image frame is right-handed).
    """

    scene: str
    sensor_index: int
    sensor_type: str
    width: int
    height: int
    eye: np.ndarray
    right: np.ndarray
    down: np.ndarray
    forward: np.ndarray
    fov: float
    retina: tuple[np.ndarray, np.ndarray, np.ndarray]
    retina_distance: float
    depth: tuple[float, float, float]
    extent: float
    bbox: tuple[np.ndarray, np.ndarray] = field(default=(np.zeros(3), np.zeros(3)))
    mirrored: bool = False
    #: The sensor's own camera (world coordinates) when the scene's sensor is one of lincam's; else None.
    camera: LinearCamera | None = None

    @property
    def up(self) -> np.ndarray:
        return -self.down

    @property
    def target(self) -> np.ndarray:
        """The point at the median depth straight ahead."""
        return self.eye + self.depth[1] * self.forward

    def as_scene(self) -> Any:
        """This view as a :class:`scenes.Scene` (eye, target, up, fov, view extent) for the products that place
        cameras around a standard scene's viewpoint; its ``build`` refuses (the scene is an XML file)."""
        def build() -> dict[str, Any]:
            raise RendererError(f"scene {self.scene!r} is a Mitsuba XML file: load it with "
                                f"renderer.pipeline.render.load_scene")

        return scenes.Scene(self.scene, f"Mitsuba XML scene (sensor {self.sensor_index}, {self.sensor_type})",
                            build, tuple(self.eye), tuple(self.target), tuple(self.up), fov=self.fov,
                            view={"extent": self.extent})


def _instantiate(path: Path, cfg: Any, st: Any, resolver: Any) -> Any:
    """``transform_all`` + ``instantiate`` of a parsed scene, as ``mi.load_file`` does, with the scene's file
    resolver (its folder and ``<path>`` folders, from :func:`_parse`); Mitsuba's failure becomes one line naming
    the file."""
    mi = _mi()
    try:
        with _Resolver(resolver=resolver):
            mi.parser.transform_all(cfg, st)
            return mi.parser.instantiate(cfg, st)
    except RuntimeError as e:
        raise RendererError(f"scene {str(path)!r}: Mitsuba cannot load it: {_clean(e)}") from None


def _validate_sensors(scene: str | os.PathLike, params: dict[str, Any] | None) -> None:
    """Instantiate the scene's sensors alone (films, samplers), as ``mi.load_file`` would: a sensor Mitsuba
    refuses (near_clip > far_clip, a scaled perspective ``to_world``, ...) is refused with Mitsuba's reason even
    though lincam's sensor replaces it. Cached per file and parameters."""
    _validate_key(_key(scene, params), _mi().variant())


@functools.lru_cache(maxsize=32)
def _validate_key(key: tuple, variant: str) -> None:
    path = Path(key[0])
    cfg, st, fr = _parse(path, dict(key[3]))
    root = st.nodes[0].props
    sensors = {k for k, _ in _sensor_nodes(st)}
    if not sensors:
        return
    for k in list(root.keys()):
        if k not in sensors:
            del root[k]
    _instantiate(path, cfg, st, fr)


def _np(v: Any) -> np.ndarray:
    return np.array(dr.detach(v), dtype=np.float64).reshape(3, -1).T


def _key(scene: str | os.PathLike, params: dict | None) -> tuple:
    p = _path(scene)
    st = p.stat()
    return str(p), st.st_mtime_ns, st.st_size, tuple(sorted((params or {}).items()))


def scene_view(scene: str | os.PathLike, sensor_index: int = 0, params: dict[str, Any] | None = None) -> SensorView:
    """The geometry of the scene's sensor ``sensor_index`` and the depth of what it sees (cached per file).

    Raises
    ------
    RendererError
        No sensor, an index out of range, or a sensor type without a linear equivalent (see
        :data:`LINEAR_SOURCES`).
    """
    mi = _mi()
    return _scene_view(_key(scene, params), int(sensor_index), mi.variant())


@functools.lru_cache(maxsize=16)
def _scene_view(key: tuple, sensor_index: int, variant: str) -> SensorView:
    mi = _mi()
    path = Path(key[0])
    params = dict(key[3])
    cfg, st, fr = _parse(path, params)
    sens = _sensor_nodes(st)
    if not sens:
        raise RendererError(f"scene {path.name!r} has no <sensor>: a camera kind needs the scene's sensor to "
                            "place it; give a camera file (see `lincam camera`)")
    _check_index(path, len(sens), sensor_index)
    typ = st.nodes[sens[sensor_index][1]].props.plugin_name()
    if typ not in LINEAR_SOURCES and typ not in PLUGINS:
        raise RendererError(f"sensor {sensor_index} of {path.name!r} is a {typ!r} sensor, which has no linear "
                            f"camera equivalent (a camera kind can be matched to: {', '.join(LINEAR_SOURCES)}, "
                            f"or one of lincam's sensors: {', '.join(PLUGINS)}); give a camera file instead")
    for k, i in sens:  # keep the chosen sensor only
        if i != sens[sensor_index][1]:
            del st.nodes[0].props[k]
    sc = _instantiate(path, cfg, st, fr)
    sensor = sc.sensors()[0]
    size = sensor.film().size()
    W, H = int(size[0]), int(size[1])
    if W < 1 or H < 1:
        raise RendererError(f"sensor {sensor_index} of {path.name!r}: its film is {W}x{H}: expected a width and "
                            "height of at least 1 pixel (the camera takes the film's size)")
    params_t = mi.traverse(sensor)
    near = float(np.ravel(np.array(params_t["near_clip"], dtype=np.float64))[0]) if "near_clip" in params_t else 0.0

    def rays(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not str(mi.variant()).startswith(("llvm", "cuda")):  # scalar variants: one ray at a time
            rs = [sensor.sample_ray(0.0, 0.5, mi.Point2f(float(u), float(v)), mi.Point2f(0.5, 0.5))[0] for u, v in uv]
            o = np.array([[float(r.o[k]) for k in range(3)] for r in rs])
            d = np.array([[float(r.d[k]) for k in range(3)] for r in rs])
            return o, d / np.linalg.norm(d, axis=1, keepdims=True)
        s2 = mi.Point2f(mi.Float(uv[:, 0].astype(np.float32)), mi.Float(uv[:, 1].astype(np.float32)))
        ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), s2, mi.Point2f(0.5, 0.5))
        d = np.broadcast_to(_np(ray.d), (len(uv), 3))
        o = np.broadcast_to(_np(ray.o), (len(uv), 3))  # one origin for all (perspective) comes back once
        return o, d / np.linalg.norm(d, axis=1, keepdims=True)

    corners = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0.5], [1, 1]], dtype=float)
    o, d = rays(corners)
    n = 24
    g = (np.arange(n) + 0.5) / n
    uu, vv = np.meshgrid(g, g)
    uv = np.stack([uu.ravel(), vv.ravel()], axis=1)
    go, gd = rays(uv)
    own = sensor.world_camera() if typ in PLUGINS else None
    if own is not None:  # one of lincam's sensors: its camera, and a view of it for the other kinds
        forward = d[3]
        eye = own.centre[:3] / own.centre[3] if own.type == "pinhole" else o[3]
        right = own.ex - (own.ex @ forward) * forward
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        mirrored = False
        retina = (own.retina_origin, own.ex, own.ey)
        rdist = float((o[3] - eye) @ forward) if own.type == "pinhole" else 0.0
    else:
        if typ == "perspective":
            T = np.array(params_t["to_world"].matrix, dtype=np.float64).reshape(4, 4) if "to_world" in params_t \
                else np.eye(4)
            eye = T[:3, 3]
            node_T = st.nodes[sens[sensor_index][1]].props
            if "to_world" in node_T.keys():  # float64, as written in the file
                try:
                    eye = np.array(node_T["to_world"].matrix, dtype=np.float64).reshape(4, 4)[:3, 3]
                except (TypeError, ValueError, AttributeError):
                    pass
            forward = T[:3, 2] / np.linalg.norm(T[:3, 2])
        else:
            forward = d[3]
            eye = o[3]
        ortho = typ == "orthographic"
        right = o[1] + d[1] - (o[0] + d[0]) if ortho else d[1] - d[0]
        right = right - (right @ forward) * forward
        right /= np.linalg.norm(right)
        down_rays = o[2] + d[2] - (o[0] + d[0]) if ortho else d[2] - d[0]
        # a to_world with a negative determinant (e.g. <scale x="-1"/>) mirrors the image; a linear camera's rays
        # leave its retina on the side of ex x ey, so its image frame is right-handed: the camera made from such
        # a sensor is the unmirrored one (stated in its note)
        mirrored = bool(np.cross(right, down_rays) @ forward < 0)
        if mirrored:
            right = -right
        down = np.cross(forward, right)
        if ortho:
            # the near-plane rectangle of the rays
            corners = o
        else:
            rdist = 1.0
            corners = eye + d * (rdist / (d @ forward))[:, None]
        # pixel (0, 0), one pixel along x, one down y; mirrored: from the other end of the rows
        c0, cx = (corners[1], corners[0]) if mirrored else (corners[0], corners[1])
        cy = corners[2] + (corners[1] - corners[0] if mirrored else 0.0)
        ex, ey = (cx - c0) / W, (cy - c0) / H
        if ortho:
            c0 = c0 - ((c0 - eye) @ forward) * forward
            ex -= (ex @ forward) * forward
            ey -= (ey @ forward) * forward
            rdist = 0.0
        retina = (c0, ex, ey)
    if str(mi.variant()).startswith(("llvm", "cuda")):
        si = sc.ray_intersect(mi.Ray3f(mi.Point3f(*[mi.Float(go[:, k].astype(np.float32)) for k in range(3)]),
                                       mi.Vector3f(*[mi.Float(gd[:, k].astype(np.float32)) for k in range(3)])))
        valid = np.array(si.is_valid(), dtype=bool)
        hits = _np(si.p)[valid]
    else:  # scalar variants: one ray at a time
        sis = [sc.ray_intersect(mi.Ray3f(mi.Point3f(*map(float, a)), mi.Vector3f(*map(float, b))))
               for a, b in zip(go, gd)]
        hits = np.array([[float(x.p[k]) for k in range(3)] for x in sis if bool(x.is_valid())]).reshape(-1, 3)
    bb = sc.bbox()
    lo, hi = np.array(bb.min, dtype=np.float64), np.array(bb.max, dtype=np.float64)
    if len(hits):
        z = (hits - eye) @ forward
        z = z[z > 0] if np.any(z > 0) else np.abs(z)
        depth = (float(np.percentile(z, 5)), float(np.median(z)), float(np.percentile(z, 95)))
    elif bb.valid():
        c = 0.5 * (lo + hi)
        zc = float((c - eye) @ forward)
        r = 0.5 * float(np.linalg.norm(hi - lo))
        zc = zc if zc > 0 else r
        depth = (max(zc - r, 1e-3 * zc), zc, zc + r)
    else:
        raise RendererError(f"scene {path.name!r}: nothing to see (no shapes), so no depth to place a camera at")
    if own is not None:
        ol, dl = rays(np.array([[0.0, 0.5], [1.0, 0.5]]))
        at = ol + dl * ((depth[1] - (ol - eye) @ forward) / (dl @ forward))[:, None]  # at the median depth
        extent = float(np.linalg.norm(at[1] - at[0]))
        fov = math.degrees(2 * math.atan(0.5 * extent / depth[1]))
    elif typ == "orthographic":
        width_world = float(np.linalg.norm(retina[1])) * W
        fov = math.degrees(2 * math.atan(0.5 * width_world / depth[1]))
        extent = width_world
    else:
        tx = float(np.linalg.norm(retina[1])) * W / rdist
        fov = math.degrees(2 * math.atan(0.5 * tx))
        extent = tx * depth[1]
    if typ == "perspective":
        rdist = max(near, RETINA_DISTANCE * depth[1])
        retina = (eye + (retina[0] - eye) * rdist, retina[1] * rdist, retina[2] * rdist)
    return SensorView(scene=str(path), sensor_index=sensor_index, sensor_type=typ, width=W, height=H, eye=eye,
                      right=right, down=down, forward=forward, fov=fov, retina=retina, retina_distance=rdist,
                      depth=depth, extent=extent, bbox=(lo, hi), mirrored=mirrored, camera=own)


def camera_from_sensor(kind: str, view: SensorView, width: int | None = None,
                       height: int | None = None) -> LinearCamera:
    """A linear camera of ``kind`` matched to the scene's sensor (see :func:`camera_note` for its geometry).

    * ``pinhole`` from a perspective sensor: the same centre, retina (its near plane, scaled for another
      film size), so the same rays; from an orthographic one: centred on it, seeing its width at the median
      depth.
    * ``orthographic`` from an orthographic sensor: the same rays; from a perspective one: rays along the
      view direction over the width the sensor sees at the median depth.
    * ``two-slit``: a vertical slit through the eye (the sensor's horizontal field of view) and a
      horizontal slit :data:`TWO_SLIT_SEPARATION` x the median depth behind it; the retina keeps the
      sensor's vertical field of view as seen from that slit.
    * ``pushbroom``, ``pencil``, ``oblique``: :func:`cameras.look_at` from the eye to the point at the
      median depth, with the sensor's horizontal field of view (their extent, twist and slit depth follow
      from that distance, so they scale with the scene's units).
    """
    if kind not in cameras.VIEW_KINDS:
        raise RendererError(f"camera kind: expected one of {', '.join(cameras.VIEW_KINDS)}, got {kind!r}")
    W = int(width or view.width)
    H = int(height or view.height)
    sx, sy = view.width / W, view.height / H
    o, ex, ey = view.retina
    ex, ey = ex * sx, ey * sy
    D = view.depth[1]
    if view.camera is not None and kind == view.camera.type:  # the scene's own lincam sensor, as it is
        cam = view.camera
        return cam if (W, H) == (cam.width, cam.height) else cam.reframed(W, H)
    if kind == "pinhole":
        if view.sensor_type == "perspective":
            return cameras.pinhole(view.eye, retina=(o, ex, ey), width=W, height=H)
        return cameras.look_at("pinhole", view.eye, view.target, view.up, fov=view.fov, width=W, height=H)
    if kind == "orthographic":
        if view.sensor_type == "orthographic":
            return cameras.orthographic(view.forward, retina=(o, ex, ey), width=W, height=H)
        return cameras.look_at("orthographic", view.eye, view.target, view.up, fov=view.fov, width=W, height=H,
                               extent=view.extent)
    if kind == "two-slit":
        rd = view.retina_distance if view.sensor_type == "perspective" else D * 1e-2
        b = TWO_SLIT_SEPARATION * D
        tx = math.tan(math.radians(view.fov) / 2)
        ty = tx * H / W
        c = view.eye + rd * view.forward
        ex2 = view.right * (2 * rd * tx / W)
        ey2 = view.down * (2 * (rd + b) * ty / H)
        o2 = c - 0.5 * W * ex2 - 0.5 * H * ey2
        return cameras.two_slit((view.eye, view.down), (view.eye - b * view.forward, view.right),
                                retina=(o2, ex2, ey2), width=W, height=H)
    return cameras.look_at(kind, view.eye, view.target, view.up, fov=view.fov, width=W, height=H,
                           extent=view.extent)


def camera_note(kind: str, view: SensorView) -> str:
    """One paragraph stating how a camera made by :func:`camera_from_sensor` sits in the scene (its units)."""
    D = view.depth[1]
    base = (f"{kind} matched to sensor {view.sensor_index} ({view.sensor_type}, {view.width}x{view.height}) of "
            f"{Path(view.scene).name}: eye {np.round(view.eye, 6).tolist()}, forward "
            f"{np.round(view.forward, 6).tolist()}, up {np.round(view.up, 6).tolist()}, horizontal fov "
            f"{view.fov:.6g} deg; scene depth along the view (5%/50%/95%) "
            f"{view.depth[0]:.6g}/{D:.6g}/{view.depth[2]:.6g} units.")
    extra = {
        "pinhole": f"Centre at the eye; retina {view.retina_distance:.6g} units in front of it (rays start there)."
        if view.sensor_type == "perspective"
        else "Centre at the middle of the orthographic view, seeing its width at the median depth.",
        "orthographic": f"Rays along forward over {view.extent:.6g} units (the view's width at the median depth).",
        "two-slit": f"Vertical slit through the eye; horizontal slit {TWO_SLIT_SEPARATION * D:.6g} units "
                    f"({TWO_SLIT_SEPARATION:g} x median depth) behind it.",
        "pushbroom": f"Horizontal slit {D:.6g} units behind the retina (at the eye); orthographic across "
                     f"{view.extent:.6g} units.",
        "pencil": f"Axis {D:.6g} units behind the retina (at the eye); twist {3.0 / view.extent:.6g} rad/unit "
                  f"(3 / the view's width {view.extent:.6g}).",
        "oblique": f"Twist {0.5 / view.extent:.6g} rad/unit about the viewing axis (0.5 / the view's width "
                   f"{view.extent:.6g}).",
    }[kind]
    if view.camera is not None and kind == view.camera.type:
        extra = f"The scene's own {view.sensor_type} sensor's camera, unchanged (lincam's sensor plugin)."
    if view.mirrored:
        extra += (" The scene's sensor mirrors its image (to_world with a negative determinant); this camera "
                  "does not, so its image is the mirror image of the scene's render.")
    return base + " " + extra


def scene_settings(scene: str | os.PathLike, sensor_index: int = 0,
                   params: dict[str, Any] | None = None) -> dict[str, Any]:
    """What a render of the XML scene would keep (parsed, not loaded): the sensor, its film, sampler, and the
    integrator, each as ``{"type": ..., properties}``; ``spp`` is the sampler's count (Mitsuba's default 4)."""
    mi = _mi()
    path = _path(scene)
    _, st, _ = _parse(path, params)
    sens = _sensor_nodes(st)
    _check_index(path, len(sens), sensor_index)
    out: dict[str, Any] = {"sensors": len(sens), "sensor": None, "film": None, "sampler": None}
    if sens:
        s_i = sens[sensor_index][1]
        d = _describe(st, s_i)
        out["film"] = d.pop("film", None)
        out["sampler"] = d.pop("sampler", None)
        out["sensor"] = d
    integ = [i for _, i in _children(st, 0) if st.nodes[i].type == mi.ObjectType.Integrator]
    out["integrator"] = _describe(st, integ[0]) if integ else {"type": "path"}
    out["spp"] = _sample_count((out["sampler"] or {}).get("sample_count", 4),
                               f"the sampler of sensor {sensor_index} of {path.name!r}")
    return out


def look_at_units(kind: str, eye: Any, target: Any, up: Any, *, fov: float, width: int, height: int,
                  unit: float, **kw: Any) -> LinearCamera:
    """:func:`cameras.look_at` in a scene whose length unit is ``unit``: the camera look_at makes in the
    scene scaled down by ``unit``, scaled back up (so the pinhole's centre and the two-slit's slits sit
    ``unit`` x 1 and x 2.5 behind the retina instead of 1 and 2.5 scene units; ``extent`` is in scene units)."""
    if not (np.isfinite(unit) and unit > 0):
        raise RendererError(f"`unit`: expected a positive length, got {unit!r}")
    if kw.get("extent") is not None:
        kw["extent"] = float(kw["extent"]) / unit
    if kw.get("twist") is not None:
        kw["twist"] = float(kw["twist"]) * unit
    S = np.diag([unit, unit, unit, 1.0])
    cam = cameras.look_at(kind, np.asarray(eye, float) / unit, np.asarray(target, float) / unit, up, fov=fov,
                          width=width, height=height, **kw)
    return cam.transformed(S)
