"""The ``linear`` sensor plugin: any admissible map through a retina frame; its dict builder and mover."""

from __future__ import annotations

import math
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from cameras import CameraError, LinearCamera

from ..defaults import DEFAULT_SAMPLER
from .rayfield import RayFieldSensor

__all__ = ["LinearSensor", "PropertyError", "format_map", "parse_map", "sensor_dict", "set_camera"]


class PropertyError(ValueError):
    """A sensor property is missing, malformed or inconsistent (the message names it)."""


def _prop(props: mi.Properties, name: str, default: Any = None) -> Any:
    return props.get(name, default) if name in props else default


def _vec3(props: mi.Properties, name: str, default: Any = None) -> np.ndarray | None:
    if name not in props:
        if default is None:
            return None
        return np.asarray(default, dtype=np.float64)
    v = props.get(name)
    try:
        arr = np.array([float(v[i]) for i in range(3)], dtype=np.float64)
    except (TypeError, IndexError, ValueError):
        raise PropertyError(f"property `{name}`: expected a point or vector of 3 numbers, got {v!r}") from None
    if not np.all(np.isfinite(arr)):
        raise PropertyError(f"property `{name}`: expected finite numbers, got {arr.tolist()}")
    return arr


def _float(props: mi.Properties, name: str, default: float | None) -> float | None:
    if name not in props:
        return default
    v = props.get(name)
    try:
        return float(v)
    except (TypeError, ValueError):
        raise PropertyError(f"property `{name}`: expected a number, got {v!r}") from None


def parse_map(text: Any) -> np.ndarray:
    """Parse the ``map`` property: 16 numbers (row-major), separated by spaces and/or commas."""
    if not isinstance(text, str):
        raise PropertyError(f"property `map`: expected a string of 16 numbers, got {type(text).__name__}")
    parts = text.replace(",", " ").split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise PropertyError(f"property `map`: expected 16 numbers, got {text!r}") from None
    if len(vals) != 16:
        raise PropertyError(f"property `map`: expected 16 numbers (a row-major 4x4), got {len(vals)}")
    return np.array(vals, dtype=np.float64).reshape(4, 4)


def format_map(A: np.ndarray) -> str:
    """The ``map`` property text of a 4x4 matrix (row-major, full precision)."""
    return " ".join(repr(float(x)) for x in np.asarray(A, dtype=np.float64).ravel())


def _fl(v: Any) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=np.float64).ravel()]


def _mat(A: np.ndarray) -> mi.Matrix4f:
    return mi.Matrix4f([_fl(row) for row in np.asarray(A, dtype=np.float64)])


def _first(v: Any) -> float:
    """A single-value Dr.Jit array (or, in scalar variants, a plain float) as a float."""
    return float(v) if isinstance(v, (int, float)) else float(dr.ravel(v)[0])


def _np(v: Any) -> np.ndarray:
    return np.array(dr.detach(v), dtype=np.float64).ravel()


