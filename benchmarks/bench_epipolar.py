"""Relative pose of linear cameras under pixel noise and outliers, judged against an oracle and PoseLib.

Run: ``.venv/bin/pip install poselib && .venv/bin/python benchmarks/bench_epipolar.py [--trials 20]``
(``--noises 0,1 --outliers 0,0.4 --pairs two-slit:pencil`` for a reduced grid). For each camera pair (640x480,
camera 0 at the origin, camera 1 moved by a random rotation of <= 0.1 rad per axis and a translation of <= 0.4
per axis), 200 matches of points at depth 3-7, Gaussian noise of ``sigma`` px on image 1 and a fraction of
image-1 pixels replaced by uniform outliers, three estimates are made from the *same* matches:

* **oracle**: Levenberg-Marquardt on the Sampson distances (the maximum-likelihood criterion for noise in
  image 1) started at the true motion on the true inliers, written here with SciPy (what the data allow: the
  optimum nearest the truth; `relative_pose` from the truth starts with a ray-incidence stage whose optimum
  can fit the pixels worse than the truth does);
* **lincam**: `cameras.estimate_relative_pose` (``--pipeline new``, the default), or the former pipeline of
  this benchmark (``--pipeline legacy``: RANSAC over the 15-match calibrated essential matrix, then
  `relative_pose` with 8 random starts, inliers re-selected and polished once);
* **PoseLib**: a RANSAC loop around `poselib.gen_relpose_6pt` (400 samples) scored by the 3D line-to-line
  distance, then `refine_generalized_relative_pose` with one camera per ray (PoseLib's own generalized RANSAC
  never returns with one camera per ray).

A trial is a **success** when the rotation error is <= 2x the oracle's + 0.25 deg and the relative translation
error ``|t - t*| / |t*|`` is <= 2x the oracle's + 0.05. A pose is **backwards** when fewer than half of the
exact held-out points triangulate in front of both retinas under it. Per cell: success rate, median rotation
error (deg), relative translation error and scale error ``| |t| / |t*| - 1 |`` of the oracle, lincam and
PoseLib, median held-out Sampson error (px of image 1, exact matches, under the F of the estimated pose), the
number of backwards poses and the median / max runtime (s), with the ratio of median runtimes lincam / PoseLib.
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
from conftest import synthetic_matches  # noqa: E402

from cameras.epipolar.geometry import (  # noqa: E402
    OMEGA,
    CalibratedEssentialModel,
    _conic_coeffs,
    _signed_sampson,
    ransac,
    sampson_residuals,
)
from cameras.epipolar.refine import relative_pose  # noqa: E402
from cameras.lines import line_map  # noqa: E402


def rot_err(Ra, Rb):
    return float(np.degrees(np.linalg.norm(Rotation.from_matrix(Ra @ Rb.T).as_rotvec())))


def pose_F(c0, c1l, R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return c0.inverse_projection_matrix().T @ OMEGA @ line_map(np.linalg.inv(T)) @ c1l.inverse_projection_matrix()


def front_fraction(c0, c1l, R, t, px0, px1):
    """Fraction of matches whose rays, moved into camera 1's frame by (R, t), meet in front of both retinas."""
    o0, d0 = c0.rays(px0)
    o1, d1 = c1l.rays(px1)
    a, u = o0 @ R.T + t, d0 @ R.T
    w0 = a - o1
    b = np.einsum("ij,ij->i", u, d1)
    d = np.einsum("ij,ij->i", u, w0)
    e = np.einsum("ij,ij->i", d1, w0)
    den = np.maximum(1 - b * b, 1e-15)
    s, v = (b * e - d) / den, (e - b * d) / den
    return float(np.mean((s > 0) & (v > 0)))


def oracle_pose(c0, c1l, T, tr0, tr1):
    """Levenberg-Marquardt on the Sampson distances (px of image 1) of the given matches from the true motion:
    the nearest local optimum of the maximum-likelihood criterion (independent of lincam's estimators)."""
    def res(q):
        R = Rotation.from_rotvec(q[:3]).as_matrix() @ T[:3, :3]
        return _signed_sampson(_conic_coeffs(pose_F(c0, c1l, R, T[:3, 3] + q[3:]), tr0), tr1)

    sol = least_squares(res, np.zeros(6), method="lm", x_scale=np.r_[np.full(3, 1e-3), np.full(3, 1e-2)])
    return Rotation.from_rotvec(sol.x[:3]).as_matrix() @ T[:3, :3], T[:3, 3] + sol.x[3:]


