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


def is_xml_scene(scene: str | os.PathLike) -> bool:
    """True when ``scene`` is not a standard scene name (``random:SEED`` included); it is then read as a
    Mitsuba XML file."""
    return not scenes.is_standard(str(scene))


def _mi() -> Any:
    if mi.variant() is None:
        set_variant()
    return mi


def _clean(e: BaseException) -> str:
    """Mitsuba's error text on one line, without the ``[file.cpp:123]`` source tags."""
    text = re.sub(r"\[[A-Za-z_]+\.cpp:\d+\]\s*", "", str(e))
    return " ".join(t.strip() for t in text.splitlines() if t.strip())[:500]


class _Resolver:
    """Prepend the scene's folder to Mitsuba's file resolver (as ``mi.load_file`` does), restore on exit."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def __enter__(self) -> None:
        mi = _mi()
        self.old = mi.file_resolver()
        fr = mi.FileResolver(self.old)
        fr.prepend(str(self.folder))
        mi.set_file_resolver(fr)

    def __exit__(self, *exc: Any) -> None:
        _mi().set_file_resolver(self.old)


def _path(scene: str | os.PathLike) -> Path:
    p = Path(scene)
    if not p.is_file():
        raise UnknownSceneError(f"unknown scene {str(scene)!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                                "and not a Mitsuba XML file")
    check_input(p, "XML scene", MAX_XML_FILE, UnknownSceneError)  # bounded: no device, FIFO or sparse giant
    return p.resolve()


def _config() -> Any:
    mi = _mi()
    return mi.parser.ParserConfig(mi.variant())


def _parse(path: Path, params: dict[str, Any] | None) -> tuple[Any, Any]:
    mi = _mi()
    cfg = _config()
    try:
        with _Resolver(path.parent):
            st = mi.parser.parse_file(cfg, str(path), **{k: str(v) for k, v in (params or {}).items()})
    except RuntimeError as e:
        raise RendererError(f"scene {str(path)!r}: Mitsuba cannot parse it: {_clean(e)}") from None
    return cfg, st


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


def _value(v: Any) -> Any:
    mi = _mi()
    if isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, (mi.Properties.ResolvedReference, mi.Properties.Reference)):
        return None
    if hasattr(v, "matrix"):
        return np.array(v.matrix, dtype=np.float64).reshape(4, 4).tolist()
    try:
        return [float(x) for x in v]
    except TypeError:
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
            v = _value(node.props[k])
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
    _, st = _parse(_path(scene), params)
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
    cfg, st = _parse(path, params)
    sens = _sensor_nodes(st)
    _check_index(path, len(sens), sensor_index)
    sensor = dict(sensor)
    film_over = dict(sensor.pop("film", None) or {})
    sensor.pop("sampler", None)
    scene_sensor = None
    film_i = smp_i = None
    if sens:
        s_i = sens[sensor_index][1]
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
    used_spp = int(P(smp_i)["sample_count"]) if "sample_count" in P(smp_i).keys() else int(spp or 4)
    # the sensors
    if not keep_sensors:
        for k, _ in sens:
            del P(0)[k]
    s_new = _graft(st, cfg, sensor)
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
    obj = _instantiate(path, cfg, st)
    if not isinstance(obj, mi.Scene):
        raise RendererError(f"scene {str(path)!r}: the root element is not a <scene>")
    return obj, settings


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


def _instantiate(path: Path, cfg: Any, st: Any) -> Any:
    """``transform_all`` + ``instantiate`` of a parsed scene, as ``mi.load_file`` does, with the scene's folder
    on the file resolver; Mitsuba's failure becomes one line naming the file."""
    mi = _mi()
    try:
        with _Resolver(path.parent):
            mi.parser.transform_all(cfg, st)
            return mi.parser.instantiate(cfg, st)
    except RuntimeError as e:
        raise RendererError(f"scene {str(path)!r}: Mitsuba cannot load it: {_clean(e)}") from None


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
    cfg, st = _parse(path, params)
    sens = _sensor_nodes(st)
    if not sens:
        raise RendererError(f"scene {path.name!r} has no <sensor>: a camera kind needs the scene's sensor to "
                            "place it; give a camera file (see `lincam camera`)")
    _check_index(path, len(sens), sensor_index)
    typ = st.nodes[sens[sensor_index][1]].props.plugin_name()
    if typ not in LINEAR_SOURCES:
        raise RendererError(f"sensor {sensor_index} of {path.name!r} is a {typ!r} sensor, which has no linear "
                            f"camera equivalent (a camera kind can be matched to: {', '.join(LINEAR_SOURCES)}); "
                            "give a camera file instead")
    for k, i in sens:  # keep the chosen sensor only
        if i != sens[sensor_index][1]:
            del st.nodes[0].props[k]
    sc = _instantiate(path, cfg, st)
    sensor = sc.sensors()[0]
    size = sensor.film().size()
    W, H = int(size[0]), int(size[1])
    params_t = mi.traverse(sensor)
    near = float(params_t["near_clip"]) if "near_clip" in params_t else 0.0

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
    if typ == "orthographic":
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
                      depth=depth, extent=extent, bbox=(lo, hi), mirrored=mirrored)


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
    _, st = _parse(path, params)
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
    out["spp"] = int((out["sampler"] or {}).get("sample_count", 4))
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
