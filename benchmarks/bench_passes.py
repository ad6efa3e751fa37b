"""Sample passes: time of a render in passes against the same render in one pass (same process, scene, spp,
seed), the largest difference between the two images, and the JIT kernels each compiles.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_passes.py [--size 512x384] [--spp 64] [--passes 16]
"""

from __future__ import annotations

import argparse
import time

import drjit as dr
import mitsuba as mi
import numpy as np

import renderer
from renderer.pipeline.render import default_camera, render


def _timed(scene: str, cam, spp: int, passes: int, seed: int) -> tuple[float, np.ndarray, set]:
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()
    t0 = time.perf_counter()
    res = render(scene, cam, spp=spp, seed=seed, passes=passes, progress=False)
    dt = time.perf_counter() - t0
    hashes = {k["hash"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT}
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    return dt, res.rgb, hashes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="cornell-box")
    ap.add_argument("--kind", default="two-slit")
    ap.add_argument("--size", default="512x384")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--passes", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    renderer.set_variant("llvm_ad_rgb")
    w, h = (int(v) for v in args.size.split("x"))
    cam = default_camera(args.scene, args.kind, w, h)
    _timed(args.scene, cam, args.spp, 1, 0)  # compile both before timing
    _timed(args.scene, cam, args.spp, args.passes, 0)
    one, many = [], []
    for r in range(args.repeat):  # interleaved, so drift on a shared machine hits both
        t1, img1, k1 = _timed(args.scene, cam, args.spp, 1, r)
        tp, imgp, kp = _timed(args.scene, cam, args.spp, args.passes, r)
        one.append(t1)
        many.append(tp)
    diff = float(np.abs(img1 - imgp).max())
    print(f"{args.scene} {args.kind} {w}x{h} {args.spp} spp, {mi.variant()}: one pass {np.median(one):.3f} s, "
          f"{args.passes} passes {np.median(many):.3f} s, ratio {np.median(many) / np.median(one):.3f} "
          f"(median of {args.repeat}); max |difference| {diff:.2e} (image max {float(img1.max()):.2f}); "
          f"kernels launched: one pass {len(k1)}, passes {len(kp)} distinct")


if __name__ == "__main__":
    main()