class LinearSensor(RayFieldSensor):
    """Linear camera sensor (``linear``): the rays of an admissible map through a retina frame.

    Each pixel's ray is ``y v Ay`` for the retina point ``y = o + px ex + py ey`` (Batog, Goaoc and Ponce,
    Eq. 3), directed away from the retina on the side of ``ex x ey``. The pixel coordinates are those
    of the full film (crop windows select a part of it), so ``cameras.LinearCamera.project`` gives the
    film position of any scene point.

    .. list-table::
       :header-rows: 1

       * - Parameter
         - Type
         - Description
         - Flags
       * - map
         - string
         - Admissible 4x4 map, 16 numbers row-major, local (camera) coordinates, w last. Required.
         - exposed (``Matrix4f``)
       * - retina_origin
         - point
         - Local position of the film's top-left corner. Required.
         - exposed, differentiable
       * - retina_ex, retina_ey
         - vector
         - Local step of one pixel along a row / down a column, for the film's full size. Required.
         - exposed, differentiable
       * - near_clip
         - float
         - Ray start, as a distance along the ray from the retina (default: 0).
         - exposed
       * - far_clip
         - float
         - Ray end, distance along the ray from the retina (default: infinite).
         - exposed
       * - clip_depth
         - boolean
         - ``near_clip`` and ``far_clip`` are depths: distances from the retina's plane along its normal
           (planes parallel to the retina, as Mitsuba's ``perspective`` clips), not along each ray (default:
           false).
         -
       * - to_world
         - transform
         - Placed on top of the camera's local frame (default: identity).
         - exposed
       * - film, sampler
         - objects
         - As for every Mitsuba sensor.
         -

    Light tracing (``ptracer``) works: :meth:`sample_direction` projects the reference point with the
    closed-form direct projection and returns the exact importance ``|det J_perp|`` (docs/camera-model.md, section 8).

    Examples
    --------
    .. code-block:: python

        import mitsuba as mi, renderer
        mi.set_variant("llvm_ad_rgb"); renderer.register()
        sensor = mi.load_dict({
            "type": "linear",
            "map": "0 0 0 0  0 0 0 0  0 0 1 0  0 0 0 1",   # slits: x = y = 0 ... see cameras.two_slit
            "retina_origin": [-1, 0.75, 0], "retina_ex": [2 / 64, 0, 0], "retina_ey": [0, -1.5 / 48, 0],
            "film": {"type": "hdrfilm", "width": 64, "height": 48},
        })
    """

    #: The keys of :func:`mitsuba.traverse` (tested to equal the documented table).
    PARAMETERS = ("map", "retina_origin", "retina_ex", "retina_ey", "near_clip", "far_clip", "to_world")

    def __init__(self, props: mi.Properties) -> None:
        mi.Sensor.__init__(self, props)
        self.m_needs_sample_3 = False
        size = self.film().size()
        self._width, self._height = int(size[0]), int(size[1])
        try:
            cam = self._camera_from_props(props)
        except CameraError as e:
            raise PropertyError(f"{self.PLUGIN_NAME}: {e}") from None
        near = _float(props, "near_clip", 0.0)
        far = _float(props, "far_clip", math.inf)
        if not (near >= 0 and math.isfinite(near)):
            raise PropertyError(f"property `near_clip`: expected a finite number >= 0, got {near!r}")
        if not far > near:
            raise PropertyError(f"property `far_clip`: expected a number > near_clip ({near}), got {far!r}")
        self.m_near_clip = mi.Float(near)
        self.m_near = self.m_near_clip  # the start distance of RayFieldSensor
        self.m_far_clip = mi.Float(far if math.isfinite(far) else 3.4e38)
        self._clip_depth = bool(props.get("clip_depth", False)) if "clip_depth" in props else False
        self._set_camera(cam, reset_frame=True)

    PLUGIN_NAME = "linear"

    # ------------------------------------------------------------------ construction
    def _camera_from_props(self, props: mi.Properties) -> LinearCamera:
        for name in ("map", "retina_origin", "retina_ex", "retina_ey"):
            if name not in props:
                raise PropertyError(f"linear: missing required property `{name}`")
        A = parse_map(props.get("map"))
        return LinearCamera(A, _vec3(props, "retina_origin"), _vec3(props, "retina_ex"),
                            _vec3(props, "retina_ey"), self._width, self._height)

    @property
    def camera(self) -> LinearCamera:
        """The camera in local coordinates (apply ``to_world`` for the world)."""
        return self._camera

    def world_camera(self) -> LinearCamera:
        """The camera in world coordinates (``to_world`` applied)."""
        T = np.array(self.m_to_world.matrix, dtype=np.float64).reshape(4, 4)
        if np.allclose(T, np.eye(4)):
            return self._camera
        return self._camera.transformed(T)

    def _set_camera(self, cam: LinearCamera, reset_frame: bool) -> None:
        self._camera = cam
        if reset_frame:
            self.m_o = mi.Point3f(*_fl(cam.retina_origin))
            self.m_ex = mi.Vector3f(*_fl(cam.ex))
            self.m_ey = mi.Vector3f(*_fl(cam.ey))
            M = cam.map
            self.m_map = _mat(np.ldexp(M, -int(np.frexp(np.max(np.abs(M)))[1])))  # sA: same camera, no overflow
        self._update()

    def _update(self) -> None:
        """Refresh the derived, non-differentiable arrays from ``self._camera`` (kept opaque).

        Every kernel quantity is that of the camera in its retina frame ``F`` (``LinearCamera.retina_frame``:
        origin at the retina's centre, unit length its size), computed in float64; the rays are placed by
        ``m_frame_to_world = to_world F`` (multiplied in float64, rounded to float32 once). So the float32
        kernel only rounds quantities of the retina's own size, and the world position last (``T @ p``).
        """
        cam = self._camera
        F = cam.retina_frame
        Fi = np.eye(4)
        Fi[:3, :3] = np.linalg.inv(F[:3, :3])
        Fi[:3, 3] = -Fi[:3, :3] @ F[:3, 3]
        loc = cam.transformed(Fi)  # retina centred at 0, size 1, normal +z
        A = loc.effective_map
        A = np.ldexp(A, -int(np.frexp(np.max(np.abs(A)))[1]))  # sA is the same camera: entries in [-1, 1]
        self.m_A = _mat(A)
        R = loc.retina_plane
        L = np.array(loc._L)  # left inverse of the retina basis (3x4)
        Lg = np.vstack([L, np.zeros(4)])
        Lh = np.vstack([L @ A, np.zeros(4)])
        if loc.kind == "pinhole":
            C = loc.centre
            Lg = np.vstack([L @ ((R @ C) * np.eye(4) - np.outer(C, R)), np.zeros(4)])
            Lh = np.zeros((4, 4))
            ar, r = np.array([0.0, 0, 0, 1]), np.zeros(4)
        else:
            ar, r = A.T @ R, R
        self.m_Lg = _mat(Lg)
        self.m_Lh = _mat(Lh)
        self.m_ar = mi.Vector4f(*_fl(ar))
        self.m_r = mi.Vector4f(*_fl(r))
        self.m_n = mi.Vector3f(*_fl(loc.normal))
        self.m_lo = mi.Point3f(*_fl(loc.retina_origin))
        self.m_lex = mi.Vector3f(*_fl(loc.ex))
        self.m_ley = mi.Vector3f(*_fl(loc.ey))
        self.m_to_frame = _mat(Fi)  # sensor-local -> retina frame (the gradients of m_o, m_ex, m_ey go through)
        T = np.array(self.m_to_world.matrix, dtype=np.float64).reshape(4, 4) @ F
        M, Mit = _mat(T), _mat(np.linalg.inv(T).T)
        dr.make_opaque(M, Mit)  # evaluated before the transform is built from them: never a kernel literal
        self.m_frame_to_world = mi.Transform4f(M, Mit)
        size = float(np.linalg.norm(F[:3, 0]))
        self.m_frame_size = mi.Float(size)
        self.m_near = mi.Float(_first(self.m_near_clip) / size)  # ray start in frame units
        crop_size = self.film().crop_size()
        crop_offset = self.film().crop_offset()
        self.m_crop_size = mi.Vector2f(float(crop_size[0]), float(crop_size[1]))
        self.m_crop_offset = mi.Vector2f(float(crop_offset[0]), float(crop_offset[1]))
        dr.make_opaque(self.m_o, self.m_ex, self.m_ey, self.m_A, self.m_Lg, self.m_Lh, self.m_ar, self.m_r,
                       self.m_n, self.m_near_clip, self.m_far_clip, self.m_crop_size, self.m_crop_offset,
                       self.m_map, self.m_lo, self.m_lex, self.m_ley, self.m_to_frame, self.m_frame_to_world,
                       self.m_frame_size, self.m_near)

    # ------------------------------------------------------------------ rays
    def _ray_transform(self) -> mi.Transform4f:
        """Retina frame -> world: the rays of :meth:`_ray` are in the retina frame."""
        return self.m_frame_to_world

    def _retina_point(self, px: mi.Float, py: mi.Float) -> mi.Point3f:
        """Retina point of film position (px, py), in the retina frame.

        The value is that of the float64-derived frame coordinates; when the retina parameters carry
        gradients, their (value-zero) differences from their detached selves are carried into the frame,
        so that derivatives with respect to ``retina_origin``, ``retina_ex`` and ``retina_ey`` are exact.
        """
        y = self.m_lo + self.m_lex * px + self.m_ley * py
        if dr.grad_enabled(self.m_o) or dr.grad_enabled(self.m_ex) or dr.grad_enabled(self.m_ey):
            G = self.m_to_frame
            dv = (self.m_o - dr.detach(self.m_o)) + (self.m_ex - dr.detach(self.m_ex)) * px \
                + (self.m_ey - dr.detach(self.m_ey)) * py
            y = y + mi.Vector3f(G[0, 0] * dv.x + G[0, 1] * dv.y + G[0, 2] * dv.z,
                                G[1, 0] * dv.x + G[1, 1] * dv.y + G[1, 2] * dv.z,
                                G[2, 0] * dv.x + G[2, 1] * dv.y + G[2, 2] * dv.z)
        return mi.Point3f(y)

    def _local_ray(self, px: mi.Float, py: mi.Float) -> tuple[mi.Point3f, mi.Vector3f]:
        """Ray of film position (px, py) in the retina frame: ``y`` and the direction of ``y v Ay``."""
        y = self._retina_point(px, py)
        A = self.m_A
        zx = A[0, 0] * y.x + A[0, 1] * y.y + A[0, 2] * y.z + A[0, 3]
        zy = A[1, 0] * y.x + A[1, 1] * y.y + A[1, 2] * y.z + A[1, 3]
        zz = A[2, 0] * y.x + A[2, 1] * y.y + A[2, 2] * y.z + A[2, 3]
        zw = A[3, 0] * y.x + A[3, 1] * y.y + A[3, 2] * y.z + A[3, 3]
        d = mi.Vector3f(zx - zw * y.x, zy - zw * y.y, zz - zw * y.z)
        side = dr.dot(d, self.m_n)
        d = dr.normalize(d) * dr.select(side < 0, -1.0, 1.0)
        return y, d

    def _ray(self, px: mi.Float, py: mi.Float) -> tuple[mi.Point3f, mi.Vector3f]:
        return self._local_ray(px, py)

    def _maxt(self) -> mi.Float:
        return self.m_far_clip - self.m_near_clip

    def _clip(self, d: mi.Vector3f) -> tuple[mi.Float, mi.Float]:
        if not self._clip_depth:
            return self.m_near, self._maxt()
        c = dr.dot(d, self.m_n)  # > 0: the rays leave the retina on its normal's side
        inv = dr.select(c > 0, dr.rcp(c), 3.4e38)
        return self.m_near * inv, dr.minimum((self.m_far_clip - self.m_near_clip) * inv, 3.4e38)

    # ------------------------------------------------------------------ light tracing
    def _project_local(self, x: mi.Point3f) -> tuple[mi.Float, mi.Float, mi.Float, mi.Vector3f, mi.Vector3f]:
        """Film pixel (px, py), u2, and the gradients of px and py w.r.t. the local point."""
        X = mi.Vector4f(x.x, x.y, x.z, 1.0)
        Lg, Lh, ar, r = self.m_Lg, self.m_Lh, self.m_ar, self.m_r
        g = [Lg[k, 0] * X.x + Lg[k, 1] * X.y + Lg[k, 2] * X.z + Lg[k, 3] for k in range(3)]
        h = [Lh[k, 0] * X.x + Lh[k, 1] * X.y + Lh[k, 2] * X.z + Lh[k, 3] for k in range(3)]
        a = dr.dot(ar, X)
        b = dr.dot(r, X)
        u = [a * g[k] - b * h[k] for k in range(3)]
        ar3 = mi.Vector3f(ar.x, ar.y, ar.z)
        r3 = mi.Vector3f(r.x, r.y, r.z)
        du = [a * mi.Vector3f(Lg[k, 0], Lg[k, 1], Lg[k, 2]) + g[k] * ar3
              - b * mi.Vector3f(Lh[k, 0], Lh[k, 1], Lh[k, 2]) - h[k] * r3 for k in range(3)]
        inv = dr.rcp(u[2])
        px = u[0] * inv
        py = u[1] * inv
        gpx = (du[0] - px * du[2]) * inv
        gpy = (du[1] - py * du[2]) * inv
        return px, py, u[2], gpx, gpy

    def sample_direction(self, it: mi.Interaction3f, sample: mi.Point2f,
                         active: mi.Bool = True) -> tuple[mi.DirectionSample3f, mi.Spectrum]:
        """Connect a scene point to the sensor: its unique ray, film position and importance.

        ``ds.uv`` is the crop-relative film position of ``pi_d(x)``; ``ds.p`` the retina point, ``ds.d``
        from the point towards it. The weight is ``|det J_perp(x)| / (crop_w crop_h)``: the Jacobian of the
        film position restricted to the plane through ``x`` normal to the ray (docs/camera-model.md, section 8).
        Zero behind the retina, before ``near_clip``, beyond ``far_clip`` or outside the crop window.
        """
        T = self.m_frame_to_world
        Tinv = T.inverse()
        x = Tinv @ it.p  # retina frame
        px, py, _, gpx, gpy = self._project_local(x)
        y = self._retina_point(px, py)
        ds = mi.DirectionSample3f()
        ds.p = T @ y
        v = ds.p - it.p
        dist = dr.norm(v)
        ds.d = v * dr.rcp(dist)
        ds.dist = dist
        ds.n = dr.normalize(T @ mi.Normal3f(self.m_n))
        ds.time = it.time
        ds.delta = True
        ds.uv = mi.Point2f(px - self.m_crop_offset.x, py - self.m_crop_offset.y)
        local_dist = (dr.dot(x - y, self.m_n) if self._clip_depth else dr.norm(y - x)) * self.m_frame_size
        ok = active & (dr.dot(x - self.m_lo, self.m_n) > 0)
        ok &= (local_dist >= self.m_near_clip) & (local_dist <= self.m_far_clip)
        ok &= (ds.uv.x >= 0) & (ds.uv.x <= self.m_crop_size.x) & (ds.uv.y >= 0) & (ds.uv.y <= self.m_crop_size.y)
        ok &= dr.isfinite(px) & dr.isfinite(py)
        # world-space gradients (normals transform with the inverse transpose)
        gx = T @ mi.Normal3f(gpx)
        gy = T @ mi.Normal3f(gpy)
        t1, t2 = mi.coordinate_system(-ds.d)
        det = dr.dot(gx, t1) * dr.dot(gy, t2) - dr.dot(gx, t2) * dr.dot(gy, t1)
        weight = dr.abs(det) / (self.m_crop_size.x * self.m_crop_size.y)
        ds.pdf = dr.select(ok, 1.0, 0.0)
        return ds, mi.Spectrum(dr.select(ok, weight, 0.0))

    def pdf_direction(self, it: mi.Interaction3f, ds: mi.DirectionSample3f, active: mi.Bool = True) -> mi.Float:
        """Zero: the sensor is a delta in position and direction for each scene point."""
        return mi.Float(0.0)

    def eval(self, si: mi.SurfaceInteraction3f, active: mi.Bool = True) -> mi.Spectrum:
        """Zero: a linear camera cannot be hit by a ray (its importance is a delta distribution)."""
        return mi.Spectrum(0.0)

    def bbox(self) -> mi.ScalarBoundingBox3f:
        """Bounding box of the retina rectangle (world)."""
        cam = self.world_camera()
        # in scalar variants the scalar types have no `Scalar` prefix
        bb = getattr(mi, "ScalarBoundingBox3f", mi.BoundingBox3f)()
        point = getattr(mi, "ScalarPoint3f", mi.Point3f)
        for px, py in ((0, 0), (cam.width, 0), (0, cam.height), (cam.width, cam.height)):
            bb.expand(point(*cam.retina_points(np.array([[px, py]], dtype=float))[0]))
        return bb

    # ------------------------------------------------------------------ parameters
    def traverse(self, callback: mi.TraversalCallback) -> None:
        """Expose the documented parameters (``PARAMETERS``)."""
        mi.Sensor.traverse(self, callback)
        callback.put("map", self.m_map, mi.ParamFlags.NonDifferentiable)
        callback.put("retina_origin", self.m_o, mi.ParamFlags.Differentiable)
        callback.put("retina_ex", self.m_ex, mi.ParamFlags.Differentiable)
        callback.put("retina_ey", self.m_ey, mi.ParamFlags.Differentiable)
        callback.put("near_clip", self.m_near_clip, mi.ParamFlags.NonDifferentiable)
        callback.put("far_clip", self.m_far_clip, mi.ParamFlags.NonDifferentiable)
        callback.put("to_world", self.m_to_world, mi.ParamFlags.NonDifferentiable)

    def parameters_changed(self, keys: list[str]) -> None:
        """Re-validate the camera and refresh the derived arrays; the kernel is reused (opaque values)."""
        if getattr(self, "_in_base_call", False):
            # nanobind routes the base call below back into this override once; pass it on to C++
            mi.Sensor.parameters_changed(self, keys)
            return
        pending, self._next_camera = getattr(self, "_next_camera", None), None
        self._in_base_call = True
        try:
            mi.Sensor.parameters_changed(self, keys)
        finally:
            self._in_base_call = False

        def changed(name: str) -> bool:
            return not keys or any(k == name or k.endswith("." + name) for k in keys)

        if pending is not None:  # `set_camera`: the float64 camera whose float32 rounding was just written
            self._set_camera(pending, reset_frame=False)
            return
        # what did not change keeps its float64 value (the float32 parameter is only its rounding)
        old = self._camera
        A = np.array(dr.detach(self.m_map), dtype=np.float64).reshape(4, 4) if changed("map") else old.map
        o = _np(self.m_o) if changed("retina_origin") else old.retina_origin
        ex = _np(self.m_ex) if changed("retina_ex") else old.ex
        ey = _np(self.m_ey) if changed("retina_ey") else old.ey
        try:  # a map read back from its float32 parameter carries float32 rounding
            cam = LinearCamera(A, o, ex, ey, self._width, self._height, map_eps=2.0 ** -24 if changed("map") else None)
        except CameraError as e:
            raise PropertyError(f"{self.PLUGIN_NAME}: parameters {sorted(keys)} give an invalid camera: {e}") \
                from None
        self._set_camera(cam, reset_frame=False)

    def to_string(self) -> str:
        cam = self._camera
        return (f"{type(self).__name__}[\n  type = {cam.type},\n  map = {format_map(cam.map)},\n"
                f"  retina_origin = {cam.retina_origin.tolist()},\n  retina_ex = {cam.ex.tolist()},\n"
                f"  retina_ey = {cam.ey.tolist()},\n  near_clip = {_first(self.m_near_clip)},\n"
                f"  far_clip = {_first(self.m_far_clip)},\n"
                f"  to_world = {np.array(self.m_to_world.matrix).reshape(4, 4).tolist()},\n"
                f"  film = {self.film()},\n  sampler = {self.sampler()}\n]")


