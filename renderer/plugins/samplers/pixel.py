"""The ``lincam_pixel`` sampler plugin: an independent sampler seeded per global pixel, so tiles stitch exactly.

Mitsuba's samplers number their random streams by position in the (crop) wavefront, so a crop window would
draw other random numbers than the same pixels of a full render. This sampler seeds every sample by its
*global* pixel and sample index (``sample_tea_32(seed, (y W + x) spp + s)``); for the full film that is the
seeding of Mitsuba's ``independent`` sampler. :mod:`renderer.pipeline.tiles` renders with it, and so does a
render in sample passes (:func:`renderer.pipeline.render.render`): with ``spp_total`` and a sample offset, pass
``k`` draws exactly the samples ``offset .. offset + spp - 1`` of every pixel of the one-pass render.
"""

from __future__ import annotations

from typing import Any

import drjit as dr
import mitsuba as mi

from ..base import variant_class

__all__ = ["PixelSampler", "register_samplers"]


class PixelSampler:
    """Independent sampler seeded per global pixel (``lincam_pixel``).

    ============== ======= ==================================================================
    Parameter      Type    Description
    ============== ======= ==================================================================
    sample_count   integer Samples per pixel
    seed           integer Base seed (``mi.render``'s seed is added)
    film_width     integer Width of the full film (not the crop)
    crop_x, crop_y integer Offset of the crop window being rendered (default 0)
    crop_w         integer Width of the crop window (default ``film_width``)
    spp_total      integer Samples per pixel of the whole render when it runs in passes
                           (default 0: this sampler's sample count, one pass)
    ============== ======= ==================================================================

    The sample index of sample ``s`` of pixel ``(x, y)`` is ``g = (y W + x) n + o + s`` with ``n`` =
    ``spp_total`` (or the sample count) and ``o`` the sample offset of the pass (:meth:`set_sample_offset`,
    an opaque Dr.Jit value: moving it does not compile a new kernel).
    """

    def __init__(self, props: mi.Properties) -> None:
        mi.Sampler.__init__(self, props)
        self._W = int(props.get("film_width", 0))
        self._ox = int(props.get("crop_x", 0))
        self._oy = int(props.get("crop_y", 0))
        self._cw = int(props.get("crop_w", self._W))
        self._base = int(props.get("seed", 0))
        self._stride = int(props.get("spp_total", 0))
        if self._W <= 0 or self._cw <= 0:
            raise ValueError("lincam_pixel: `film_width` and `crop_w` must be positive")
        if self._stride < 0:
            raise ValueError(f"lincam_pixel: `spp_total` must be >= 0, got {self._stride}")
        self._offset = dr.opaque(mi.UInt32, 0)
        self.rng = None

    def set_sample_offset(self, offset: int) -> None:
        """Start the next pass at sample ``offset`` of every pixel (of ``spp_total``)."""
        if not 0 <= int(offset) < max(self._stride, 1):
            raise ValueError(f"lincam_pixel: sample offset {offset} outside [0, spp_total = {self._stride})")
        self._offset = dr.opaque(mi.UInt32, int(offset))

    def seed(self, seed: Any, wavefront_size: int) -> None:
        mi.Sampler.seed(self, seed, wavefront_size)
        spp = self.sample_count()
        i = dr.arange(mi.UInt32, wavefront_size)
        pix = i // spp
        s = i - pix * spp
        ly = pix // self._cw
        lx = pix - ly * self._cw
        stride = self._stride or spp
        g = ((ly + self._oy) * self._W + (lx + self._ox)) * stride + self._offset + s
        v0, v1 = mi.sample_tea_32(mi.UInt32(seed) + self._base, g)
        self.rng = mi.PCG32(wavefront_size)
        self.rng.seed(mi.UInt64(v0), mi.UInt64(v1))  # per-lane state (the constructor would add arange)

    def next_1d(self, active: Any = True) -> mi.Float:
        return self.rng.next_float32(active)

    def next_2d(self, active: Any = True) -> mi.Point2f:
        a = self.rng.next_float32(active)
        b = self.rng.next_float32(active)
        return mi.Point2f(a, b)

    def schedule_state(self) -> None:
        dr.schedule(self.rng)

    def fork(self) -> Any:
        return self

    def clone(self) -> Any:
        return self

    def to_string(self) -> str:
        return f"PixelSampler[film_width = {self._W}, crop = ({self._ox}, {self._oy}, w {self._cw})]"


def register_samplers(variant: str | None = None) -> None:
    """Register ``lincam_pixel`` for the active variant."""
    if (variant or mi.variant()) is None:
        return
    cls = variant_class(PixelSampler, "Sampler")
    mi.register_sampler("lincam_pixel", lambda props: cls(props))
