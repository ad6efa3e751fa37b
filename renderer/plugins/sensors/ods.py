"""Omnidirectional stereo (ODS) panoramas: rays tangent to a viewing circle (`ods` sensor, direct projection)."""

from __future__ import annotations

import math
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from .rayfield import RayFieldSensor

__all__ = ["OdsSensor", "ods_project", "ods_rays", "ods_sensor_dict"]


def ods_rays(px: np.ndarray, width: int, height: int, radius: float, eye: str) -> tuple[np.ndarray, np.ndarray]:
    """Local ODS rays of continuous pixel coordinates (N, 2): origins on the viewing circle, unit directions.

    Column ``px`` is the azimuth ``phi = 2 pi px / W - pi`` (0 at the image centre = local +z, image left =
    +x as for Mitsuba's cameras), row ``py`` the elevation ``theta = pi / 2 - pi py / H``. The ray leaves the
    circle of ``radius`` tangentially: origin ``s r (cos phi, 0, -sin phi)`` with ``s = +1`` for the left
    eye and ``-1`` for the right, direction ``(cos theta sin phi, sin theta, cos theta cos phi)``.
    """
    p = np.asarray(px, dtype=np.float64)
    phi = 2 * math.pi * p[:, 0] / width - math.pi
    theta = math.pi / 2 - math.pi * p[:, 1] / height
    s = 1.0 if eye == "left" else -1.0
    o = s * radius * np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], axis=1)
    d = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta), np.cos(theta) * np.cos(phi)], axis=1)
    return o, d


def ods_project(points: np.ndarray, width: int, height: int, radius: float, eye: str) -> np.ndarray:
    """Closed-form direct projection of local points into an ODS eye: (N, 2) pixels, NaN inside the circle.

    With ``P = (rho sin a, y, rho cos a)``: ``phi = a - asin(s r / rho)`` and ``theta = atan2(y, sqrt(rho^2 -
    r^2))``. The row does not depend on the eye: ODS has no vertical disparity, except that points closer to
    the vertical axis than ``r`` (in particular near the poles) are seen by no ray.
    """
    P = np.asarray(points, dtype=np.float64)
    s = 1.0 if eye == "left" else -1.0
    rho = np.hypot(P[:, 0], P[:, 2])
    a = np.arctan2(P[:, 0], P[:, 2])
    with np.errstate(invalid="ignore"):
        phi = a - np.arcsin(s * radius / rho)
        theta = np.arctan2(P[:, 1], np.sqrt(rho * rho - radius * radius))
    phi = (phi + math.pi) % (2 * math.pi) - math.pi
    return np.stack([(phi + math.pi) * width / (2 * math.pi), (math.pi / 2 - theta) * height / math.pi], axis=1)


class OdsSensor(RayFieldSensor):
    """ODS panorama sensor (``ods``): one eye of a 360 x 180 degree omnidirectional stereo pair.

    ============== ========= ==================================================================
    Parameter      Type      Description
    ============== ========= ==================================================================
    radius         float     Viewing circle radius, half the interocular distance (default 0.032)
    eye            string    ``left`` or ``right`` (default ``left``)
    to_world       transform Circle centre and orientation (local +y up, +z the panorama's centre)
    ============== ========= ==================================================================

    Each image column is the set of rays tangent to the circle at one point: locally (over a narrow
    column strip) an oblique/General Linear Camera. See :func:`ods_rays` for the formulas.
    """

    def __init__(self, props: mi.Properties) -> None:
        mi.Sensor.__init__(self, props)
        self.m_needs_sample_3 = False
        self._radius = float(props.get("radius", 0.032))
        eye = str(props.get("eye", "left"))
        if eye not in ("left", "right"):
            raise ValueError(f"ods: property `eye`: expected 'left' or 'right', got {eye!r}")
        if not self._radius >= 0:
            raise ValueError(f"ods: property `radius`: expected a number >= 0, got {self._radius}")
        self._eye = eye
        self.m_radius = mi.Float(self._radius * (1.0 if eye == "left" else -1.0))
        self._init_film()
        dr.make_opaque(self.m_radius)

    def _ray(self, px: mi.Float, py: mi.Float) -> tuple[mi.Point3f, mi.Vector3f]:
        phi = px * (2 * math.pi / self._W) - math.pi
        theta = math.pi / 2 - py * (math.pi / self._H)
        sp, cp = dr.sincos(phi)
        st, ct = dr.sincos(theta)
        o = mi.Point3f(self.m_radius * cp, 0.0, -self.m_radius * sp)
        d = mi.Vector3f(ct * sp, st, ct * cp)
        return o, d

    def traverse(self, callback: mi.TraversalCallback) -> None:
        mi.Sensor.traverse(self, callback)
        callback.put("to_world", self.m_to_world, mi.ParamFlags.NonDifferentiable)

    def to_string(self) -> str:
        return f"OdsSensor[radius = {self._radius}, eye = {self._eye}, film = {self.film()}]"



def ods_sensor_dict(width: int, height: int, radius: float, eye: str, *, centre: Any = (0, 1.2, 2.0),
                    spp: int = 16, seed: int = 0) -> dict[str, Any]:
    """A ``mi.load_dict`` dict of one ODS eye centred at ``centre`` (local +z = world -z: facing the scene)."""
    T = mi.ScalarTransform4f().translate([float(c) for c in centre]).rotate([0, 1, 0], 180)
    return {"type": "ods", "radius": float(radius), "eye": eye, "to_world": T,
            "film": {"type": "hdrfilm", "width": int(width), "height": int(height), "component_format": "float32"},
            "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)}}