def sensor_dict(camera: LinearCamera, *, spp: int = 16, seed: int = 0, film: dict | None = None,
                sampler: str = DEFAULT_SAMPLER, near_clip: float = 0.0, far_clip: float | None = None,
                crop: tuple[int, int, int, int] | None = None, pixel_format: str = "rgb",
                rfilter: dict | None = None) -> dict[str, Any]:
    """A ``mi.load_dict`` dict of the ``linear`` sensor for a (world-coordinate) camera.

    ``crop`` is ``(offset_x, offset_y, width, height)`` in pixels of the full film.
    """
    f = {"type": "hdrfilm", "width": camera.width, "height": camera.height, "pixel_format": pixel_format,
         "component_format": "float32"}
    if rfilter is not None:
        f["rfilter"] = rfilter
    if crop is not None:
        f.update(crop_offset_x=int(crop[0]), crop_offset_y=int(crop[1]), crop_width=int(crop[2]),
                 crop_height=int(crop[3]))
    if film:
        f.update(film)
    d = {"type": "linear", "map": format_map(camera.map), "retina_origin": camera.retina_origin.tolist(),
         "retina_ex": camera.ex.tolist(), "retina_ey": camera.ey.tolist(), "near_clip": float(near_clip),
         "film": f, "sampler": {"type": sampler, "sample_count": int(spp), "seed": int(seed)}}
    if far_clip is not None:
        d["far_clip"] = float(far_clip)
    return d


