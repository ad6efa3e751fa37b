"""The ray-field sensor base shared by lincam's Python sensors: a local ray per film position, sampled."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

__all__ = ["RayFieldSensor"]


class RayFieldSensor:
    """Mixin for sensors defined by a local ray field ``_ray(px, py) -> (origin, direction)`` in film pixels.

    Provides ``sample_ray``/``sample_ray_differential`` (one-pixel differentials, :meth:`_ray_transform`
    (``to_world`` by default) on top,
    ``m_near`` as the start distance, :meth:`_maxt` as the ray length) and the crop-window bookkeeping
    (:meth:`_init_film`).
    """

    def _maxt(self) -> mi.Float | None:
        """Ray length (None: unbounded)."""
        return None

    def _clip(self, d: mi.Vector3f) -> tuple[mi.Float, mi.Float | None]:
        """Start distance (frame units, along ``d``) and ray length (None: unbounded) of the ray of local
        direction ``d``: ``m_near`` and :meth:`_maxt` unless a sensor clips otherwise."""
        return self.m_near, self._maxt()

    def _ray_transform(self) -> mi.Transform4f:
        """The transform that places the rays of :meth:`_ray` in the world (default ``to_world``).

        A sensor may compute its rays in a frame of its own (e.g. at its retina, where float32 rounds only
        small coordinates) and return that frame's transform to the world here, multiplied in float64.
        """
        return self.m_to_world

    def _film_pixel(self, sample2: mi.Point2f) -> tuple[mi.Float, mi.Float]:
        return (self.m_crop_offset.x + sample2.x * self.m_crop_size.x,
                self.m_crop_offset.y + sample2.y * self.m_crop_size.y)

    def _init_film(self) -> None:
        size = self.film().size()
        self._W, self._H = int(size[0]), int(size[1])
        cs, co = self.film().crop_size(), self.film().crop_offset()
        self.m_crop_size = mi.Vector2f(float(cs[0]), float(cs[1]))
        self.m_crop_offset = mi.Vector2f(float(co[0]), float(co[1]))
        if not hasattr(self, "m_near"):
            self.m_near = mi.Float(0.0)
        dr.make_opaque(self.m_crop_size, self.m_crop_offset, self.m_near)

    def sample_ray_differential(self, time: mi.Float, sample1: mi.Float, sample2: mi.Point2f, sample3: mi.Point2f,
                                active: mi.Bool = True) -> tuple[mi.RayDifferential3f, mi.Spectrum]:
        """The ray of film position ``sample2`` (crop-relative) and its one-pixel neighbours."""
        wav, weight = self.sample_wavelengths(dr.zeros(mi.SurfaceInteraction3f), sample1, active)
        px, py = self._film_pixel(sample2)
        T = self._ray_transform()
        o, d = self._ray(px, py)
        ox, dx = self._ray(px + 1.0, py)
        oy, dy = self._ray(px, py + 1.0)
        near, maxt = self._clip(d)
        ray = mi.RayDifferential3f(T @ mi.Point3f(o + d * near), dr.normalize(T @ d), time, wav)
        if maxt is not None:
            ray.maxt = maxt
        ray.o_x, ray.d_x = T @ mi.Point3f(ox + dx * near), dr.normalize(T @ dx)
        ray.o_y, ray.d_y = T @ mi.Point3f(oy + dy * near), dr.normalize(T @ dy)
        ray.has_differentials = True
        return ray, weight

    def sample_ray(self, time: mi.Float, sample1: mi.Float, sample2: mi.Point2f, sample3: mi.Point2f,
                   active: mi.Bool = True) -> tuple[mi.Ray3f, mi.Spectrum]:
        """The ray of film position ``sample2``."""
        r, w = RayFieldSensor.sample_ray_differential(self, time, sample1, sample2, sample3, active)
        return mi.Ray3f(r), w
