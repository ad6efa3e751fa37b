"""Kernel compilations and scene loads of a 12-pair stereo dataset (run with a cold kernel cache).

Dr.Jit caches compiled kernels in memory and on disk (``~/.drjit``); a cold cache is what a new user has,
so run this as ``HOME=$(mktemp -d) .venv/bin/python benchmarks/bench_kernels.py``. It prints the number of
JIT kernels launched, how many of them had to be compiled (neither in memory nor on disk), and how many
scenes were loaded, for ``renderer.products.stereo.generate`` with 12 pairs over every kind pair of the default kinds.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import drjit as dr
import mitsuba as mi

import renderer
from renderer.products.stereo import dataset as stereo


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=48)
    ap.add_argument("--spp", type=int, default=4)
    args = ap.parse_args()
    renderer.set_variant(None)
    loads = {"n": 0}
    for name in ("load_dict", "load_string", "load_file"):
        orig = getattr(mi, name)

        def counted(*a, _orig=orig, **k):  # noqa: ANN202
            obj = _orig(*a, **k)
            loads["n"] += isinstance(obj, mi.Scene)  # scenes only (a scene builder may load a BSDF alone)
            return obj

        setattr(mi, name, counted)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        stereo.generate(out, pairs=args.pairs, width=args.width, height=args.height, spp=args.spp,
                        stream=open("/dev/null", "w"))  # noqa: SIM115
    seconds = time.perf_counter() - t0
    hist = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    compiled = sum(1 for k in hist if not k.get("cache_hit"))
    from_disk = sum(1 for k in hist if k.get("cache_hit") and k.get("cache_disk"))
    print(f"{args.pairs} pairs ({args.width}x{args.height}, {args.spp} spp): {len(hist)} JIT kernels launched, "
          f"{compiled} compiled, {from_disk} loaded from the disk cache, {len(set(k['hash'] for k in hist))} "
          f"distinct; {loads['n']} scene loads; {seconds:.1f} s")


if __name__ == "__main__":
    main()
