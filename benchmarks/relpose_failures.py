"""Why relative-pose trials fail: each failure of ``estimate_relative_pose`` on the trials of ``bench_relpose.py``
classified by where it goes wrong (issue 23).

Run: ``nice -n 10 .venv/bin/python benchmarks/relpose_failures.py [--trials 6] [--seed0 0] [--sigmas 1,2]
[--fracs 0.4]`` (the options of ``bench_relpose.py``: the same seeds give the same problems; develop on seeds
below 2000, never on the held-out 10000+ and 20000+). For each trial that misses the success criterion of
``bench_relpose.py``, the estimator's own final stage is run from the *true* motion (the fixed point of Sampson
least squares on the re-selected matches below 2/3 of the threshold, then the reweighting of step 4, as in
``estimate_relative_pose``; the leverage step is left out) and the failure gets one class:

* **falsy**: a falsy result (its message is printed);
* **ceiling**: least squares from the truth on the matches inside the threshold at the truth (near misses
  included) misses the criterion too: no thresholded estimator that finds the right basin passes;
* **final stage**: that least squares passes, but the estimator's final stage started at the truth does not
  (it drifts along a flat valley as the inlier set changes);
* **search**: the final stage from the truth passes and ends at a lower truncated cost than lincam's result:
  RANSAC and its local optimization did not reach that basin;
* **cost**: the final stage from the truth passes, but lincam's wrong result has the lower (or equal) truncated
  cost: the criterion the estimator minimizes prefers it.

Prints one line per failure and the counts per class.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from bench_relpose import (  # noqa: E402
    CENTRAL,
    crlb,
    errors,
    ortho_gauge,
    passes,
    pose_F,
    sampson_ls,
    sym_sampson,
    well_posed,
)
from conftest import KINDS, random_relpose_problem  # noqa: E402

from cameras.epipolar import estimate_relative_pose, front_of_both  # noqa: E402
from cameras.epipolar import relpose as rp  # noqa: E402
from cameras.epipolar.refine import refine_sampson  # noqa: E402


def residuals(c0, c1, px0, px1, R, t, tol):
    """Symmetric Sampson distances, ``inf`` where the rays meet behind (the estimator's tolerance ``tol``)."""
    P0, P1 = c0.inverse_projection_matrix(), c1.inverse_projection_matrix()
    r = np.abs(sym_sampson(pose_F(P0, P1, R, t), px0, px1))
    o0, d0 = c0.rays(px0)
    o1, d1 = c1.rays(px1)
    return np.where(front_of_both(o0, d0, o1, d1, R, t, tol), r, np.inf)


def final_stage(c0, c1, px0, px1, R, t, thr, tol):
    """The estimator's steps 2 and 4 from ``(R, t)``: returns ``(R, t, truncated cost)``."""
    P0, P1 = c0.inverse_projection_matrix(), c1.inverse_projection_matrix()
    gauge = (rp._ortho_direction(c0), rp._ortho_direction(c1))
    fit = thr * rp._FIT_SHARE  # the estimator's default fitting set (fit_threshold)
    inl = residuals(c0, c1, px0, px1, R, t, tol) < fit
    for _ in range(10):
        if inl.sum() < 6:
            break
        R, t, _ = refine_sampson(P0, P1, px0[inl], px1[inl], R, t, t_floor=0.1, max_iter=200, symmetric=True,
                                 gauge=gauge)
        new = residuals(c0, c1, px0, px1, R, t, tol) < fit
        if np.array_equal(new, inl):
            break
        inl = new
    rate = float(np.clip(np.mean([np.mean(residuals(c0, c1, px0, px1[p], R, t, tol) < thr)
                                  for p in rp._permutations(len(px0))]), 1e-3, 0.5))
    for _ in range(rp._ROBUST_ROUNDS):
        w = rp._mixture_weights(residuals(c0, c1, px0, px1, R, t, tol), thr, rate)
        sel = w > 1e-6
        if sel.sum() < 12:
            break
        R2, t2, _ = refine_sampson(P0, P1, px0[sel], px1[sel], R, t, t_floor=0.1, max_iter=rp._ROBUST_ITER,
                                   symmetric=True, gauge=gauge, weights=w[sel])
        moved = np.arccos(np.clip((np.trace(R2 @ R.T) - 1) / 2, -1.0, 1.0))
        R, t = R2, t2
        if moved < np.radians(1e-4):
            break
    return R, t, float(np.sum(np.minimum(residuals(c0, c1, px0, px1, R, t, tol), thr) ** 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=6, metavar="N", help="problems per kind pair; default %(default)s")
    ap.add_argument("--seed0", type=int, default=0, metavar="S",
                    help="first seed (as bench_relpose.py); default %(default)s, a tuning range")
    ap.add_argument("--ns", default="30,100,300,1000,2000", metavar="LIST", help="match counts; default %(default)s")
    ap.add_argument("--sigmas", default="1,2", metavar="LIST", help="noise sigmas (px); default %(default)s")
    ap.add_argument("--fracs", default="0.4", metavar="LIST", help="outlier fractions; default %(default)s")
    ap.add_argument("--well-posed-only", action="store_true",
                    help="only the trials whose bound at the truth lies within the criterion's slack (as "
                         "bench_relpose.py --well-posed-only)")
    args = ap.parse_args()
    ns = [int(v) for v in args.ns.split(",")]
    sigmas = [float(v) for v in args.sigmas.split(",")]
    fracs = [float(v) for v in args.fracs.split(",")]
    pairs = [(a, b) for i, a in enumerate(KINDS) for b in KINDS[i:]]
    counts: dict[str, int] = {}
    total = 0
    for p, (k0, k1) in enumerate(pairs):
        if k0 in CENTRAL and k1 in CENTRAL:
            continue
        for i in range(args.trials):
            for redraw in range(5):  # as bench_relpose.py: a problem without a common view is redrawn
                rng = np.random.default_rng(args.seed0 + 100 * i + p + 1_000_000 * redraw)
                n, sigma, frac = int(rng.choice(ns)), float(rng.choice(sigmas)), float(rng.choice(fracs))
                try:
                    P = random_relpose_problem(k0, k1, rng, n, sigma=sigma, frac=frac)
                    break
                except RuntimeError:
                    continue
            else:
                raise RuntimeError(f"{k0}/{k1}: no problem with a common view in 5 seeds")
            thr, g = max(1.5, 3 * sigma), ortho_gauge(P)
            if args.well_posed_only and not well_posed(crlb(P, sigma, g)):
                continue
            total += 1
            c0, c1, px0, px1, good = P["c0"], P["c1"], P["px0"], P["px1"], P["good"]
            P0, P1 = c0.inverse_projection_matrix(), c1.inverse_projection_matrix()
            Rt, tt = P["T"][:3, :3], P["T"][:3, 3]
            orc = errors(P, sampson_ls(P0, P1, px0[good], px1[good], Rt, tt), g)

            def succeeds(est, orc=orc, P=P, g=g):  # the benchmark's success criterion
                return passes(errors(P, est, g), orc)

            res = estimate_relative_pose(c0, c1, px0, px1, rng=i, residual_threshold=thr)
            if res and succeeds((res.R, res.t)):
                continue
            o0, d0 = c0.rays(px0)
            o1, d1 = c1.rays(px1)
            tol = np.hypot(rp._pixel_angle(c0, px0, d0, thr / 2), rp._pixel_angle(c1, px1, d1, thr / 2))
            near = residuals(c0, c1, px0, px1, Rt, tt, tol) < thr
            RT, tT, cT = final_stage(c0, c1, px0, px1, Rt, tt, thr, tol)
            if not res:
                cls = "falsy"
            elif not succeeds(sampson_ls(P0, P1, px0[near], px1[near], Rt, tt)):
                cls = "ceiling"
            elif not succeeds((RT, tT)):
                cls = "final stage"
            else:
                cL = float(np.sum(np.minimum(residuals(c0, c1, px0, px1, res.R, res.t, tol), thr) ** 2))
                cls = "search" if cL > cT * (1 + 1e-4) else "cost"
            counts[cls] = counts.get(cls, 0) + 1
            got = f"lincam {tuple(round(x, 3) for x in errors(P, (res.R, res.t), g))}" if res else res.message[:60]
            print(f"{k0}/{k1} seed {args.seed0 + 100 * i + p}: n={n} sigma={sigma} out={frac} oracle "
                  f"{orc[0]:.3f}deg/{orc[1]:.3f} {got}; near misses inside the threshold at the truth "
                  f"{int((near & ~good).sum())} of {int(near.sum())} -> {cls}", flush=True)
    print(f"{sum(counts.values())} failures of {total} trials: " + ", ".join(f"{k} {v}" for k, v in
                                                                            sorted(counts.items())))


if __name__ == "__main__":
    main()