def _param_value(current: Any, value: Any) -> Any:
    """``value`` (as written in a :func:`sensor_dict`) converted to the type of the traversed parameter."""
    if isinstance(value, str):  # the map
        value = parse_map(value)
    elif hasattr(value, "matrix"):  # a transform
        return type(current)(dr.opaque(mi.Matrix4f, np.array(value.matrix, dtype=np.float64).reshape(4, 4).tolist()))
    # opaque from the start: a literal would put the camera's numbers into the kernel that evaluates it
    return dr.opaque(type(current), np.asarray(value, dtype=np.float64).tolist())


def set_camera(sensor: mi.Sensor, camera: LinearCamera) -> None:
    """Move a ``linear`` sensor to ``camera`` through its :func:`mitsuba.traverse` parameters.

    The camera parameters are opaque Dr.Jit values, so the next render reuses the compiled kernel
    (loading a second scene for the new camera costs a scene load and, while the first scene is
    alive, a compilation: see ``docs/kernel-reuse.md``). The film size must stay the same.

    Parameters
    ----------
    sensor : mitsuba.Sensor
        A sensor of plugin ``linear`` (e.g. ``scene.sensors()[0]`` of a scene made by
        :func:`renderer.pipeline.render.load_scene`).
    camera : LinearCamera
        The new camera, in world coordinates, of the sensor's film size.
    """
    if getattr(sensor, "PLUGIN_NAME", None) != "linear":  # the classes are assembled per variant
        raise TypeError(f"`sensor`: expected a sensor of plugin `linear`, got {type(sensor).__name__} "
                        f"({getattr(sensor, 'PLUGIN_NAME', 'not a lincam plugin')})")
    size = (sensor._width, sensor._height)
    if (camera.width, camera.height) != size:
        raise ValueError(f"`camera`: expected the sensor's film size {size[0]}x{size[1]}, "
                         f"got {camera.width}x{camera.height}")
    params = mi.traverse(sensor)
    d = sensor_dict(camera)
    d.setdefault("to_world", mi.ScalarTransform4f())
    for key in ("map", "retina_origin", "retina_ex", "retina_ey", "to_world"):
        if key in d:
            params[key] = _param_value(params[key], d[key])
    sensor._next_camera = camera  # the kernel's quantities come from the float64 camera, not its float32 rounding
    params.update()