def legacy_pose(c0, c1l, tr0, tr1, thr, trial):
    """The pipeline this benchmark ran before `estimate_relative_pose` existed."""
    Model = CalibratedEssentialModel.for_cameras(c0, c1l)
    em, inl = ransac(Model, (tr0, tr1), min_samples=Model.min_samples, residual_threshold=thr,
                     max_trials=20000, rng=trial)
    if not em:
        return None
    pose = relative_pose(c0, c1l, tr0[inl], tr1[inl], starts=8, rng=trial, robust_scale=thr)
    inl2 = sampson_residuals(pose_F(c0, c1l, pose.R, pose.t), tr0, tr1) < thr
    if inl2.sum() >= 8:
        pose = relative_pose(c0, c1l, tr0[inl2], tr1[inl2], starts=0, init=pose, robust_scale=thr)
    return pose.R, pose.t


def new_pose(c0, c1l, tr0, tr1, thr, trial):
    from cameras.epipolar import estimate_relative_pose

    # this benchmark puts the noise in image 1 only: its maximum-likelihood criterion is noise="image1"
    res = estimate_relative_pose(c0, c1l, tr0, tr1, rng=trial, residual_threshold=thr, noise="image1")
    return (res.R, res.t) if res else None


def poselib_pose(o0, d0, o1, d1, thr, rng, max_trials=400):
    import poselib

    n = len(o0)
    best, best_inl = None, None
    for _ in range(max_trials):
        idx = rng.choice(n, 6, replace=False)
        for pose in poselib.gen_relpose_6pt(o0[idx], d0[idx], o1[idx], d1[idx]):
            R, t = np.asarray(pose.R), np.asarray(pose.t)
            po, pd = o0 @ R.T + t, d0 @ R.T
            c = np.cross(pd, d1)
            cn = np.linalg.norm(c, axis=1)
            dist = np.abs(np.einsum("ij,ij->i", o1 - po, c)) / np.maximum(cn, 1e-12)
            inl = dist < thr
            if best_inl is None or inl.sum() > best_inl.sum():
                best, best_inl = pose, inl
    if best is None:
        return None
    # refine with one camera per ray: camera centre at the ray origin, the ray along its +z
    matches, ext1, ext2, cams = [], [], [], []
    for i in np.flatnonzero(best_inl):
        for o, d, ext in ((o0[i], d0[i], ext1), (o1[i], d1[i], ext2)):
            Rz = Rotation.align_vectors([[0, 0, 1.0]], [d])[0].as_matrix()
            p = poselib.CameraPose()
            p.R = Rz
            p.t = -Rz @ o
            ext.append(p)
        m = poselib.PairwiseMatches()
        m.cam_id1 = m.cam_id2 = len(matches)
        m.x1 = np.zeros((1, 2))
        m.x2 = np.zeros((1, 2))
        matches.append(m)
        cams.append(poselib.Camera("SIMPLE_PINHOLE", [1.0, 0.0, 0.0], 2, 2))
    try:
        refined, _ = poselib.refine_generalized_relative_pose(matches, best, ext1, cams, ext2, cams, {})
    except Exception:  # noqa: BLE001 - keep the RANSAC pose if refinement fails
        refined = best
    return np.asarray(refined.R), np.asarray(refined.t)


def trial_data(k0, k1, trial, sigma, frac, n_matches):
    rng = np.random.default_rng([trial, int(sigma * 100), int(frac * 100)])
    c0, c1l, T, tr0, tr1, ho0, ho1, good = synthetic_matches(k0, k1, rng, trial, n_matches, sigma=sigma, frac=frac,
                                                             oversample=2)
    return rng, c0, c1l, T, tr0, tr1, ho0, ho1, good


def evaluate(c0, c1l, T, ho0, ho1, est, dt):
    if est is None:
        return {"ok": False, "time": dt}
    R, t = est
    tn = np.linalg.norm(T[:3, 3])
    return {"ok": True, "time": dt, "rot": rot_err(R, T[:3, :3]), "trel": float(np.linalg.norm(t - T[:3, 3]) / tn),
            "scale": float(abs(np.linalg.norm(t) / tn - 1)),
            "samp": float(np.median(sampson_residuals(pose_F(c0, c1l, R, t), ho0, ho1))),
            "front": front_fraction(c0, c1l, R, t, ho0, ho1)}


