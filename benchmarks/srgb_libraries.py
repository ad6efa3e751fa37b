"""lincam's 8-bit sRGB encoding (``renderer.pipeline.imageio.to_srgb8``) against the libraries that could replace it.

Run: ``.venv/bin/python benchmarks/srgb_libraries.py`` (a few seconds, one core).

Counts the 8-bit codes on which Mitsuba's ``Bitmap.convert(RGB, UInt8, srgb_gamma=True)`` and OpenImageIO's
``ImageBufAlgo.colorconvert("linear", "sRGB")`` differ from ``to_srgb8`` (the IEC 61966-2-1 curve in float64,
rounded to nearest), on 2^24 + 1 evenly spaced float32 values of [0, 1] and on 10^6 lognormal HDR values,
and prints what each makes of nan, +-inf, out-of-range values and the curve's knee (0.0031308, exactly
10.31 codes). Measured here (Mitsuba 3.9, OpenImageIO 3.2)::

    grid [0,1]: Mitsuba Bitmap.convert: 4025733 of 16777215 codes differ (23.9952 %), max |diff| 1
    grid [0,1]: OIIO colorconvert: 8647 of 16777215 codes differ (0.0515 %), max |diff| 1
    HDR lognormal: Mitsuba Bitmap.convert: 178397 of 999999 codes differ (17.8397 %), max |diff| 1
    HDR lognormal: OIIO colorconvert: 312 of 999999 codes differ (0.0312 %), max |diff| 1
    to_srgb8 [nan, inf, -inf], [-0.5, 1.5, 0.0031308]: [[0, 255, 0], [0, 255, 10]]
    Mitsuba  [nan, inf, -inf], [-0.5, 1.5, 0.0031308]: [[0, 0, 0], [0, 255, 11]]

Neither is bit-identical, so the datasets' PNGs would change; ``to_srgb8`` stays.
"""

from __future__ import annotations

import warnings

import mitsuba as mi
import numpy as np
import OpenImageIO as oiio

from renderer.pipeline.imageio import to_srgb8


def mitsuba_srgb8(img: np.ndarray) -> np.ndarray:
    """Mitsuba's conversion of an (H, W, 3) float32 linear image to 8-bit sRGB."""
    bmp = mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB)
    return np.array(bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True))


def oiio_srgb8(img: np.ndarray) -> np.ndarray:
    """OpenImageIO's conversion of an (H, W, 3) float32 linear image to 8-bit sRGB."""
    out = oiio.ImageBufAlgo.colorconvert(oiio.ImageBuf(np.ascontiguousarray(img, dtype=np.float32)), "linear", "sRGB")
    return out.get_pixels(oiio.UINT8)


def main() -> None:
    mi.set_variant("scalar_rgb")
    grid = np.linspace(0, 1, 2**24 + 1, dtype=np.float64).astype(np.float32)
    hdr = np.random.default_rng(0).lognormal(-1, 1.5, 10**6).astype(np.float32)
    for name, v in (("grid [0,1]", grid), ("HDR lognormal", hdr)):
        img = v[: v.size - v.size % 3].reshape(-1, 1, 3)
        ours = to_srgb8(img).astype(int)
        for other, fn in (("Mitsuba Bitmap.convert", mitsuba_srgb8), ("OIIO colorconvert", oiio_srgb8)):
            d = ours - fn(img).astype(int)
            n = int(np.count_nonzero(d))
            print(f"{name}: {other}: {n} of {d.size} codes differ ({100 * n / d.size:.4f} %), "
                  f"max |diff| {int(np.abs(d).max())}")
    special = np.array([[[np.nan, np.inf, -np.inf]], [[-0.5, 1.5, 0.0031308]]], np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # nan cast to uint8
        print("to_srgb8 [nan, inf, -inf], [-0.5, 1.5, 0.0031308]:", to_srgb8(special)[:, 0].tolist())
    print("Mitsuba  [nan, inf, -inf], [-0.5, 1.5, 0.0031308]:", mitsuba_srgb8(special)[:, 0].tolist())


if __name__ == "__main__":
    main()
