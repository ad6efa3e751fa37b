"""Single linear-camera panorama vs the classical slit-scan: PSNR against the strip count, and wall time.

Run: ``.venv/bin/python benchmarks/bench_panorama.py [--width 384 --height 64 --spp 256]``. The reference is
the pushbroom rendered once at 4x the samples; every image uses the box filter.
"""

from __future__ import annotations

import argparse

import renderer
from renderer.products.multiperspective.panorama import PanoramaSpec, psnr, render_panorama, slit_scan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=384)
    ap.add_argument("--height", type=int, default=64)
    ap.add_argument("--spp", type=int, default=256)
    args = ap.parse_args()
    renderer.set_variant("llvm_ad_rgb")
    spec = PanoramaSpec()
    W, H = args.width, args.height
    box = {"type": "box"}
    ref = render_panorama("street", spec, W, H, spp=4 * args.spp, seed=99, rfilter=box)["rgb"]
    render_panorama("street", spec, W, H, spp=args.spp, seed=1, rfilter=box)  # warm-up (kernel compile)
    one = render_panorama("street", spec, W, H, spp=args.spp, seed=1, rfilter=box)
    print(f"street {W}x{H}, {args.spp} spp; reference: one pushbroom render at {4 * args.spp} spp")
    print(f"single pushbroom render: PSNR {psnr(one['rgb'], ref):.2f} dB, {one['seconds']:.2f} s")
    for k in (2, 4, 8, 16, 32, 64, 128, W):
        if W % k:
            continue
        img, secs = slit_scan("street", spec, W, H, k, spp=args.spp, seed=2)
        print(f"slit-scan {k:4d} strips: PSNR {psnr(img, ref):.2f} dB, {secs:6.2f} s "
              f"({secs / one['seconds']:.1f}x the single render)")


if __name__ == "__main__":
    main()
