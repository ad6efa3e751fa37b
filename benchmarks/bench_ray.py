"""Stereo-dataset throughput with Ray: pairs per minute with 1 and 2 local workers, and scaling efficiency.

Run: ``.venv/bin/python benchmarks/bench_ray.py [--pairs 8 --width 320 --height 240 --spp 32]``. Each run
starts its own local cluster (included in the time, as a user would see it) and writes a fresh dataset.
"""

from __future__ import annotations

import argparse
import io
import shutil
import tempfile
import time
from pathlib import Path

from renderer.products.stereo import dataset as stereo


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=8)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--spp", type=int, default=32)
    args = ap.parse_args()
    rates = {}
    for workers in (1, 2):
        out = Path(tempfile.mkdtemp()) / "ds"
        t0 = time.perf_counter()
        stereo.generate(out, pairs=args.pairs, kinds=["two-slit", "pencil", "oblique"], width=args.width,
                        height=args.height, spp=args.spp, seed=1, executor="ray", workers=workers,
                        stream=io.StringIO())
        secs = time.perf_counter() - t0
        rates[workers] = 60 * args.pairs / secs
        print(f"{workers} worker(s): {args.pairs} pairs in {secs:.1f} s = {rates[workers]:.1f} pairs/min", flush=True)
        shutil.rmtree(out.parent, ignore_errors=True)
    print(f"scaling efficiency (2 workers): {rates[2] / (2 * rates[1]):.0%}")


if __name__ == "__main__":
    main()
