"""A cubist Cornell box: a grid of General Linear Cameras (one per triangle) rendered in one pass.

Run: ``.venv/bin/python examples/cubist_mosaic.py [--out cubist.png] [--width 320] [--height 240] [--spp 64]``.
Each tile's camera is checked against its own direct projection, so the picture is still "proven right".
"""

from __future__ import annotations

import argparse
from collections import Counter

import lincam
from renderer.products.multiperspective.gallery import render_mosaic
from renderer.products.multiperspective.mosaic import preset, tile_cameras


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="cubist.png")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--spp", type=int, default=64)
    args = ap.parse_args()
    lincam.set_variant()                                    # llvm_ad_rgb, or cuda_ad_rgb with a GPU
    m = preset("cubist", args.width, args.height, grid=(6, 4), strength=0.05, seed=1)
    kinds = Counter(kind for _, kind in tile_cameras(m))      # every tile is a linear camera of some kind
    img = render_mosaic("cornell-box", m, spp=args.spp)
    lincam.write_png(args.out, img)
    print(f"wrote {args.out}: {sum(kinds.values())} tiles, {dict(kinds)}")


if __name__ == "__main__":
    main()
