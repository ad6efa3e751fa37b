"""Issue 23's targets checked with their uncertainty on the trials of ``bench_relpose.py`` (one or more ranges).

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_relpose.py --trials 12 --seed0 S --json rS.json`` for each
held-out range ``S`` (10000, 20000, 30000), then ``.venv/bin/python benchmarks/relpose_stats.py r10000.json
r20000.json r30000.json``. The trials of all files are pooled (each range is a sample of the same distribution);
a success rate is given with its 95 % Wilson interval, so a rate below a target reads as a miss only when the
whole interval lies below it (``miss``), and as not told apart from it otherwise (``open``). The comparisons:

* **success**: per noise and outlier cell, and per kind pair over the cells up to 1 px / 40 %, lincam's rate
  against 95 % (up to 1 px / 40 %) or 85 % (2 px / 40 %); the ceiling's rate beside it (see ``bench_relpose.py``:
  a thresholded estimator roughly cannot pass where it does not);
* **against PoseLib+S**, per kind pair: the trials only lincam passes and those only PoseLib+S passes, and the
  exact two-sided binomial (McNemar) p-value of that split (small: the difference is not chance);
* **time**: per outlier rate, lincam's median CPU time over PoseLib+S's on the same trials, with a 95 % bootstrap
  interval (2000 resamples of the trials); and per file the slowest call over that file's median.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.stats import binomtest


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson interval of a rate of ``k`` in ``n``."""
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return ci.low, ci.high


def rate(rows: list[dict], key: str = "ok_lc") -> str:
    k, n = sum(bool(r[key]) for r in rows), len(rows)
    lo, hi = wilson(k, n)
    return f"{k:3d}/{n:<3d} {k / n:4.0%} [{lo:4.0%}, {hi:4.0%}]"


def verdict(rows: list[dict], target: float) -> str:
    k, n = sum(bool(r["ok_lc"]) for r in rows), len(rows)
    if k / n >= target:
        return "met"
    return "miss" if wilson(k, n)[1] < target else "open"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", nargs="+", help="row files written by bench_relpose.py --json")
    ap.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resampling; default 0")
    args = ap.parse_args()
    files = [json.load(open(f)) for f in args.json]
    rows = [r for f in files for r in f]
    print(f"{len(rows)} trials from {len(files)} file(s): {', '.join(args.json)}\n")

    print("success by noise and outlier rate: lincam k/n rate [95 % interval]   ceiling rate   target: verdict")
    for s in sorted({r["sigma"] for r in rows}):
        for f in sorted({r["frac"] for r in rows}):
            sel = [r for r in rows if r["sigma"] == s and r["frac"] == f]
            if not sel:
                continue
            target = 0.95 if s <= 1 else (0.85 if f >= 0.4 else None)
            tail = f"{target:.0%}: {verdict(sel, target)}" if target else "-"
            print(f"  sigma={s:<4} out={f:<4.0%} lincam {rate(sel)}   ceiling "
                  f"{np.mean([r['ok_ceil'] for r in sel]):4.0%}   {tail}")

    pairs = sorted({r["pair"] for r in rows}, key=lambda p: [r["pair"] for r in rows].index(p))
    easy = [r for r in rows if r["sigma"] <= 1]
    print("\nper kind pair, up to 1 px / 40 %: lincam k/n rate [95 % interval], ceiling, 95 %: verdict")
    for p in pairs:
        sel = [r for r in easy if r["pair"] == p]
        if sel:
            print(f"  {p:26s} {rate(sel)}  ceiling {np.mean([r['ok_ceil'] for r in sel]):4.0%}  "
                  f"{verdict(sel, 0.95)}")
    hard = [r for r in rows if r["sigma"] > 1 and r["frac"] >= 0.4]
    if hard:
        print(f"  2 px / 40 %, all pairs: {rate(hard)} ceiling {np.mean([r['ok_ceil'] for r in hard]):.0%}, "
              f"85 %: {verdict(hard, 0.85)}")

    have_pl = any(np.isfinite(r["cpu_pl"]) for r in rows)
    if have_pl:
        print("\nagainst PoseLib+S per kind pair (all trials): only lincam passes / only PoseLib+S passes, "
              "McNemar p")
        for p in pairs:
            sel = [r for r in rows if r["pair"] == p]
            a = sum(r["ok_lc"] and not r["ok_pl"] for r in sel)
            b = sum(r["ok_pl"] and not r["ok_lc"] for r in sel)
            pv = binomtest(a, a + b).pvalue if a + b else 1.0
            flag = "  PoseLib+S ahead" if b > a else ""
            print(f"  {p:26s} {a:3d} / {b:3d}   p = {pv:.3g}{flag}")

        rng = np.random.default_rng(args.seed)
        print("\nmedian CPU time, lincam / PoseLib+S on the same trials [95 % bootstrap interval]")
        for f in sorted({r["frac"] for r in rows}):
            sel = [r for r in rows if r["frac"] == f and np.isfinite(r["cpu_pl"])]
            lc, pl = np.array([r["cpu_lc"] for r in sel]), np.array([r["cpu_pl"] for r in sel])
            idx = rng.integers(0, len(sel), (2000, len(sel)))
            boot = np.median(lc[idx], axis=1) / np.median(pl[idx], axis=1)
            lo, hi = np.percentile(boot, [2.5, 97.5])
            print(f"  out={f:<4.0%} {len(sel):4d} trials  {np.median(lc):.3f} s / {np.median(pl):.3f} s = "
                  f"{np.median(lc) / np.median(pl):.2f} [{lo:.2f}, {hi:.2f}]  (target <= 1)")
    print("\nslowest call over its file's median (target <= 10), backwards poses (target 0), falsy results")
    for name, f in zip(args.json, files):
        t = np.array([r["cpu_lc"] for r in f])
        slow = f[int(np.argmax(t))]
        print(f"  {name}: {t.max() / np.median(t):.1f}x ({t.max():.2f} s, {slow['pair']} n={slow['n']} "
              f"out={slow['frac']:.0%}), backwards {sum(bool(r['back']) for r in f)}, "
              f"falsy {sum(bool(r['msg']) for r in f)}")


if __name__ == "__main__":
    main()
