"""Monte Carlo check of the uncertainty that ``estimate_relative_pose`` reports (``rotation_std_deg``,
``translation_std``, from its first-order sandwich covariance).

Run: ``nice -n 10 .venv/bin/python benchmarks/relpose_uncertainty.py [--draws 24] [--fracs 0,0.4]`` (about 8
minutes a fraction on 2 cores with the defaults). For each of 8 kind pairs (one geometry each, seeds 11-18 of
``tests/conftest.py::random_relpose_problem``, exact pixels), match counts 30 / 100 / 1000, noise 0.5 / 2 px in
both images and each outlier fraction (half near misses: image-1 pixel moved 3-8 sigma + 3-10 px, half uniform;
the same matches in every draw), ``--draws`` noise draws are estimated (threshold ``max(1.5, 3 sigma)``). Per
condition: the share of draws whose rotation error is within 3x the predicted rms (and the same for the
translation, orthogonal to the gauge), the median error over the predicted rms, and the rms error over the
median predicted rms; an unbiased estimate whose errors had the predicted rms would be within 3x it nearly
always. Then the summary by outlier fraction, noise and match count.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from bench_epipolar import rot_err  # noqa: E402
from conftest import random_relpose_problem  # noqa: E402

from cameras.epipolar import estimate_relative_pose  # noqa: E402

PAIRS = [("pinhole", "two-slit"), ("two-slit", "pencil"), ("orthographic", "pencil"), ("pushbroom", "oblique"),
         ("oblique", "pinhole"), ("pencil", "pushbroom"), ("two-slit", "orthographic"), ("oblique", "oblique")]


def condition(k0, k1, seed, n, sigma, frac, draws):
    P = random_relpose_problem(k0, k1, np.random.default_rng(seed), n, sigma=0.0)
    R0, t0 = P["T"][:3, :3], P["T"][:3, 3]
    px0, px1 = P["px0"].copy(), P["px1"].copy()
    g = np.random.default_rng(seed + 1000)
    if frac:
        idx = g.permutation(n)[: int(round(frac * n))]
        near, far = idx[: len(idx) // 2], idx[len(idx) // 2:]
        ang = g.uniform(0, 2 * np.pi, len(near))
        d = g.uniform(3, 8, len(near)) * sigma + g.uniform(3, 10, len(near))
        px1[near] += np.c_[np.cos(ang), np.sin(ang)] * d[:, None]
        px1[far] = g.uniform([0, 0], [P["c1"].width, P["c1"].height], (len(far), 2))
    noise = np.random.default_rng(seed + 2000)
    er, et, pr, pt, falsy = [], [], [], [], 0
    for _ in range(draws):
        q0, q1 = px0 + noise.normal(0, sigma, px0.shape), px1 + noise.normal(0, sigma, px1.shape)
        res = estimate_relative_pose(P["c0"], P["c1"], q0, q1, residual_threshold=max(1.5, 3 * sigma))
        if not res:
            falsy += 1
            continue
        e = res.t - t0
        if res.gauge is not None:
            e = e - (e @ res.gauge) * res.gauge
        er.append(rot_err(res.R, R0))
        et.append(float(np.linalg.norm(e)))
        pr.append(res.rotation_std_deg)
        pt.append(res.translation_std)
    er, et, pr, pt = map(np.array, (er, et, pr, pt))
    if not len(er):
        return dict(falsy=falsy, within_r=np.nan, within_t=np.nan, med_r=np.nan, rms_r=np.nan)
    return dict(falsy=falsy, within_r=float(np.mean(er <= 3 * pr)), within_t=float(np.mean(et <= 3 * pt)),
                med_r=float(np.median(er / pr)), rms_r=float(np.sqrt(np.mean(er ** 2)) / np.median(pr)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--draws", type=int, default=24, help="noise draws a condition; default %(default)s")
    ap.add_argument("--fracs", default="0,0.4", help="outlier fractions (comma-separated); default %(default)s")
    args = ap.parse_args()
    rows = []
    print(f"{'pair':24s} {'n':>5s} {'sigma':>5s} {'out':>4s}  within 3x rot / t   median err/pred   rms/pred  falsy")
    for frac in [float(v) for v in args.fracs.split(",")]:
        for p, (k0, k1) in enumerate(PAIRS):
            for n in (30, 100, 1000):
                for sigma in (0.5, 2.0):
                    r = condition(k0, k1, 11 + p, n, sigma, frac, args.draws)
                    r.update(pair=f"{k0}/{k1}", n=n, sigma=sigma, frac=frac)
                    rows.append(r)
                    print(f"{r['pair']:24s} {n:5d} {sigma:5.1f} {frac:4.0%}  {r['within_r']:8.0%} / "
                          f"{r['within_t']:4.0%}   {r['med_r']:15.2f}   {r['rms_r']:8.2f}  {r['falsy']:5d}", flush=True)
    print("\nsummary: share of draws within 3x the predicted rms, median [min] over the conditions (rotation; "
          "translation)")
    for key in ("frac", "sigma", "n"):
        for v in sorted({r[key] for r in rows}):
            sel = [r for r in rows if r[key] == v and np.isfinite(r["within_r"])]
            wr, wt = np.array([r["within_r"] for r in sel]), np.array([r["within_t"] for r in sel])
            print(f"  {key}={v:<6g} {len(sel):3d} conditions: {np.median(wr):4.0%} [{wr.min():4.0%}]; "
                  f"{np.median(wt):4.0%} [{wt.min():4.0%}]  (mean {wr.mean():.0%}; {wt.mean():.0%})")


if __name__ == "__main__":
    main()
