"""The README's stereo picture: a `random` pair, its corr0 field as a flow colour wheel, and its status mask.

Run: ``.venv/bin/python scripts/stereo_figure.py [--out docs/images/stereo_random_pair.png]``. Top: view 0 and
view 1 (sRGB); bottom: ``corr0 - pixel centre`` colour-coded (legend wheel in the corner: hue = direction,
saturation = length, black = not visible in view 1) and ``status0`` (black: no hit, grey: outside view 1,
red: occluded in view 1, green: visible in both).
"""

from __future__ import annotations

import argparse
import tempfile

import numpy as np

import renderer
from renderer.pipeline.imageio import to_srgb8, write_png
from renderer.products.stereo import dataset as stereo
from renderer.products.stereo.truth import NO_HIT, OCCLUDED, OUTSIDE, VISIBLE, flow_to_rgb, flow_wheel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/images/stereo_random_pair.png")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--spp", type=int, default=128)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--kinds", default="two-slit,two-slit")
    args = ap.parse_args()
    renderer.set_variant(None)
    k0, k1 = args.kinds.split(",")
    with tempfile.TemporaryDirectory() as d:
        stereo.generate(d, pairs=1, kind_pairs=[(k0, k1)], scene_names=["random"], width=args.width,
                        height=args.height, spp=args.spp, seed=args.seed, baseline=(0.08, 0.1))
        it = stereo.StereoDataset(d)[0]
    H, W = it["status0"].shape
    jj, ii = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    flow = it["corr0"] - np.stack([ii, jj], -1)
    fl = flow_to_rgb(flow)
    wheel = flow_wheel(max(32, W // 6))
    fl[4:4 + len(wheel), 4:4 + len(wheel)] = np.where(wheel.any(-1, keepdims=True), wheel,
                                                      fl[4:4 + len(wheel), 4:4 + len(wheel)])
    colours = {NO_HIT: (0, 0, 0), OUTSIDE: (128, 128, 128), OCCLUDED: (220, 40, 40), VISIBLE: (40, 190, 70)}
    st = np.zeros((H, W, 3), dtype=np.uint8)
    for code, c in colours.items():
        st[it["status0"] == code] = c
    gap = np.full((H, 4, 3), 255, dtype=np.uint8)
    top = np.concatenate([to_srgb8(it["image0"]), gap, to_srgb8(it["image1"])], axis=1)
    bottom = np.concatenate([fl, gap, st], axis=1)
    pic = np.concatenate([top, np.full((4, top.shape[1], 3), 255, dtype=np.uint8), bottom], axis=0)
    write_png(args.out, pic, linear=False)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
