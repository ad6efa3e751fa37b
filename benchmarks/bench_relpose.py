"""Relative pose over a distribution of linear cameras and setups, against an oracle and PoseLib (issue 23).

Run: ``.venv/bin/pip install -e '.[bench]' && nice -n 10 .venv/bin/python benchmarks/bench_relpose.py
[--trials 4] [--seed0 10000] [--fracs 0.4] [--json rows.json]`` (``--help`` says what each option means).
Every kind pair (all 6 kinds, central/non-central included; the 3 central/central pairs are checked for a falsy
refusal only) gets ``--trials`` problems of ``tests/conftest.py::random_relpose_problem``: cameras drawn over each
kind's whole family (``random_camera``: field of view, retina size and tilt, slit depths and directions, twist,
image 320x240 to 1024x768), a turn of 0-30 degrees, a baseline of 1-100 % of the scene depth, and per trial a
condition drawn from: matches in {30, 100, 300, 1000, 2000}, Gaussian noise of sigma in {0.5, 1, 2} px on *both*
images, outliers in {0, 20, 40} %, half of them near misses (3-8 sigma + 3-10 px from the right pixel), the rest
uniform. Trial ``i`` of pair ``p`` uses seed ``seed0 + 100 i + p``; the default ``seed0 = 10000`` is a held-out
range, and so are 20000, 30000, 40000, 50000, 60000, 70000, 80000 and 90000 (the code was developed on seeds
below 2000 and the tests' seeds; 10000+ was run, never tuned on, in an earlier round, 20000+ and 30000+ first in
later ones, 40000+ to 90000+ (from 60000+ on 2 px / 40 % only) with ``--well-posed-only``).

Estimates from the *same* matches, threshold ``max(1.5, 3 sigma)`` px:

* **oracle**: SciPy least squares on the symmetric Sampson distances (written here, from the 6x6 fundamental
  matrix; first-order maximum likelihood for noise in both images) from the true motion on the true inliers;
* **lincam**: ``estimate_relative_pose`` (defaults: ``noise="both"``);
* **PoseLib+S**: an adaptive RANSAC loop (stop at 0.999 confidence, at most 2000 samples) around
  ``poselib.gen_relpose_6pt`` on the rays, candidates scored by MSAC on the same symmetric Sampson distances,
  (200 with an orthographic camera: its gauge leaves the 6-ray problem without a solution), then the same least
  squares as the oracle on its inliers (PoseLib's RANSAC + pixel-Sampson refinement, the
  stronger anchor of the issue; PoseLib's own generalized RANSAC never returns with one camera per ray).

* **ceiling** (not an estimator): the oracle's least squares from the true motion on the matches whose
  symmetric Sampson distance *there* is below the threshold, near misses inside it included (no thresholded
  estimator can tell those from true matches). Its success rate roughly bounds what a thresholded estimator
  reaches with that criterion: with near misses, below 100 % (the oracle knows which matches are wrong); not a
  strict bound (``estimate_relative_pose`` fits the matches below 2/3 of the threshold, and can beat it).

Success: rotation error <= 2x the oracle's + 0.25 deg and relative translation error <= 2x the oracle's + 0.05
(with an orthographic camera, the translation error is measured orthogonal to the unobservable direction, and
relative to the true ``t``'s part there). A pose is **backwards** when fewer than half of 40 exact held-out matches
triangulate in front of both retinas. A falsy result counts as a failure (not backwards).

**How well posed** a trial is: the first-order (Cramer-Rao) bound at the truth on the true inliers, ``sigma^2
(J^T J)^-1`` over the motion with ``J`` the Jacobian of the symmetric Sampson distances (:func:`crlb`, written
here), as the rms rotation error (deg) and the rms translation error relative to ``|t|`` that noise alone leaves
to any unbiased estimate, the oracle included. A trial is **well posed** when both lie within the criterion's
slack (0.25 deg, 0.05): there the criterion tells a found motion from a wrong one; where the bound exceeds it,
the oracle's own error is mostly noise and two good estimates from different inlier sets (a thresholded one
fits the near misses inside its threshold and misses some true matches) often differ by more than the
criterion allows. The rows keep the bound (``crlb``) and lincam's own predicted rms (``std_lc``:
``rotation_std_deg`` and ``translation_std`` relative to ``|t|``) for ``relpose_stats.py``. Per pair: success
rate of lincam and PoseLib+S, backwards count, median / max CPU time (s, ``time.process_time``: the machine this
was measured on was shared, wall clock ran 3-5x the CPU time); then success by noise, outlier rate and match count
over all pairs, and the totals (with wall-clock medians). ``--json`` writes the rows; ``benchmarks/relpose_stats.py``
checks one or more such files against issue 23's targets with their uncertainty. A problem whose two views share
no scene (two narrow views) is redrawn with another seed (counted).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from bench_epipolar import front_fraction, rot_err  # noqa: E402  (the same measures as the older benchmark)
from conftest import KINDS, random_relpose_problem  # noqa: E402

from cameras.epipolar import OMEGA, estimate_relative_pose  # noqa: E402
from cameras.lines import line_map  # noqa: E402

CENTRAL = ("pinhole", "orthographic")


def pose_F(P0, P1, R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return P0.T @ OMEGA @ line_map(np.linalg.inv(T)) @ P1


def sym_sampson(F, u0, u1):
    """Signed symmetric Sampson distance: q / |grad q| over (x0, y0, x1, y1), q = lift(u0) F lift(u1)."""
    def lifts(u):
        x, y = u[:, 0], u[:, 1]
        one, zero = np.ones_like(x), np.zeros_like(x)
        L = np.stack([x * x, x * y, x, y * y, y, one], 1)
        Lx = np.stack([2 * x, y, one, zero, zero, zero], 1)
        Ly = np.stack([zero, x, zero, 2 * y, one, zero], 1)
        return L, Lx, Ly

    a, ax, ay = lifts(u0)
    b, bx, by = lifts(u1)
    Fb, aF = b @ F.T, a @ F
    q = np.einsum("ni,ni->n", a, Fb)
    g = np.stack([np.einsum("ni,ni->n", ax, Fb), np.einsum("ni,ni->n", ay, Fb),
                  np.einsum("ni,ni->n", aF, bx), np.einsum("ni,ni->n", aF, by)], 1)
    return q / np.maximum(np.linalg.norm(g, axis=1), 1e-300)


def sampson_ls(P0, P1, u0, u1, R, t, gauge=None):
    """Levenberg-Marquardt on the symmetric Sampson distances from (R, t) (the oracle's and PoseLib+S's)."""
    def res(q):
        return sym_sampson(pose_F(P0, P1, Rotation.from_rotvec(q[:3]).as_matrix() @ R, t + q[3:]), u0, u1)

    sol = least_squares(res, np.zeros(6), method="lm", x_scale=np.r_[np.full(3, 1e-3), np.full(3, 1e-2)])
    return Rotation.from_rotvec(sol.x[:3]).as_matrix() @ R, t + sol.x[3:]


def poselib_s(c0, c1, px0, px1, thr, rng, max_trials=2000):
    import poselib

    o0, d0 = c0.rays(px0)
    o1, d1 = c1.rays(px1)
    P0, P1 = c0.inverse_projection_matrix(), c1.inverse_projection_matrix()
    n = len(px0)
    best, best_cost, trials, needed = None, np.inf, 0, max_trials
    while trials < min(needed, max_trials):
        trials += 1
        idx = rng.choice(n, 6, replace=False)
        for pose in poselib.gen_relpose_6pt(list(o0[idx]), list(d0[idx]), list(o1[idx]), list(d1[idx])):
            R, t = np.asarray(pose.R), np.asarray(pose.t)
            r = np.abs(sym_sampson(pose_F(P0, P1, R, t), px0, px1))
            cost = float(np.sum(np.minimum(r, thr) ** 2))
            if cost < best_cost:
                best, best_cost = (R, t), cost
                w = float(np.mean(r < thr))
                if 0 < w < 1:
                    den = np.log1p(-(w ** 6))
                    needed = int(min(np.ceil(np.log(0.001) / den), max_trials)) if den < 0 else max_trials
    if best is None:
        return None
    R, t = best
    for _ in range(2):  # least squares on the inliers, re-selected once
        inl = np.abs(sym_sampson(pose_F(P0, P1, R, t), px0, px1)) < thr
        if inl.sum() < 6:
            break
        R, t = sampson_ls(P0, P1, px0[inl], px1[inl], R, t)
    return R, t


def errors(P, est, gauge):
    """Rotation error (deg) and relative translation error (orthogonal to the gauge direction, if any)."""
    T = P["T"]
    R, t = est
    e, tt = t - T[:3, 3], T[:3, 3].copy()
    if gauge is not None:
        e, tt = e - (e @ gauge) * gauge, tt - (tt @ gauge) * gauge
    return rot_err(R, T[:3, :3]), float(np.linalg.norm(e) / max(np.linalg.norm(tt), 1e-12))


def crlb(P, sigma, gauge):
    """First-order bound at the truth on the true inliers: rms rotation error (deg) and rms translation error
    relative to ``|t|`` (orthogonal to ``gauge``) of an unbiased estimate, ``sigma^2 (J^T J)^-1``, ``J`` the
    Jacobian of the symmetric Sampson distances (each of variance ``sigma^2``) over the motion; written here, from
    :func:`sym_sampson` (not lincam's)."""
    c0, c1, good = P["c0"], P["c1"], P["good"]
    P0, P1 = c0.inverse_projection_matrix(), c1.inverse_projection_matrix()
    R, t = P["T"][:3, :3], P["T"][:3, 3]
    u0, u1 = P["px0"][good], P["px1"][good]

    def res(q):
        return sym_sampson(pose_F(P0, P1, Rotation.from_rotvec(q[:3]).as_matrix() @ R, t + q[3:]), u0, u1)

    h = np.r_[np.full(3, 1e-6), np.full(3, 1e-6 * max(np.linalg.norm(t), 1e-3))]
    J = np.stack([(res(np.eye(6)[k] * h[k]) - res(-np.eye(6)[k] * h[k])) / (2 * h[k]) for k in range(6)], 1)
    B, tt = np.eye(6), t
    if gauge is not None:  # t orthogonal to the gauge
        B = np.zeros((6, 5))
        B[:3, :3] = np.eye(3)
        B[3:, 3:] = np.linalg.svd(gauge[None])[2][1:].T
        tt = t - (t @ gauge) * gauge
    try:
        C = sigma ** 2 * B @ np.linalg.inv(B.T @ J.T @ J @ B) @ B.T
    except np.linalg.LinAlgError:
        return float("inf"), float("inf")
    return (float(np.degrees(np.sqrt(max(np.trace(C[:3, :3]), 0.0)))),
            float(np.sqrt(max(np.trace(C[3:, 3:]), 0.0)) / np.linalg.norm(tt)))


#: The success criterion's slack: rotation (deg) and relative translation beyond twice the oracle's errors.
SLACK = (0.25, 0.05)


def passes(err, orc) -> bool:  # noqa: ANN001 - (rotation deg, relative t) pairs of errors()
    """The success criterion: an estimate's errors within twice the oracle's plus :data:`SLACK`."""
    return bool(err[0] <= 2 * orc[0] + SLACK[0] and err[1] <= 2 * orc[1] + SLACK[1])


def well_posed(bound) -> bool:  # noqa: ANN001 - the (rotation deg, relative t) pair of crlb
    """Whether the bound at the truth lies within the success criterion's slack (:data:`SLACK`)."""
    return not (bound[0] > SLACK[0] or bound[1] > SLACK[1])


def ortho_gauge(P):
    """The unobservable translation direction in camera 1's frame (independent of lincam's)."""
    for k, cam in ((0, P["c0"]), (1, P["c1"])):
        if cam.type == "orthographic":
            d = cam.centre[:3] / np.linalg.norm(cam.centre[:3])
            return P["T"][:3, :3] @ d if k == 0 else d
    return None


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Seed ranges: 10000 (default), 20000 and 30000 (12 trials a pair), 40000, 50000 and 60000 (60 "
               "trials a pair, --well-posed-only; 60000 at 2 px / 40 %) and 70000, 80000 and 90000 (120 "
               "trials a pair, --well-posed-only, 2 px / 40 %) are held out (never tuned on); develop on seeds "
               "below 2000 (or, for the 2 px / 40 % cell, --trials 60 --seed0 0 --sigmas 2 --fracs 0.4).")
    ap.add_argument("--trials", type=int, default=4, metavar="N",
                    help="problems per kind pair (each with its own randomly drawn condition: match count, noise, "
                         "outlier rate); default %(default)s")
    ap.add_argument("--seed0", type=int, default=10000, metavar="S",
                    help="first seed: trial i of pair p uses seed S + 100 i + p (with --trials <= 100 the ranges "
                         "10000 and 20000 do not overlap); default %(default)s, a held-out range")
    ap.add_argument("--ns", default="30,100,300,1000,2000", metavar="LIST",
                    help="match counts a trial's condition is drawn from (comma-separated); default %(default)s")
    ap.add_argument("--sigmas", default="0.5,1,2", metavar="LIST",
                    help="pixel noise sigmas (both images) a condition is drawn from; default %(default)s")
    ap.add_argument("--fracs", default="0,0.2,0.4", metavar="LIST",
                    help="outlier fractions a condition is drawn from (half near misses, half uniform), e.g. 0.4 "
                         "for the hardest cell only; default %(default)s")
    ap.add_argument("--pairs", default="all", metavar="K0:K1[,K0:K1...]",
                    help="kind pairs to run, e.g. 'two-slit:pencil,oblique:oblique' (kinds: " + ", ".join(KINDS)
                         + "); default: all 21 pairs (the 3 central/central ones only checked for the refusal)")
    ap.add_argument("--well-posed-only", action="store_true",
                    help="run the estimators only on the trials whose bound at the truth lies within the criterion's "
                         "slack (the others are drawn with the same seeds, counted and skipped; about a quarter of "
                         "the time): more well-posed trials a pair for the same time")
    ap.add_argument("--no-poselib", action="store_true",
                    help="skip the PoseLib+S columns (also skipped when poselib is not installed)")
    ap.add_argument("--json", metavar="PATH", default=None,
                    help="also write every trial's row (pair, condition, errors, success, CPU and wall times) "
                         "as a JSON list to PATH")
    args = ap.parse_args()
    ns = [int(v) for v in args.ns.split(",")]
    sigmas = [float(v) for v in args.sigmas.split(",")]
    fracs = [float(v) for v in args.fracs.split(",")]
    have_poselib = not args.no_poselib
    if have_poselib:
        try:
            import poselib  # noqa: F401
        except ImportError:
            have_poselib = False
            print("(poselib not installed: `pip install -e '.[bench]'` for the PoseLib+S columns)")
    pairs = [(a, b) for i, a in enumerate(KINDS) for b in KINDS[i:]]
    if args.pairs != "all":
        pairs = [tuple(p.split(":")) for p in args.pairs.split(",")]
    rows, redraws, skipped = [], [0], [0]

    def rate(sel, key):  # noqa: ANN001, ANN202 - a success rate of the rows, "-" for PoseLib+S when it did not run
        return "-" if key == "ok_pl" and not have_poselib else f"{np.mean([r[key] for r in sel]):.0%}"

    def stat(values, f=np.median, fmt=".2f"):  # noqa: ANN001, ANN202 - of the times that were measured, else "-"
        got = [v for v in values if np.isfinite(v)]
        return format(f(got), fmt) if got else "-"

    # the first call on a machine compiles the Newton and Levenberg-Marquardt loops (Numba, ~15 s, then cached): not
    # a call's time
    warm = random_relpose_problem("two-slit", "pencil", np.random.default_rng(0), 30)
    estimate_relative_pose(warm["c0"], warm["c1"], warm["px0"], warm["px1"])
    print(f"seeds {args.seed0}+100i+p, {args.trials} trials a pair")
    print(f"{'pair':26s} {'lincam':>7s} {'PL+S':>7s} {'back':>5s} {'lc med/max cpu s':>17s} "
          f"{'PL+S med/max cpu s':>19s}")
    for p, (k0, k1) in enumerate(pairs):
        if k0 in CENTRAL and k1 in CENTRAL:
            for redraw in range(5):  # two orthographic views may share no scene: redraw (as below)
                try:
                    P = random_relpose_problem(k0, k1, np.random.default_rng(args.seed0 + p + 1_000_000 * redraw),
                                               50, sigma=1.0)
                    break
                except RuntimeError:
                    redraws[0] += 1
            else:
                raise RuntimeError(f"{k0}/{k1}: no problem with a common view in 5 seeds")
            res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"])
            print(f"{k0 + '/' + k1:26s} refused: {not res} ({getattr(res, 'message', '')[:60]}...)")
            continue
        cell = []
        for i in range(args.trials):
            for redraw in range(5):  # two narrow views (orthographic / pushbroom) may share no scene: redraw
                rng = np.random.default_rng(args.seed0 + 100 * i + p + 1_000_000 * redraw)
                n = int(rng.choice(ns))
                sigma = float(rng.choice(sigmas))
                frac = float(rng.choice(fracs))
                try:
                    P = random_relpose_problem(k0, k1, rng, n, sigma=sigma, frac=frac)
                    break
                except RuntimeError:
                    redraws[0] += 1
            else:
                raise RuntimeError(f"{k0}/{k1}: no problem with a common view in 5 seeds")
            thr = max(1.5, 3 * sigma)
            g = ortho_gauge(P)
            bound = crlb(P, sigma, g)
            if args.well_posed_only and not well_posed(bound):
                skipped[0] += 1
                continue
            c0, c1, px0, px1, good = P["c0"], P["c1"], P["px0"], P["px1"], P["good"]
            P0, P1 = c0.inverse_projection_matrix(), c1.inverse_projection_matrix()
            orc = errors(P, sampson_ls(P0, P1, px0[good], px1[good], P["T"][:3, :3], P["T"][:3, 3]), g)
            # the ceiling of a thresholded estimator: the same least squares from the truth on the matches inside
            # the threshold there (near misses inside it included: nothing in the data tells them apart)
            near = np.abs(sym_sampson(pose_F(P0, P1, P["T"][:3, :3], P["T"][:3, 3]), px0, px1)) < thr
            cei = errors(P, sampson_ls(P0, P1, px0[near], px1[near], P["T"][:3, :3], P["T"][:3, 3]), g)
            t0, c0_ = time.perf_counter(), time.process_time()
            res = estimate_relative_pose(c0, c1, px0, px1, rng=i, residual_threshold=thr)
            t_lc, cpu_lc = time.perf_counter() - t0, time.process_time() - c0_
            row = dict(pair=f"{k0}/{k1}", n=n, sigma=sigma, frac=frac, t_lc=t_lc, cpu_lc=cpu_lc, cpu_pl=np.nan,
                       theta=P["theta_deg"],
                       baseline=P["baseline"], ok_lc=False, back=False, ok_pl=False, t_pl=np.nan,
                       msg="" if res else res.message)
            row["trials"] = res.trials if res else -1
            row["crlb"] = bound
            if res:
                tt = P["T"][:3, 3] if g is None else P["T"][:3, 3] - (P["T"][:3, 3] @ g) * g
                row["std_lc"] = (res.rotation_std_deg, res.translation_std / np.linalg.norm(tt))
                e = errors(P, (res.R, res.t), g)
                row["ok_lc"] = passes(e, orc)
                row["back"] = front_fraction(c0, c1, res.R, res.t, P["held0"], P["held1"]) < 0.5
                row["err_lc"] = tuple(round(x, 3) for x in e)
            if have_poselib:
                t0, c0_ = time.perf_counter(), time.process_time()
                # with an orthographic camera the 6-ray problem has a gauge (rank 5): gen_relpose_6pt finds no
                # motion, and 2000 samples took 44-57 s a call, so it gets 200 samples there
                est = poselib_s(c0, c1, px0, px1, thr, np.random.default_rng(i), 200 if g is not None else 2000)
                row["t_pl"], row["cpu_pl"] = time.perf_counter() - t0, time.process_time() - c0_
                if est is not None:
                    e = errors(P, est, g)
                    row["ok_pl"] = passes(e, orc)
            row["orc"] = orc
            row["ok_ceil"] = passes(cei, orc)
            cell.append(row)
            rows.append(row)
            if not row["ok_lc"]:
                print(f"    miss: n={n} sigma={sigma} out={frac} turn={P['theta_deg']:.1f} b={P['baseline']:.3f} "
                      f"bound={row['crlb'][0]:.3f}deg/{row['crlb'][1]:.3f} "
                      f"oracle={orc[0]:.3f}deg/{orc[1]:.3f} lincam={row.get('err_lc')} samples={row['trials']} "
                      f"{t_lc:.1f}s {row['msg'][:70]}")
        if not cell:
            print(f"{k0 + '/' + k1:26s} no well-posed trial")
            continue
        tl = [r["cpu_lc"] for r in cell]
        tp = [r["cpu_pl"] for r in cell]
        print(f"{k0 + '/' + k1:26s} {rate(cell, 'ok_lc'):>7s} {rate(cell, 'ok_pl'):>7s} "
              f"{sum(r['back'] for r in cell):5d} {stat(tl):>10s}/{stat(tl, np.max, '.1f'):>5s} "
              f"{stat(tp):>11s}/{stat(tp, np.max, '.1f'):>6s}", flush=True)
    if not rows:
        print(f"\nno trial ran (trials skipped as not well posed: {skipped[0]})")
        return
    print("\nby condition (all pairs):")
    for key, vals in (("sigma", sigmas), ("frac", fracs), ("n", ns)):
        for v in vals:
            sel = [r for r in rows if r[key] == v]
            if sel:
                print(f"  {key}={v:<6} trials {len(sel):3d}  lincam {rate(sel, 'ok_lc'):>5s}  "
                      f"PoseLib+S {rate(sel, 'ok_pl'):>5s}  ceiling {rate(sel, 'ok_ceil'):>5s}  "
                      f"median cpu s lincam {stat([r['cpu_lc'] for r in sel])} "
                      f"PoseLib+S {stat([r['cpu_pl'] for r in sel])}")
    print("by noise and outlier rate (all pairs): lincam / PoseLib+S / ceiling, trials")
    for v in sigmas:
        cells = []
        for f in fracs:
            sel = [r for r in rows if r["sigma"] == v and r["frac"] == f]
            cells.append(f"{f:.0%}: " + (" / ".join(rate(sel, k) for k in ("ok_lc", "ok_pl", "ok_ceil"))
                                         + f", {len(sel)}" if sel else "-"))
        print(f"  sigma={v:<4}  " + "   ".join(cells))
    print("by how well the matches determine the motion (the bound at the truth: rms rotation, relative t; "
          "'well posed' = within the criterion's slack 0.25 deg / 0.05):")
    for lo, hi in ((0, 1), (1, 4), (4, np.inf)):  # the bound in units of the slack
        sel = [r for r in rows if lo <= max(r["crlb"][0] / SLACK[0], r["crlb"][1] / SLACK[1]) < hi]
        if sel:
            print(f"  bound {lo:g}-{hi:g}x the slack: trials {len(sel):3d}  lincam {rate(sel, 'ok_lc'):>5s}  "
                  f"PoseLib+S {rate(sel, 'ok_pl'):>5s}  ceiling {rate(sel, 'ok_ceil'):>5s}")
    print(f"\nall: {len(rows)} trials, lincam {rate(rows, 'ok_lc')}, PoseLib+S {rate(rows, 'ok_pl')}, "
          f"ceiling {rate(rows, 'ok_ceil')}, "
          f"backwards {sum(r['back'] for r in rows)}, falsy "
          f"{sum(bool(r['msg']) for r in rows)}, redrawn problems {redraws[0]}"
          + (f", trials skipped as not well posed {skipped[0]}" if args.well_posed_only else "") + "\n"
          f"CPU s: lincam median {np.median([r['cpu_lc'] for r in rows]):.2f} (max "
          f"{np.max([r['cpu_lc'] for r in rows]):.1f}), PoseLib+S median "
          f"{stat([r['cpu_pl'] for r in rows])}"
          f"; wall s: lincam median {np.median([r['t_lc'] for r in rows]):.2f}, PoseLib+S "
          f"{stat([r['t_pl'] for r in rows])}")
    if args.json:
        import json

        with open(args.json, "w") as fh:
            json.dump([{k: (v.item() if isinstance(v, np.generic) else v) for k, v in r.items()} for r in rows], fh,
                      indent=0, default=float)


if __name__ == "__main__":
    main()
