"""Direct and inverse projection throughput vs a plain (N,4) @ (4,4) NumPy matmul, same run, one core.

Run: ``.venv/bin/python benchmarks/bench_projection.py [--n 10000000] [--repeats 5]``. Prints the ratio
(our time / matmul time, best of the interleaved repeats) for each camera kind; the goal is <= 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from conftest import KINDS, make_camera  # noqa: E402


def best(fn, repeats):
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    X4 = np.ascontiguousarray(np.c_[rng.uniform(-2, 2, (args.n, 2)), rng.uniform(2, 10, args.n), np.ones(args.n)])
    X3 = np.ascontiguousarray(X4[:, :3])
    px = rng.uniform([0, 0], [640, 480], (args.n, 2))
    M = rng.standard_normal((4, 4))
    print(f"N = {args.n:,} points, best of {args.repeats}, one thread")
    print(f"{'kind':14s} {'matmul s':>9s} {'project(N,4)':>13s} {'project(N,3)':>13s} {'rays':>8s}")
    for kind in KINDS:
        cam = make_camera(kind, 0, width=640, height=480)
        base, p4, p3, r = [], [], [], []
        for _ in range(args.repeats):  # interleaved
            base.append(best(lambda: X4 @ M, 1))
            p4.append(best(lambda c=cam: c.project(X4), 1))
            p3.append(best(lambda c=cam: c.project(X3), 1))
            r.append(best(lambda c=cam: c.rays(px), 1))
        b = min(base)
        print(f"{kind:14s} {b:9.3f} {min(p4) / b:12.2f}x {min(p3) / b:12.2f}x {min(r) / b:7.2f}x")


if __name__ == "__main__":
    main()
