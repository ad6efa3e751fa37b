"""Cost of a stereo pair relative to the two RGB renders it contains, and pairs per minute.

Run: ``.venv/bin/python benchmarks/bench_stereo.py [--width 640] [--height 480] [--spp 64] [--pairs 3]``.

For each pair plan of ``lincam stereo`` (checker room, two-slit/pencil and other kind pairs), in one process:
the whole pair (``renderer.products.stereo.generate_pair``: scene load, two renders, dense ground truth, every file),
then the two RGB-only renders of the same two cameras alone (one scene load, the sensor moved between
views, the same spp and seeds), interleaved after a warm-up pair so kernels are compiled. Prints each pair's
ratio ``pair time / (two RGB renders)`` (goal <= 1.25) and the pairs per minute of the whole pairs.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mitsuba as mi
import numpy as np

import renderer
from renderer.pipeline.render import load_scene
from renderer.products.stereo import dataset as stereo

try:
    from renderer.plugins import set_camera
except ImportError:  # lincam before set_camera (to measure the old pipeline): one scene load per view
    set_camera = None


def two_renders(settings: dict, i: int) -> float:
    """Seconds for the two RGB-only renders of pair ``i``'s views (same cameras, spp and seeds as the pair)."""
    e = stereo.pair_plan(settings, i)
    rng = np.random.default_rng([settings["seed"], i])
    cam0, cam1, _ = stereo.pair_cameras(e["scene"], tuple(e["kinds"]), settings["width"], settings["height"], rng)
    t0 = time.perf_counter()
    sc = load_scene(e["scene"], cam0, spp=settings["spp"])
    for cam in (cam0, cam1):
        seed = int(rng.integers(0, 2**31 - 1))
        if set_camera is not None:
            set_camera(sc.sensors()[0], cam)
        else:
            del sc
            sc = load_scene(e["scene"], cam, spp=settings["spp"])
        np.array(mi.render(sc, spp=settings["spp"], seed=seed))
    del sc
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--scene", default="checker-room")
    args = ap.parse_args()
    v = renderer.set_variant(None)
    settings = {"pairs": args.pairs + 1, "kinds": ["two-slit", "pencil"], "scenes": [args.scene],
                "width": args.width, "height": args.height, "spp": args.spp, "seed": 0, "stride": 1, "variant": v,
                "worker_variant": v}
    ratios, pair_s = [], []
    with tempfile.TemporaryDirectory() as out:
        stereo.generate_pair(out, args.pairs, settings)  # warm-up: compile the kernels
        two_renders(settings, args.pairs)
        for i in range(args.pairs):
            t0 = time.perf_counter()
            e = stereo.generate_pair(out, i, settings)
            t_pair = time.perf_counter() - t0
            t_two = two_renders(settings, i)
            ratios.append(t_pair / t_two)
            pair_s.append(t_pair)
            print(f"{e['id']} {e['kinds'][0]}/{e['kinds'][1]}: pair {t_pair:.2f} s, two RGB renders {t_two:.2f} s, "
                  f"ratio {t_pair / t_two:.3f}", flush=True)
        files = sorted(p.name for p in (Path(out) / "pair_0000").iterdir())
    print(f"{args.scene} {args.width}x{args.height} {args.spp} spp ({v}): median ratio {statistics.median(ratios):.3f} "
          f"(goal <= 1.25), {60 / statistics.median(pair_s):.1f} pairs/min; files: {', '.join(files)}")


if __name__ == "__main__":
    main()
