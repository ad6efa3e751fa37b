"""Typed sensor plugins (``two_slit``, ``pushbroom``, ``pencil``, ``oblique``, ``linear_pinhole``,
``linear_orthographic``): geometric parameters in the camera's local frame, cast through :class:`LinearSensor`."""

from __future__ import annotations

import math
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
from cameras import CameraError, LinearCamera

from .linear import LinearSensor, PropertyError, _fl, _float, _np, _prop, _vec3

__all__ = ["ObliqueSensor", "OrthographicSensor", "PencilSensor", "PinholeSensor", "PushbroomSensor", "TwoSlitSensor"]


def _retina_local(width: int, height: int, retina_width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Retina in the local plane z = 0, centred, looking along +z; image left = +x, top = +y (Mitsuba)."""
    if not (retina_width > 0 and math.isfinite(retina_width)):
        raise PropertyError(f"property `retina_width`: expected a positive number, got {retina_width!r}")
    s = retina_width / width
    ex = np.array([-s, 0.0, 0.0])
    ey = np.array([0.0, -s, 0.0])
    o = -0.5 * width * ex - 0.5 * height * ey
    return o, ex, ey


class _TypedSensor(LinearSensor):
    """Typed sensors: geometric parameters in the local frame (retina z = 0, looking along +z)."""

    GEOMETRY: tuple[str, ...] = ()

    def _camera_from_props(self, props: mi.Properties) -> LinearCamera:
        self._geom = self._read_geometry(props)
        return self._build()

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _build(self) -> LinearCamera:  # pragma: no cover - abstract
        raise NotImplementedError

    def traverse(self, callback: mi.TraversalCallback) -> None:
        """The generic parameters plus the typed geometry (``GEOMETRY``)."""
        LinearSensor.traverse(self, callback)
        for name in self.GEOMETRY:
            callback.put(name, getattr(self, f"m_{name}"), mi.ParamFlags.NonDifferentiable)

    def _store_geometry(self) -> None:
        for name, value in self._geom.items():
            if np.ndim(value) == 0:
                setattr(self, f"m_{name}", mi.Float(float(value)))
            else:
                setattr(self, f"m_{name}", mi.Vector3f(*_fl(np.asarray(value, dtype=float))))

    def _set_camera(self, cam: LinearCamera, reset_frame: bool) -> None:
        if reset_frame:
            self._store_geometry()
        LinearSensor._set_camera(self, cam, reset_frame)

    def parameters_changed(self, keys: list[str]) -> None:
        """Geometry keys rebuild the camera from the typed parameters; others act as for ``linear``."""
        if any(k in self.GEOMETRY for k in keys):
            for name in self.GEOMETRY:
                v = _np(getattr(self, f"m_{name}"))
                self._geom[name] = float(v[0]) if np.ndim(self._geom[name]) == 0 else v
            try:
                cam = self._build()
            except CameraError as e:
                raise PropertyError(f"{self.PLUGIN_NAME}: parameters {sorted(keys)} give an invalid camera: "
                                    f"{e}") from None
            mi.Sensor.parameters_changed(self, keys)
            self._set_camera(cam, reset_frame=True)
            return
        LinearSensor.parameters_changed(self, keys)

    def _retina(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _retina_local(self._width, self._height, self._geom["retina_width"])


_TYPED_DOC = """
    The retina is the local plane z = 0, ``retina_width`` wide and centred on the origin; rays leave it
    along +z (image left = +x, top = +y, as for Mitsuba's ``perspective``). Place it with ``to_world``.
    Every parameter below is exposed to :func:`mitsuba.traverse` (non-differentiable; changing one
    rebuilds the camera without recompiling), as are those of ``linear`` (``map``, ``retina_*``, ...).
"""


class TwoSlitSensor(_TypedSensor):
    """Two-slit (crossed-slits) sensor ``two_slit``: every ray meets both slits (``cameras.two_slit``).

    ============== ====== ==================================================================
    Parameter      Type   Description
    ============== ====== ==================================================================
    slit1_point    point  A point of the first slit (default: (0, 0, -1))
    slit1_dir      vector Direction of the first slit (default: (0, 1, 0), vertical)
    slit2_point    point  A point of the second slit (default: (0, 0, -2))
    slit2_dir      vector Direction of the second slit (default: (1, 0, 0), horizontal)
    retina_width   float  Retina width in local units (default: 2)
    near_clip,     float  As for ``linear``
    far_clip
    ============== ====== ==================================================================

    Example: ``mi.load_dict({"type": "two_slit", "slit1_point": [0, 0, -1], "slit2_point": [0, 0, -3]})``.
    """

    PLUGIN_NAME = "two_slit"
    GEOMETRY = ("slit1_point", "slit1_dir", "slit2_point", "slit2_dir", "retina_width")

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:
        return {"slit1_point": _vec3(props, "slit1_point", (0, 0, -1.0)),
                "slit1_dir": _vec3(props, "slit1_dir", (0, 1.0, 0)),
                "slit2_point": _vec3(props, "slit2_point", (0, 0, -2.0)),
                "slit2_dir": _vec3(props, "slit2_dir", (1.0, 0, 0)),
                "retina_width": _float(props, "retina_width", 2.0)}

    def _build(self) -> LinearCamera:
        g = self._geom
        return cameras.two_slit((g["slit1_point"], g["slit1_dir"]), (g["slit2_point"], g["slit2_dir"]),
                                retina=self._retina(), width=self._width, height=self._height)


class PushbroomSensor(_TypedSensor):
    """Pushbroom sensor ``pushbroom``: rays meet the slit and are parallel to planes (``cameras.pushbroom``).

    ============== ====== ==================================================================
    Parameter      Type   Description
    ============== ====== ==================================================================
    slit_point     point  A point of the slit, the sensor's path (default: (0, 0, -1))
    slit_dir       vector Slit direction (default: (1, 0, 0): orthographic along x)
    plane_normal   vector Normal of the ray planes (default: the slit direction)
    retina_width   float  Retina width in local units (default: 2)
    ============== ====== ==================================================================
    """

    PLUGIN_NAME = "pushbroom"
    GEOMETRY = ("slit_point", "slit_dir", "plane_normal", "retina_width")

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:
        d = _vec3(props, "slit_dir", (1.0, 0, 0))
        return {"slit_point": _vec3(props, "slit_point", (0, 0, -1.0)), "slit_dir": d,
                "plane_normal": _vec3(props, "plane_normal", d), "retina_width": _float(props, "retina_width", 2.0)}

    def _build(self) -> LinearCamera:
        g = self._geom
        return cameras.pushbroom((g["slit_point"], g["slit_dir"]), plane_normal=g["plane_normal"],
                                 retina=self._retina(), width=self._width, height=self._height)


class PencilSensor(_TypedSensor):
    """Pencil sensor ``pencil``: rays meet the axis in planes turning along it (``cameras.pencil``).

    =============== ====== =================================================================
    Parameter       Type   Description
    =============== ====== =================================================================
    axis_point      point  A point of the axis (default: (0, 0, -1))
    axis_dir        vector Axis direction (default: (1, 0, 0))
    plane_direction vector Direction in the ray plane through ``axis_point`` (default: (0, 0, 1))
    twist           float  Turn rate of the ray planes along the axis, 1/unit (default: 0.5)
    retina_width    float  Retina width in local units (default: 2)
    =============== ====== =================================================================
    """

    PLUGIN_NAME = "pencil"
    GEOMETRY = ("axis_point", "axis_dir", "plane_direction", "twist", "retina_width")

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:
        return {"axis_point": _vec3(props, "axis_point", (0, 0, -1.0)),
                "axis_dir": _vec3(props, "axis_dir", (1.0, 0, 0)),
                "plane_direction": _vec3(props, "plane_direction", (0, 0, 1.0)),
                "twist": _float(props, "twist", 0.5), "retina_width": _float(props, "retina_width", 2.0)}

    def _build(self) -> LinearCamera:
        g = self._geom
        return cameras.pencil((g["axis_point"], g["axis_dir"]), plane_direction=g["plane_direction"],
                              twist=g["twist"], retina=self._retina(), width=self._width, height=self._height)


class ObliqueSensor(_TypedSensor):
    """Oblique sensor ``oblique``: no two rays meet; a linear twist about an axis (``cameras.oblique``).

    ============== ====== ==================================================================
    Parameter      Type   Description
    ============== ====== ==================================================================
    axis_point     point  A point of the twist axis (default: (0, 0, 0))
    axis_dir       vector Axis direction (default: (0, 0, 1), the viewing direction)
    twist          float  Twist rate (default: 0.3)
    retina_width   float  Retina width in local units (default: 2)
    ============== ====== ==================================================================
    """

    PLUGIN_NAME = "oblique"
    GEOMETRY = ("axis_point", "axis_dir", "twist", "retina_width")

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:
        return {"axis_point": _vec3(props, "axis_point", (0, 0, 0.0)),
                "axis_dir": _vec3(props, "axis_dir", (0, 0, 1.0)),
                "twist": _float(props, "twist", 0.3), "retina_width": _float(props, "retina_width", 2.0)}

    def _build(self) -> LinearCamera:
        g = self._geom
        return cameras.oblique(g["axis_point"], g["axis_dir"], twist=g["twist"], retina=self._retina(),
                               width=self._width, height=self._height)


class PinholeSensor(_TypedSensor):
    """Pinhole sensor ``linear_pinhole``: Mitsuba's ``perspective`` rebuilt as a linear camera.

    =============== ====== ==================================================================
    Parameter       Type   Description
    =============== ====== ==================================================================
    fov             float  Field of view in degrees (default: 40)
    fov_axis        string x, y, diagonal, smaller or larger (default: x)
    retina_distance float  Centre-to-retina distance (default: 0.01, Mitsuba's near clip)
    =============== ====== ==================================================================

    The centre is the local origin; the retina lies at z = ``retina_distance``. Same rays, same
    random numbers and so the same image as ``perspective`` with the same ``to_world`` and ``fov``.
    """

    PLUGIN_NAME = "linear_pinhole"
    GEOMETRY = ("fov", "retina_distance")

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:
        self._fov_axis = str(_prop(props, "fov_axis", "x"))
        return {"fov": _float(props, "fov", 40.0), "retina_distance": _float(props, "retina_distance", 0.01)}

    def _build(self) -> LinearCamera:
        g = self._geom
        return cameras.from_perspective(np.eye(4), g["fov"], self._width, self._height, fov_axis=self._fov_axis,
                                        near_clip=g["retina_distance"])


class OrthographicSensor(_TypedSensor):
    """Orthographic sensor ``linear_orthographic``: parallel rays (``cameras.orthographic``).

    ============== ====== ==================================================================
    Parameter      Type   Description
    ============== ====== ==================================================================
    direction      vector Ray direction (default: (0, 0, 1)); oblique projections allowed
    retina_width   float  Retina width in local units (default: 2)
    ============== ====== ==================================================================
    """

    PLUGIN_NAME = "linear_orthographic"
    GEOMETRY = ("direction", "retina_width")

    def _read_geometry(self, props: mi.Properties) -> dict[str, Any]:
        return {"direction": _vec3(props, "direction", (0, 0, 1.0)), "retina_width": _float(props, "retina_width",
                                                                                               2.0)}

    def _build(self) -> LinearCamera:
        g = self._geom
        return cameras.orthographic(g["direction"], retina=self._retina(), width=self._width, height=self._height)


for _cls in (TwoSlitSensor, PushbroomSensor, PencilSensor, ObliqueSensor, PinholeSensor, OrthographicSensor):
    _cls.__doc__ = (_cls.__doc__ or "") + _TYPED_DOC
