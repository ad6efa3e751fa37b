"""GPU check (cuda_ad_rgb): each lincam sensor vs `perspective`, and rays per second of ray generation.

Run on a machine with an NVIDIA GPU: ``.venv/bin/python benchmarks/bench_gpu.py [--res 1024 --spp 16]``.
Prints the median render-time ratio (same scene, resolution, spp and seed; interleaved repeats) and how many
camera rays per second `sample_ray` generates (10^7 rays, kernel evaluated) for each sensor.
"""

from __future__ import annotations

import argparse
import statistics
import time

import drjit as dr
import mitsuba as mi
import numpy as np
from bench_sensor import cornell_scenes  # benchmarks/ is on sys.path when run as a script

import renderer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=1024)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--variant", default="cuda_ad_rgb")
    args = ap.parse_args()
    renderer.set_variant(args.variant)
    W = H = args.res
    scenes = cornell_scenes(W, H, args.spp, ("two-slit", "oblique"))
    for sc in scenes.values():
        dr.eval(mi.render(sc, seed=0))
    times = {k: [] for k in scenes}
    for r in range(args.repeats):
        for k, sc in scenes.items():
            dr.sync_thread()
            t0 = time.perf_counter()
            dr.eval(mi.render(sc, seed=r))
            dr.sync_thread()
            times[k].append(time.perf_counter() - t0)
    base = statistics.median(times["perspective"])
    print(f"{args.variant}: cornell box {W}x{H}, {args.spp} spp, path tracing")
    for k, t in times.items():
        print(f"  {k:20s} {statistics.median(t) * 1e3:8.1f} ms  ratio {statistics.median(t) / base:.3f}")
    n = 10_000_000
    u = np.random.default_rng(0).random((2, n)).astype(np.float32)
    s2 = mi.Point2f(mi.Float(u[0]), mi.Float(u[1]))
    print("ray generation (10^7 rays):")
    for k, sc in scenes.items():
        sensor = sc.sensors()[0]
        best = 1e9
        for _ in range(5):
            dr.sync_thread()
            t0 = time.perf_counter()
            ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), s2, mi.Point2f(0.5, 0.5))
            dr.eval(ray.o, ray.d)
            dr.sync_thread()
            best = min(best, time.perf_counter() - t0)
        print(f"  {k:20s} {n / best / 1e9:6.2f} Grays/s")


if __name__ == "__main__":
    main()
