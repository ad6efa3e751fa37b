"""Issue 23's targets checked with their uncertainty on the trials of ``bench_relpose.py`` (one or more ranges).

Run: ``nice -n 10 .venv/bin/python benchmarks/bench_relpose.py --trials 12 --seed0 S --json rS.json`` for each
held-out range ``S`` (10000, 20000, 30000), then ``.venv/bin/python benchmarks/relpose_stats.py r10000.json
r20000.json r30000.json``. The trials of all files are pooled (each range is a sample of the same distribution);
a success rate is given with its 95 % Wilson interval and a verdict against its target: ``met`` (the rate is at
least the target; not a test: the interval may reach below it), ``open`` (below the target, but the interval reaches
it: not told apart from it) or ``miss`` (the whole interval lies below the target). The comparisons:

* **success**: per noise and outlier cell, and per kind pair over the cells up to 1 px / 40 %, lincam's rate
  against 95 % (up to 1 px / 40 %) or 85 % (2 px / 40 %); the ceiling's rate beside it (see ``bench_relpose.py``:
  a thresholded estimator roughly cannot pass where it does not);
* **against PoseLib+S**, per kind pair: the trials only lincam passes and those only PoseLib+S passes, and the
  exact two-sided binomial (McNemar) p-value of that split (small: a split this uneven is unlikely by chance;
  trials without a PoseLib+S run are left out);
* **well posed** (rows with the bound ``crlb`` of ``bench_relpose.py``): the same success tables on the trials whose
  first-order bound at the truth lies within the criterion's slack (rms rotation <= 0.25 deg, relative
  translation <= 0.05; issue 23 asks for its rates "in every kind pair with a well-posed problem"), and how the
  rates fall as the bound grows (a table by its size in units of that slack: the definition's sensitivity);
* **uncertainty**: how often lincam's error lies within 3x the rms it predicts (``std_lc``, its first-order
  covariance) in rotation and in translation, beside the oracle's error against the bound (what an estimate
  that reaches the bound gives), and the success rate by lincam's own predicted rms (known without the truth);
* **time**: per outlier rate, lincam's median CPU time over PoseLib+S's on the same trials, with a 95 % bootstrap
  interval (2000 paired resamples of the trials), over all pairs and without the pairs with an orthographic
  camera (PoseLib+S's 6-ray solver finds no motion there and spends its 200 samples: its time there says little);
  and per file the slowest call over that file's median.
"""

from __future__ import annotations

import argparse
import json
import os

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
    lo, hi = wilson(k, n)
    if hi < target:
        return "miss"
    v = "met" if k / n >= target else "open"
    return v + (" (few trials: the interval reaches below 80 %)" if lo < 0.8 else "")