def summarize(rows, oracle):
    """(success rate, median rot, trel, scale, held-out Sampson, backwards count, median / max time)."""
    succ, vals = 0, []
    for r, o in zip(rows, oracle):
        if not r["ok"]:
            continue
        vals.append((r["rot"], r["trel"], r["scale"], r["samp"], r["front"] < 0.5))
        if o["ok"] and r["rot"] <= 2 * o["rot"] + 0.25 and r["trel"] <= 2 * o["trel"] + 0.05:
            succ += 1
    times = [r["time"] for r in rows]
    med = np.median(np.array(vals), axis=0) if vals else np.full(5, np.nan)
    back = sum(v[4] for v in vals)
    return succ / len(rows), med, int(back), float(np.median(times)), float(np.max(times)), \
        sum(not r["ok"] for r in rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--matches", type=int, default=200)
    ap.add_argument("--pairs", default="two-slit:two-slit,two-slit:pencil,pencil:oblique,pushbroom:two-slit")
    ap.add_argument("--noises", default="0,0.5,1,2")
    ap.add_argument("--outliers", default="0,0.2,0.4")
    ap.add_argument("--pipeline", choices=("new", "legacy"), default="new")
    ap.add_argument("--no-poselib", action="store_true")
    args = ap.parse_args()
    have_poselib = not args.no_poselib
    if have_poselib:
        try:
            import poselib  # noqa: F401
        except ImportError:
            have_poselib = False
            print("(poselib not installed: `pip install poselib` for the baseline columns)")
    ours = new_pose if args.pipeline == "new" else legacy_pose
    noises = [float(x) for x in args.noises.split(",")]
    outliers = [float(x) for x in args.outliers.split(",")]
    print(f"lincam pipeline: {args.pipeline}; {args.trials} trials per cell, {args.matches} matches, 640x480")
    print("per method: success % | median rot deg / rel. t err / scale err | held-out Sampson px | backwards | "
          "median/max s")
    total = {"ours": [], "pl": []}
    for spec in args.pairs.split(","):
        k0, k1 = spec.split(":")
        print(f"\n== {k0} / {k1} ==")
        print(f"{'px':>4s} {'out':>4s} | {'oracle rot/trel/scale':>22s} | {'lincam':>58s} | {'PoseLib':>58s} | ratio")
        for sigma in noises:
            for frac in outliers:
                res = {"or": [], "ours": [], "pl": []}
                for trial in range(args.trials):
                    rng, c0, c1l, T, tr0, tr1, ho0, ho1, good = trial_data(k0, k1, trial, sigma, frac, args.matches)
                    thr = max(3 * sigma, 1.0)
                    t0 = time.perf_counter()
                    orc = oracle_pose(c0, c1l, T, tr0[good], tr1[good])
                    res["or"].append(evaluate(c0, c1l, T, ho0, ho1, orc, time.perf_counter() - t0))
                    t0 = time.perf_counter()
                    est = ours(c0, c1l, tr0, tr1, thr, trial)
                    res["ours"].append(evaluate(c0, c1l, T, ho0, ho1, est, time.perf_counter() - t0))
                    if have_poselib:
                        t0 = time.perf_counter()
                        o0, d0 = c0.rays(tr0)
                        o1, d1 = c1l.rays(tr1)
                        # a random rotation of the frames avoids PoseLib's degenerate axis-aligned pushbroom case
                        Q = Rotation.from_rotvec(rng.uniform(-1, 1, 3)).as_matrix()
                        pl = poselib_pose(o0 @ Q.T, d0 @ Q.T, o1 @ Q.T, d1 @ Q.T,
                                          thr * np.linalg.norm(c0.ex) * 5, rng)
                        if pl is not None:
                            pl = (Q.T @ pl[0] @ Q, Q.T @ pl[1])
                        res["pl"].append(evaluate(c0, c1l, T, ho0, ho1, pl, time.perf_counter() - t0))
                o = np.median([[r["rot"], r["trel"], r["scale"]] for r in res["or"]], axis=0)

                def fmt(key, res=res):
                    if not res[key]:
                        return f"{'-':>58s}"
                    s, m, back, tmed, tmax, nfail = summarize(res[key], res["or"])
                    total[key].append((s, tmed))
                    fail = f" ({nfail} fail)" if nfail else ""
                    return (f"{100 * s:4.0f}% {m[0]:6.3f} {m[1]:6.3f} {m[2]:6.3f} | {m[3]:6.3f} px | {back:2d} | "
                            f"{tmed:5.2f}/{tmax:5.2f}{fail}")

                a, b = fmt("ours"), fmt("pl")
                ratio = (f"{total['ours'][-1][1] / total['pl'][-1][1]:5.2f}" if have_poselib and total["pl"]
                         else "  -  ")
                print(f"{sigma:4.1f} {frac:4.0%} | {o[0]:6.3f} {o[1]:6.3f} {o[2]:6.3f}  | {a} | {b} | {ratio}",
                      flush=True)
    if total["ours"]:
        s = np.array(total["ours"])
        print(f"\nlincam: mean success {100 * s[:, 0].mean():.1f} %, worst cell {100 * s[:, 0].min():.0f} %")
    if total["pl"]:
        p = np.array(total["pl"])
        print(f"PoseLib: mean success {100 * p[:, 0].mean():.1f} %, worst cell {100 * p[:, 0].min():.0f} %; "
              f"median over cells of the runtime ratio lincam / PoseLib {np.median(s[:, 1] / p[:, 1]):.2f}")


if __name__ == "__main__":
    main()
