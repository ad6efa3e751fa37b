"""Render time of each lincam sensor vs Mitsuba's built-in `perspective`: same scene, resolution, spp, seed.

Run: ``.venv/bin/python benchmarks/bench_sensor.py [--res 512] [--spp 16] [--repeats 7] [--variant llvm_ad_rgb]``.
Interleaved repeats after a warm-up (kernels compiled); prints the median time ratio per sensor for path
tracing and for a depth-only AOV render. Goals: <= 1.02 (path), <= 1.05 (depth).
"""

from __future__ import annotations

import argparse
import statistics
import time

import drjit as dr
import mitsuba as mi
import numpy as np

import cameras
import renderer


def cornell_scenes(W, H, spp, kinds, integrator=None):
    """Cornell box scenes (one per sensor) with `perspective`, `linear_pinhole` and `linear` of each kind,
    all at the same view, film, spp and sampler."""
    T = mi.ScalarTransform4f().look_at([0, 0, 3.9], [0, 0, 0], [0, 1, 0])
    film = {"type": "hdrfilm", "width": W, "height": H}
    smp = {"type": "independent", "sample_count": spp}
    sensors = {
        "perspective": {"type": "perspective", "fov": 39.3077, "to_world": T},
        "linear_pinhole": {"type": "linear_pinhole", "fov": 39.3077, "to_world": T},
    }
    for kind in kinds:
        cam = cameras.look_at(kind, [0, 0, 3.9], [0, 0, 0], fov=39.3077, width=W, height=H)
        d = renderer.sensor_dict(cam, spp=spp)
        d.pop("film")
        d.pop("sampler")
        sensors[f"linear ({kind})"] = d
    out = {}
    for name, sd in sensors.items():
        d = mi.cornell_box()
        if integrator is not None:
            d["integrator"] = integrator
        d["sensor"] = dict(sd, film=film, sampler=smp)
        out[name] = mi.load_dict(d)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=512)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    args = ap.parse_args()
    renderer.set_variant(args.variant)
    W = H = args.res
    integrators = {"path": {"type": "path", "max_depth": 6}, "depth": {"type": "aov", "aovs": "dd:depth"}}
    print(f"{args.variant}, cornell box, {W}x{H}, {args.spp} spp, {args.repeats} interleaved repeats")
    for iname, integ in integrators.items():
        scenes_ = cornell_scenes(W, H, args.spp, ("two-slit", "pushbroom", "pencil", "oblique"), integ)
        times = {k: [] for k in scenes_}
        for sc in scenes_.values():  # warm-up: compile every kernel
            dr.eval(mi.render(sc, seed=0))
        for r in range(args.repeats):
            for k, sc in scenes_.items():
                dr.sync_thread()
                t0 = time.perf_counter()
                img = mi.render(sc, seed=r)
                dr.eval(img)
                dr.sync_thread()
                times[k].append(time.perf_counter() - t0)
        base = statistics.median(times["perspective"])
        print(f"\n[{iname}] perspective median {base * 1e3:.1f} ms")
        for k, t in times.items():
            ratios = np.array(t) / np.array(times["perspective"])
            print(f"  {k:22s} {statistics.median(t) * 1e3:8.1f} ms   ratio {statistics.median(t) / base:.3f}  "
                  f"(per-repeat ratios {ratios.min():.3f}..{ratios.max():.3f})")


if __name__ == "__main__":
    main()