def ratio_ci(lc: np.ndarray, pl: np.ndarray, rng: np.random.Generator, resamples: int = 2000,
             ) -> tuple[float, float, float]:
    """``median(lc) / median(pl)`` and its 95 % bootstrap interval (the trials resampled in pairs)."""
    idx = rng.integers(0, len(lc), (resamples, len(lc)))
    boot = np.median(lc[idx], axis=1) / np.median(pl[idx], axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(np.median(lc) / np.median(pl)), float(lo), float(hi)


KEYS = ("pair", "n", "sigma", "frac", "ok_lc", "ok_pl", "ok_ceil", "cpu_lc", "cpu_pl", "back", "msg")


def load(path: str, ap: argparse.ArgumentParser) -> list[dict]:
    if os.path.exists(path) and not os.path.isfile(path):  # a FIFO or /dev/zero would block or never end
        ap.error(f"{path}: not a regular file (expected a row file written by bench_relpose.py --json)")
    try:
        with open(path) as fh:
            rows = json.load(fh)
    except (OSError, ValueError) as e:
        ap.error(f"{path}: cannot read a JSON file ({e})")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        ap.error(f"{path}: expected a non-empty JSON list of rows written by bench_relpose.py --json")
    missing = [k for k in KEYS if k not in rows[0]]
    if missing:
        ap.error(f"{path}: its rows lack {', '.join(missing)} (not written by bench_relpose.py --json?)")
    for r in rows:
        r["cpu_pl"] = float("nan") if r["cpu_pl"] is None else float(r["cpu_pl"])
    return rows


#: The success criterion's additive slack (rotation, deg; relative translation): a trial is well posed when its
#: bound at the truth lies within it.
SLACK = (0.25, 0.05)


def posedness(bound: list) -> float:
    """A (rotation deg, relative translation) rms pair, e.g. a row's bound at the truth ``crlb`` or lincam's own
    prediction ``std_lc``, in units of :data:`SLACK` (the larger of the two)."""
    return max(bound[0] / SLACK[0], bound[1] / SLACK[1])


def in_band(x: float, lo: float, hi: float) -> bool:
    """``x`` in ``(lo, hi]``, the first band ``[0, hi]``."""
    return (x > lo or lo == 0) and x <= hi


def within(err: list | None, scale: list | None, k: float = 3.0) -> bool:
    """Both errors (rotation, relative translation) at most ``k`` times their predicted rms."""
    if err is None or scale is None:
        return False
    return bool(err[0] <= k * scale[0] and err[1] <= k * scale[1])


def success_tables(rows: list[dict], pairs: list[str]) -> None:
    """The success rates per noise and outlier cell and per kind pair, against issue 23's targets."""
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
    easy = [r for r in rows if r["sigma"] <= 1]
    if easy:
        print(f"  up to 1 px / 40 %, all pairs: lincam {rate(easy)}   ceiling "
              f"{np.mean([r['ok_ceil'] for r in easy]):4.0%}   95 %: {verdict(easy, 0.95)}")
    print("per kind pair, up to 1 px / 40 %: lincam k/n rate [95 % interval], ceiling, 95 %: verdict")
    for p in pairs:
        sel = [r for r in easy if r["pair"] == p]
        if sel:
            print(f"  {p:26s} {rate(sel)}  ceiling {np.mean([r['ok_ceil'] for r in sel]):4.0%}  "
                  f"{verdict(sel, 0.95)}")
    hard = [r for r in rows if r["sigma"] > 1 and r["frac"] >= 0.4]
    if hard:
        label = "/".join(f"{s:g}" for s in sorted({r["sigma"] for r in hard}))
        print(f"  {label} px / 40 %, all pairs: {rate(hard)} ceiling {np.mean([r['ok_ceil'] for r in hard]):.0%}, "
              f"85 %: {verdict(hard, 0.85)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", nargs="+", help="row files written by bench_relpose.py --json")
    ap.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resampling; default 0")
    args = ap.parse_args()
    files = [load(f, ap) for f in args.json]
    rows = [r for f in files for r in f]
    print(f"{len(rows)} trials from {len(files)} file(s): {', '.join(args.json)}\n")

    pairs = list(dict.fromkeys(r["pair"] for r in rows))
    print("ALL TRIALS")
    success_tables(rows, pairs)
    if all("crlb" in r for r in rows):
        good = [r for r in rows if posedness(r["crlb"]) <= 1]
        print(f"\nWELL-POSED TRIALS ({len(good)} of {len(rows)}: the bound at the truth within the criterion's slack, "
              f"rms rotation <= {SLACK[0]:g} deg and relative translation <= {SLACK[1]:g})")
        if good:
            success_tables(good, pairs)
        print("\nby the bound in units of the slack: trials; success up to 1 px / 40 %: lincam / PoseLib+S / ceiling "
              "of that many; lincam's at 2 px / 40 %")
        for lo, hi in ((0, 1), (1, 2), (2, 4), (4, 16), (16, np.inf)):
            sel = [r for r in rows if in_band(posedness(r["crlb"]), lo, hi)]
            e = [r for r in sel if r["sigma"] <= 1]
            h = [r for r in sel if r["sigma"] > 1 and r["frac"] >= 0.4]
            cells = " / ".join(f"{np.mean([r[k] for r in e]):4.0%}" for k in ("ok_lc", "ok_pl", "ok_ceil")) if e \
                else "-"
            hc = f"{np.mean([r['ok_lc'] for r in h]):4.0%} of {len(h)}" if h else "-"
            print(f"  ({lo:g}, {hi:g}]x: {len(sel):4d} trials   {cells} of {len(e)}   2 px / 40 %: {hc}")
        lc = [r for r in rows if r.get("std_lc") is not None]
        if lc:
            print("\nuncertainty: errors within 3x the predicted rms (rotation and translation), by the bound in units "
                  "of the slack (an unbiased estimate whose error had that rms would nearly always be)")
            for lo, hi in ((0, 1), (1, np.inf)):
                sel = [r for r in lc if in_band(posedness(r["crlb"]), lo, hi)]
                if sel:
                    a = np.mean([within(r.get("err_lc"), r["std_lc"]) for r in sel])
                    o = np.mean([within(r["orc"], r["crlb"]) for r in sel])
                    print(f"  ({lo:g}, {hi:g}]x: {len(sel):4d} truthy lincam results: lincam within 3x its own "
                          f"predicted rms {a:4.0%}; the oracle within 3x the bound {o:4.0%}")
            print("by lincam's own predicted rms in units of the slack (what a user sees, without the truth): truthy "
                  "results, success")
            for lo, hi in ((0, 1), (1, 4), (4, np.inf)):
                sel = [r for r in lc if in_band(posedness(r["std_lc"]), lo, hi)]
                if sel:
                    print(f"  ({lo:g}, {hi:g}]x: {rate(sel)}")
    print()

    ran = [r for r in rows if np.isfinite(r["cpu_pl"])]
    if not ran:
        print("\nno PoseLib+S columns (bench_relpose.py --no-poselib, or poselib missing): comparisons skipped")
    else:
        print("\nagainst PoseLib+S per kind pair (the trials it ran on): only lincam passes / only PoseLib+S passes, "
              "McNemar p")
        for p in pairs:
            sel = [r for r in ran if r["pair"] == p]
            if not sel:
                continue
            a = sum(r["ok_lc"] and not r["ok_pl"] for r in sel)
            b = sum(r["ok_pl"] and not r["ok_lc"] for r in sel)
            pv = binomtest(a, a + b).pvalue if a + b else 1.0
            flag = "  PoseLib+S ahead" if b > a else ""
            print(f"  {p:26s} {a:3d} / {b:3d}   p = {pv:.3g}{flag}")

        rng = np.random.default_rng(args.seed)
        print("\nmedian CPU time, lincam / PoseLib+S on the same trials [95 % bootstrap interval] (target <= 1)")
        for label, keep in (("all pairs", lambda r: True),
                            ("no orthographic camera", lambda r: "orthographic" not in r["pair"])):
            for f in sorted({r["frac"] for r in ran}):
                sel = [r for r in ran if r["frac"] == f and keep(r)]
                if not sel:
                    continue
                lc, pl = np.array([r["cpu_lc"] for r in sel]), np.array([r["cpu_pl"] for r in sel])
                q, lo, hi = ratio_ci(lc, pl, rng)
                print(f"  {label:22s} out={f:<4.0%} {len(sel):4d} trials  {np.median(lc):.3f} s / "
                      f"{np.median(pl):.3f} s = {q:.2f} [{lo:.2f}, {hi:.2f}]")
    print("\nslowest call over its file's median (target <= 10), backwards poses (target 0), falsy results")
    for name, f in zip(args.json, files):
        t = np.array([r["cpu_lc"] for r in f])
        slow = f[int(np.argmax(t))]
        print(f"  {name}: {t.max() / np.median(t):.1f}x ({t.max():.2f} s, {slow['pair']} n={slow['n']} "
              f"out={slow['frac']:.0%}), backwards {sum(bool(r['back']) for r in f)}, "
              f"falsy {sum(bool(r['msg']) for r in f)}")


if __name__ == "__main__":
    main()
