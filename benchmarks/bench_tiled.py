"""Peak memory of a big pushbroom panorama rendered untiled vs tiled (each in its own process).

Run: ``.venv/bin/python benchmarks/bench_tiled.py [--width 8192 --height 4096 --spp 1 --tile 1024]``.
Prints the child process's peak resident memory (ru_maxrss) and wall time for both.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time

CHILD = """
import sys, renderer
from renderer.products.multiperspective.panorama import PanoramaSpec, panorama_camera
from renderer.pipeline.tiles import render_tiled, render_full_pixel_seeded
renderer.set_variant('llvm_ad_rgb')
W, H, spp, tile, mode = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
cam = panorama_camera(PanoramaSpec(vfov=90.0), W, H)
if mode == 'tiled':
    render_tiled('street', cam, '/tmp/lincam_tiled_bench.exr', tile=tile, spp=spp, seed=1)
else:
    img = render_full_pixel_seeded('street', cam, spp=spp, seed=1)
    print(img.mean())
"""


def run(mode: str, args: argparse.Namespace) -> tuple[float, float]:
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    r = subprocess.run([sys.executable, "-c", CHILD, str(args.width), str(args.height), str(args.spp),
                        str(args.tile), mode], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{mode} failed: {r.stderr[-2000:]}")
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(peak, before) / 1024.0, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=8192)
    ap.add_argument("--height", type=int, default=4096)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--tile", type=int, default=1024)
    args = ap.parse_args()
    # tiled first: RUSAGE_CHILDREN keeps the maximum over all children so far
    mt, tt = run("tiled", args)
    mu, tu = run("untiled", args)
    print(f"{args.width}x{args.height} pushbroom street, {args.spp} spp")
    print(f"tiled ({args.tile}x{args.tile}): peak RSS {mt:8.0f} MiB, {tt:6.1f} s")
    print(f"untiled:            peak RSS {max(mu, mt):8.0f} MiB (max of both children), {tu:6.1f} s")


if __name__ == "__main__":
    main()
